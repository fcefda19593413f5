"""Delayed values at the frame rate: W(t - tau) of eq 76 from a ring buffer of tau/dt frames."""

from __future__ import annotations

import numpy as np

from controllers.errors import GainConditionError


def delay_frames(tau_s: float, dt_s: float, name: str = "tau") -> int:
    """Number of frames D = round(tau/dt) realizing the delay tau (s) at frame period dt (s).

    tau must be a positive multiple of dt to within 1e-6 of a frame.
    """
    if not (tau_s > 0.0 and dt_s > 0.0):
        raise GainConditionError(f"{name} = {tau_s} s must be > 0 (eq 76) with a frame dt > 0")
    frames = round(tau_s / dt_s)
    if frames < 1 or abs(frames - tau_s / dt_s) > 1e-6:
        raise GainConditionError(
            f"{name} = {tau_s} s is not a whole number (>= 1) of frames of dt = {dt_s} s")
    return int(frames)


class DelayLine:
    """Fixed-length FIFO of arrays at the frame rate, D frames long, preallocated (D, *shape).

    At frame k, `delayed()` is the value pushed at frame k - D (zeros for k < D: the weights are
    zero before the law engages), then `push(value)` stores frame k's value and advances.
    `scale` (a float, or a matrix applied from the left) is applied to what is stored, so a
    memory gain such as Omega_1 W(t - tau) costs nothing at read time.
    """

    def __init__(self, frames: int, shape: tuple[int, ...],
                 scale: float | np.ndarray | None = None) -> None:
        self.frames = int(frames)
        self._buf = np.zeros((self.frames, *shape))
        self._slots = list(self._buf)  # views, one per frame
        self._matrix = scale is not None and np.ndim(scale) == 2
        # a 0-d array multiplies as fast as an array (a Python float costs a conversion)
        self._scale = None if scale is None else np.asarray(scale, dtype=float)
        self._k = 0

    def reset(self) -> None:
        self._buf.fill(0.0)
        self._k = 0

    def delayed(self) -> np.ndarray:
        """The value pushed D frames ago (times `scale`); a view that the next `push`
        overwrites."""
        return self._slots[self._k]

    def push(self, value: np.ndarray) -> None:
        """Store this frame's value (times `scale`) and advance one frame."""
        k = self._k
        slot = self._slots[k]
        if self._scale is None:
            slot[...] = value
        elif self._matrix:
            np.dot(self._scale, value, out=slot)
        else:
            np.multiply(value, self._scale, out=slot)
        self._k = k + 1 if k + 1 < self.frames else 0
