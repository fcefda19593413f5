"""The pure delay of an input path from its excited lines: a surface's position against its
command, once the path's known lag is taken out.

With command U and position Y of one channel at its own excited lines w_k, the path is taken
as Y / U = G(jw) e^{-jw tau}, G the known part (for the T2 a first-order actuator,
1 / (1 + jw / 2 pi f_a)). The delay is the least-squares slope through the origin of the
unwrapped phase of (Y / U) / G over the lines:

    tau = -sum_k w_k phi_k / sum_k w_k^2,   phi_k = unwrap(arg((Y / U)(w_k) / G(jw_k))).

The unwrapping starts at the lowest line, so a delay is found while w_min tau < pi and the
phase moves by less than pi between neighbouring lines.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from controllers.identification.errors import IdentificationInputError
from controllers.identification.frequency_response import as_frames, fourier_at, whole_windows


def first_order_lag(w: np.ndarray, hz: float) -> np.ndarray:
    """1 / (1 + jw / 2 pi hz) at w (rad/s); 1 for hz = 0 (no lag)."""
    w = np.asarray(w, dtype=float)
    if hz <= 0.0:
        return np.ones_like(w, dtype=complex)
    return 1.0 / (1.0 + 1j * w / (2.0 * np.pi * hz))


def path_delays(commands: np.ndarray, positions: np.ndarray, dt_s: float, window_frames: int,
                harmonics: Sequence[Sequence[int]], lag_hz: float = 0.0) -> np.ndarray:
    """(n,) s: the pure delay of each channel's path from `commands` to `positions` (frames,
    n), each at its own excited harmonics (w = 2 pi k / T over whole windows of
    `window_frames` frames), its known first-order lag `lag_hz` (Hz, 0: none) taken out."""
    u = as_frames(commands, "the commands")
    y = as_frames(positions, "the positions")
    if u.shape != y.shape or u.shape[1] != len(harmonics):
        raise IdentificationInputError(f"commands {u.shape} and positions {y.shape} must be "
                                       f"(frames, {len(harmonics)}), one column per channel")
    length = whole_windows(u.shape[0], window_frames) * window_frames
    windows = length // window_frames
    out = np.zeros(u.shape[1])
    for j, ks in enumerate(harmonics):
        ks = np.sort(np.asarray(ks, dtype=int))
        if ks.size == 0:
            raise IdentificationInputError(f"channel {j} has no excited harmonic")
        w = 2.0 * np.pi * ks / (window_frames * dt_s)
        cu = fourier_at(u[:, j:j + 1], dt_s, ks * windows, length)[:, 0]
        cy = fourier_at(y[:, j:j + 1], dt_s, ks * windows, length)[:, 0]
        if not np.all(np.abs(cu) > 0.0):
            raise IdentificationInputError(f"channel {j}: its command has no power at an "
                                           f"excited line")
        phase = np.unwrap(np.angle(cy / cu / first_order_lag(w, lag_hz)))
        out[j] = -float(w @ phase) / float(w @ w)
    return out
