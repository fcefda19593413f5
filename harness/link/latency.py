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

A per-element delay (a tuple, e.g. one per surface segment) delays each element by its own
amount; jitter and loss act on whole samples.

Before the first sample arrives the channel outputs `initial` (for surface commands the
trim, for measurements the first frame), as a real FIFO pre-filled with it would.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LinkDelay:
    """Sim-time impairment of one direction: fixed delay in frames (may be fractional; a
    tuple gives one delay per element, e.g. per surface segment for "0.07 s in the right
    aileron channel"), uniform integer jitter 0..`jitter_frames` extra frames per sample,
    sample loss probability, seed."""

    delay_frames: float | tuple[float, ...] = 0.0
    jitter_frames: int = 0
    loss: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        delays = np.atleast_1d(np.asarray(self.delay_frames, dtype=float))
        if delays.ndim != 1 or not (np.all(np.isfinite(delays)) and np.all(delays >= 0.0)):
            raise ValueError(f"delay_frames must be finite and >= 0, got {self.delay_frames}")
        if self.jitter_frames < 0:
            raise ValueError(f"jitter_frames must be >= 0, got {self.jitter_frames}")
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f"sample loss probability must be in [0, 1), got {self.loss}")

    @classmethod
    def from_seconds(
        cls, delay_s: float | tuple[float, ...], dt: float, **kwargs: object
    ) -> LinkDelay:
        """A delay given in seconds (scalar or per element), as frames of `dt`."""
        frames = (tuple(d / dt for d in delay_s) if isinstance(delay_s, tuple | list)
                  else delay_s / dt)
        return cls(delay_frames=frames, **kwargs)  # type: ignore[arg-type]

    @property
    def is_identity(self) -> bool:
        return (not np.any(np.asarray(self.delay_frames)) and self.jitter_frames == 0
                and self.loss == 0.0)


class SimTimeChannel:
    """The FIFO of one direction; call `push(x)` once per frame, it returns what arrives.

    Jitter and loss decide which sample is held at each frame (newest arrived); the fixed
    delay (per element) then reads that held history `m` and `m + 1` frames back.
    """

    def __init__(self, delay: LinkDelay, initial: np.ndarray, stream: int = 0) -> None:
        self.delay = delay
        self._identity = delay.is_identity
        self._initial = np.array(initial, dtype=float)
        delays = np.broadcast_to(np.asarray(delay.delay_frames, dtype=float),
                                 self._initial.shape).copy()
        self._whole = np.floor(delays).astype(int)
        self._fraction = delays - self._whole
        self._scalar = bool(np.all(delays == delays.flat[0])) if delays.size else True
        self._depth = int(self._whole.max(initial=0)) + 2
        self._rng = np.random.default_rng([delay.seed, stream])
        self._columns = np.arange(self._initial.size)
        self.reset()

    def reset(self) -> None:
        self._frame = 0
        self._in_flight: list[tuple[int, int, np.ndarray]] = []  # (arrival, origin, sample)
        self._held = self._initial.copy()
        self._held_origin = -1
        # _history[j] = held sample j frames ago (0 = this frame), pre-filled with `initial`
        self._history = np.tile(self._initial, (self._depth, 1))
        self.lost = 0

    def push(self, x: np.ndarray) -> np.ndarray:
        """Send this frame's sample; return the channel output for this frame."""
        if self._identity:
            return x
        k = self._frame
        self._frame += 1
        d = self.delay
        if d.loss and self._rng.random() < d.loss:
            self.lost += 1
        else:
            jitter = int(self._rng.integers(0, d.jitter_frames + 1)) if d.jitter_frames else 0
            self._in_flight.append((k + jitter, k, np.array(x, dtype=float)))
        still = []
        for arrival, origin, sample in self._in_flight:
            if arrival <= k:
                if origin > self._held_origin:
                    self._held, self._held_origin = sample, origin
            else:
                still.append((arrival, origin, sample))
        self._in_flight = still
        history = self._history
        history[1:] = history[:-1]
        history[0] = self._held
        if self._scalar:
            m, f = int(self._whole.flat[0]), float(self._fraction.flat[0])
            out = history[m].copy()
            if f:
                out = (1.0 - f) * history[m] + f * history[m + 1]
            return out
        cols = self._columns
        now = history[self._whole, cols]
        before = history[self._whole + 1, cols]
        return np.where(self._fraction > 0.0,
                        (1.0 - self._fraction) * now + self._fraction * before, now)
