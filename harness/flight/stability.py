"""Instability from a time history: a diverging or sustained growing oscillation.

Pure numerics on sampled rate errors (no I/O). The test the delay-margin sweep uses
(`harness.commands.campaign`): after the last pilot input has ended the closed loop flies
hands-off, so a stable loop's rate-error oscillation decays. The quiet tail is cut into
windows of `window_s`; per window and axis the envelope is the peak-to-peak error (an offset
or a slow drift does not count as oscillation). The run is unstable if

- a value is not finite, or
- on some axis the largest envelope of the later half of the tail windows is above `floor`
  and at least `growth` times the largest of the earlier half (`growth` = 1: an oscillation
  that does not decay over the tail is "sustained"; comparing half maxima rather than the
  first and last window keeps a response still building up when the tail starts from
  reading as growth), or
- the run was knocked off (the caller passes its verdict).

The longer the tail, the closer a slowly growing loop near its margin is caught (4 s or more
of 1 s windows works on the T2).

Units are the caller's (the sweep passes deg/s); `floor` is in the same unit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

COMPLETED = "completed"


@dataclass(frozen=True)
class Stability:
    """Outcome of `assess`: stable or not, why, and the evidence.

    envelopes: (n_windows, n_axes) peak-to-peak error per tail window; growth: per axis the
    largest envelope of the later half of the windows over that of the earlier half (NaN
    when the run was not judged on its envelopes).
    """

    stable: bool
    reason: str
    envelopes: np.ndarray
    growth: np.ndarray


def window_envelopes(t: np.ndarray, err: np.ndarray, start_s: float,
                     window_s: float) -> np.ndarray:
    """Peak-to-peak of `err` (n,) or (n, m) per whole window of `window_s` from `start_s`.

    Returns (n_windows, m); a trailing partial window is dropped.
    """
    if window_s <= 0:
        raise ValueError(f"window_s must be > 0, got {window_s}")
    t = np.asarray(t, dtype=float)
    e = np.asarray(err, dtype=float)
    if e.ndim == 1:
        e = e[:, None]
    if e.shape[0] != t.shape[0]:
        raise ValueError(f"err has {e.shape[0]} samples, t has {t.shape[0]}")
    n_win = int(np.floor((t[-1] - start_s) / window_s + 1e-9)) if t.size else 0
    rows = []
    for k in range(max(n_win, 0)):
        lo, hi = start_s + k * window_s, start_s + (k + 1) * window_s
        mask = (t >= lo - 1e-9) & (t < hi - 1e-9)
        if not mask.any():
            continue
        w = e[mask]
        rows.append(w.max(axis=0) - w.min(axis=0))
    return np.array(rows).reshape(len(rows), e.shape[1])


def assess(t: np.ndarray, err: np.ndarray, quiet_from_s: float, verdict: str = COMPLETED,
           window_s: float = 1.0, growth: float = 1.0, floor: float = 0.2) -> Stability:
    """Stable or not (module docstring): t (n,) s; err (n,) or (n, m) rate errors."""
    e = np.asarray(err, dtype=float)
    empty = np.zeros((0, 1 if e.ndim == 1 else e.shape[1]))
    if verdict != COMPLETED:
        return Stability(False, f"run ended {verdict}", empty, np.full(empty.shape[1], np.nan))
    if not np.all(np.isfinite(e)):
        return Stability(False, "non-finite rate error", empty, np.full(empty.shape[1], np.nan))
    env = window_envelopes(t, e, quiet_from_s, window_s)
    if env.shape[0] < 2:
        raise ValueError(f"need at least two {window_s:g} s windows after {quiet_from_s:g} s "
                         f"(the run ends at {float(np.asarray(t)[-1]):g} s)")
    half = env.shape[0] // 2
    early, late = env[:half].max(axis=0), env[half:].max(axis=0)
    ratio = late / np.maximum(early, 1e-12)
    bad = (late > floor) & (ratio >= growth)
    if bad.any():
        j = int(np.argmax(np.where(bad, ratio, -np.inf)))
        return Stability(False, f"oscillation not decaying on axis {j}: envelope "
                                f"{early[j]:.3g} -> {late[j]:.3g} over the tail", env, ratio)
    return Stability(True, "decaying", env, ratio)
