"""Latency and lost samples in sim time: a FIFO per link direction (aircraft side).

A `SimTimeChannel` delays a sampled signal (measurements down, surface commands up, or the
pilot's command) by a fixed delay in frames plus seeded jitter, and can lose samples.
The receiver holds the newest sample that has arrived (sample and hold), so a late sample
that is overtaken by a newer one is never used and a lost sample means the previous one is
held for another frame. Duplication has no effect on a sample-and-hold receiver and is
modelled only as a packet fault (`impair.PacketFaults`).

Fractional delays: ``delay_frames = m + f`` (0 <= f < 1) gives the output
``(1 - f) * x[k - m] + f * x[k - m - 1]`` at frame k. For a surface command held over a frame
(zero-order hold) this is the exact mean over the frame of the command delayed by
``(m + f) dt``; for a measurement it is linear interpolation between the two samples around
``t - (m + f) dt``. Integer delays reproduce the samples bit for bit.

Before the first sample arrives the channel outputs `initial` (for surface commands the
trim, for measurements the first frame), as a real FIFO pre-filled with it would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ChannelDelay:
    """Sim-time impairment of one direction: delay (frames, may be fractional), uniform
    integer jitter 0..`jitter_frames` extra frames per sample, sample loss probability, seed."""

    delay_frames: float = 0.0
    jitter_frames: int = 0
    loss: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (self.delay_frames >= 0.0 and math.isfinite(self.delay_frames)):
            raise ValueError(f"delay_frames must be finite and >= 0, got {self.delay_frames}")
        if self.jitter_frames < 0:
            raise ValueError(f"jitter_frames must be >= 0, got {self.jitter_frames}")
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f"sample loss probability must be in [0, 1), got {self.loss}")

    @classmethod
    def from_seconds(cls, delay_s: float, dt: float, **kwargs: object) -> ChannelDelay:
        """A delay given in seconds, as a (possibly fractional) number of frames of `dt`."""
        return cls(delay_frames=delay_s / dt, **kwargs)  # type: ignore[arg-type]

    @property
    def is_identity(self) -> bool:
        return self.delay_frames == 0.0 and self.jitter_frames == 0 and self.loss == 0.0


class SimTimeChannel:
    """The FIFO of one direction; call `push(x)` once per frame, it returns what arrives."""

    def __init__(self, delay: ChannelDelay, initial: np.ndarray, stream: int = 0) -> None:
        self.delay = delay
        self._whole = int(math.floor(delay.delay_frames))
        self._fraction = delay.delay_frames - self._whole
        self._rng = np.random.default_rng([delay.seed, stream])
        self._initial = np.array(initial, dtype=float)
        self.reset()

    def reset(self) -> None:
        self._frame = 0
        self._in_flight: list[tuple[int, int, np.ndarray]] = []  # (arrival, origin, sample)
        self._held = self._initial.copy()
        self._held_origin = -1
        self.lost = 0

    def push(self, x: np.ndarray) -> np.ndarray:
        """Send this frame's sample; return the channel output for this frame."""
        if self.delay.is_identity:
            return x
        k = self._frame
        self._frame += 1
        d = self.delay
        if d.loss and self._rng.random() < d.loss:
            self.lost += 1
        else:
            jitter = int(self._rng.integers(0, d.jitter_frames + 1)) if d.jitter_frames else 0
            self._in_flight.append((k + self._whole + jitter, k, np.array(x, dtype=float)))
        previous = self._held
        still = []
        for arrival, origin, sample in self._in_flight:
            if arrival <= k:
                if origin > self._held_origin:
                    self._held, self._held_origin = sample, origin
            else:
                still.append((arrival, origin, sample))
        self._in_flight = still
        out = self._held
        if self._fraction:
            out = (1.0 - self._fraction) * self._held + self._fraction * previous
        return out
