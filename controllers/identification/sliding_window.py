"""Plant-input margins over a sliding window of whole OMS periods (margins while the law adapts).

The OMS is periodic with period T = N dt (`oms`: every channel is a sum of harmonics k of 1/T),
so over any P N consecutive frames, whatever the first, each channel is still a sum of the same
harmonics, now the bins P k of that record's DFT: the finite Fourier transform stays exactly on
the excited lines with no leakage (Pintelon and Schoukens, "System Identification: A Frequency
Domain Approach", 2nd ed. 2012, Ch. 2: a periodic excitation observed over whole periods). A
start that is not a window's first frame only shifts each harmonic's phase, which the response
G = Z / R_i (`frequency_response`) cancels. Each window is identified and its margins computed
as one block (`frequency_response.estimate_response`, `loop_margins.plant_input_margins`): the
margins tracked over a sliding window, as Grauer (NTRS 20160007738) tracked them through a
stuck surface and added latency, and as UMN OpenFlightAnalysis's Examples/ThorRtsm.py does in
real time.

A window's estimate is the average of the loop over its P T seconds; it is stamped with the
window's centre and its end (the end is when a real-time estimator would have it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.identification.errors import IdentificationInputError
from controllers.identification.frequency_response import as_frames, estimate_response
from controllers.identification.loop_margins import DRAWS, IdentifiedMargins, plant_input_margins

DEFAULT_PERIODS = 2   # the fewest whole periods with unexcited lines between every excited pair


@dataclass(frozen=True)
class WindowMargins:
    """The margins identified over one window of the record: frames [start, start + frames)
    from the record's first frame, stamped in seconds (record time + the caller's t0_s)."""

    start_frame: int
    frames: int
    start_s: float
    centre_s: float
    end_s: float
    margins: IdentifiedMargins


def window_starts(record_frames: int, window_frames: int, periods: int, step_frames: int
                  ) -> np.ndarray:
    """First frames of the windows of `periods` whole periods of `window_frames` frames, every
    `step_frames` frames from 0, that fit in `record_frames`: (windows,) int."""
    for name, value in (("window periods", periods), ("step", step_frames)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise IdentificationInputError(f"the sliding {name} must be a whole number >= 1 "
                                           f"(frames for the step), not {value!r}")
    length = periods * window_frames
    if length > record_frames:
        raise IdentificationInputError(
            f"a sliding window of {periods} periods ({length} frames) is longer than the OMS "
            f"record analysed ({record_frames} frames, {record_frames // window_frames} whole "
            f"periods)")
    return np.arange(0, record_frames - length + 1, step_frames)


def sliding_margins(injected: np.ndarray, outputs: np.ndarray, dt_s: float, window_frames: int,
                    harmonics: Sequence[Sequence[int]], periods: int = DEFAULT_PERIODS,
                    step_frames: int | None = None, t0_s: float = 0.0, draws: int = DRAWS,
                    seed: int = 0, names: Sequence[str] | None = None
                    ) -> tuple[WindowMargins, ...]:
    """Plant-input margins (`loop_margins.plant_input_margins`, with Monte-Carlo 1-sigma) of
    every window of `periods` OMS periods stepped by `step_frames` (default one period) over
    the injected r (frames, M) and the plant input u = v + r (frames, M), both starting at an
    OMS window's first frame (t0_s, s). Every window draws with the same `seed` (common random
    numbers: the differences between windows are the data's, not the draws')."""
    r = as_frames(injected, "the injected signal")
    u = as_frames(outputs, "the recorded outputs")
    if r.shape != u.shape:
        raise IdentificationInputError(f"the injected signal has shape {r.shape} but the plant "
                                       f"input {u.shape}")
    step = window_frames if step_frames is None else step_frames
    starts = window_starts(r.shape[0], window_frames, periods, step)
    length = periods * window_frames
    out = []
    for start in starts:
        s = slice(int(start), int(start) + length)
        est = estimate_response(r[s], u[s], dt_s, window_frames, harmonics, input_names=names,
                                output_names=names)
        t_start = t0_s + int(start) * dt_s
        out.append(WindowMargins(int(start), length, t_start, t_start + 0.5 * length * dt_s,
                                 t_start + length * dt_s,
                                 plant_input_margins(est, draws=draws, seed=seed)))
    return tuple(out)
