"""In-flight margins: recursive Fourier transforms closed at each OMS period, and the margins of
the last periods after each one, as the real-time margin tools of NASA and the UMN UAV Lab did
(Grauer, NTRS 20160007738; OpenFlightAnalysis, Examples/ThorRtsm.py).

Recursive Fourier transform (Morelli, "Real-Time Parameter Estimation in the Frequency
Domain", AIAA 99-4043): X_n(f) = X_{n-1}(f) + x_n e^{-j 2 pi f n dt}, a running sum at the
tracked frequencies only, O(frequencies) per frame; here one sum per OMS period p of N frames
(period T = N dt), the phase counted from the period's first frame:
    S_p(f) = dt sum_{i < N} x_{(p-1) N + i} e^{-j 2 pi f i dt}.
with f = c / (D T), c an integer. The phasor e^{-j 2 pi f i dt} follows Morelli's rotation,
z_i = z_{i-1} e^{-j 2 pi f dt}, one complex product a frequency, and is set exactly,
e^{-j 2 pi (c i mod D N) / (D N)}, every `ANCHOR` frames, so its rounding never grows past
ANCHOR products (a few 1e-15).

A window of the n periods p-n+1..p is a record of L = n N frames, and the finite Fourier
transform of `frequency_response` (dt rfft at the record's bins b, f = b / (n T)) is the sum of
the periods' sums, each shifted by its start (q N frames: e^{-j 2 pi b q / n}):
    X(b) = sum_{q < n} e^{-j 2 pi b q / n} S_{p-n+1+q}(b / (n T)).
So the frequencies tracked are every window length's excited bins (union * n) and noise bins
(`frequency_response.analysis_bins`), each as c = b D / n over D = lcm(1..span).

After each period past the first `skip` (the start transient, dropped as offline), the window
is the last `span` periods (fewer until that many have closed); its response is
`frequency_response.response_from_transforms` of these sums and its margins
`loop_margins.plant_input_margins`, the offline functions: the estimate of a window equals
`estimate_response` + `plant_input_margins` of the same frames to rounding.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.identification.errors import IdentificationInputError
from controllers.identification.frequency_response import (
    ResponseEstimate,
    analysis_bins,
    response_from_transforms,
)

ANCHOR = 64  # frames between two exact phasors


class RecursiveFourier:
    """Running Fourier sums of `channels` signals over one period of `period_frames` frames
    at the frequencies c / (D T) (cycles (F,) integers over the denominator D); `add` returns
    the closed period's sums S_p (F, channels) at its last frame, else None."""

    def __init__(self, cycles: np.ndarray, denominator: int, period_frames: int, dt_s: float,
                 channels: int) -> None:
        self.cycles = np.asarray(cycles, dtype=np.int64)
        self.modulus = int(denominator) * int(period_frames)
        self.period_frames = int(period_frames)
        self.dt_s = float(dt_s)
        self._sums = np.zeros((self.cycles.size, channels), dtype=complex)
        self._step = self._exact(1)                                       # e^{-j 2 pi f dt}
        self._phasor = self._step
        self._i = 0

    def _exact(self, i: int) -> np.ndarray:
        """e^{-j 2 pi f i dt} (F,), from the exact integer turns c i mod D N."""
        return np.exp(-2j * np.pi * ((self.cycles * i) % self.modulus) / self.modulus)

    def add(self, x: np.ndarray) -> np.ndarray | None:
        """One frame's samples x (channels,)."""
        i = self._i
        self._phasor = (self._exact(i) if i % ANCHOR == 0
                        else self._phasor * self._step)                   # z_i = z_{i-1} z_1
        self._sums += self._phasor[:, None] * x[None, :]                  # Morelli, AIAA 99-4043
        self._i = i + 1
        if self._i < self.period_frames:
            return None
        closed = self._sums * self.dt_s
        self._sums = np.zeros_like(self._sums)
        self._i = 0
        return closed


@dataclass(frozen=True)
class Window:
    """The periods an estimate analyses: first..last (1-based, inclusive)."""

    first: int
    last: int

    @property
    def periods(self) -> int:
        return self.last - self.first + 1


class OnlineResponse:
    """Per frame `add(r, u)`: the injected OMS r (M,) and the plant input u (M,) (rad), from
    the excitation's first frame on; at the end of each period past `skip`, the `Window` of
    the new estimate (else None), whose `response` is then ready."""

    def __init__(self, dt_s: float, window_frames: int, harmonics: Sequence[Sequence[int]],
                 span: int, skip: int = 1, names: Sequence[str] | None = None) -> None:
        if span < 1 or skip < 0:
            raise IdentificationInputError(f"an in-flight window needs span >= 1 and skip >= 0,"
                                           f" not span {span}, skip {skip}")
        self.dt_s, self.window_frames, self.span, self.skip = dt_s, window_frames, span, skip
        self.channels = len(harmonics)
        self.names = tuple(names) if names is not None else tuple(
            f"r{i}" for i in range(self.channels))
        self.denominator = math.lcm(*range(1, span + 1))
        # per window length n: (own, union, noise bins), or the reason it has no estimate
        self.layouts: dict[int, tuple | str] = {}
        wanted: set[int] = set()
        for n in range(1, span + 1):
            try:
                own, union, nb = analysis_bins(harmonics, window_frames, n)
            except IdentificationInputError as exc:
                self.layouts[n] = str(exc)
                continue
            self.layouts[n] = (own, union, nb)
            wanted.update(int(b) * self.denominator // n
                          for b in np.concatenate([union * n, nb.ravel()]))
        self.cycles = np.array(sorted(wanted), dtype=np.int64)
        self._index = {int(c): i for i, c in enumerate(self.cycles)}
        self._fourier = RecursiveFourier(self.cycles, self.denominator, window_frames, dt_s,
                                         2 * self.channels)
        self._closed: deque[np.ndarray] = deque(maxlen=span)
        self.period = 0                         # periods closed so far
        self.response: ResponseEstimate | None = None  # the last window's

    def add(self, r: np.ndarray, u: np.ndarray) -> Window | None:
        """Frame samples r, u (M,) each; the new window at a period's end."""
        closed = self._fourier.add(np.concatenate([r, u]))
        if closed is None:
            return None
        self.period += 1
        if self.period <= self.skip:
            return None
        self._closed.append(closed)
        window = Window(max(self.skip + 1, self.period - self.span + 1), self.period)
        layout = self.layouts[window.periods]
        if isinstance(layout, str):  # no noise lines for this length: no estimate
            self.response = None
            return None
        self.response = self._response(window.periods, *layout)
        return window

    def transform(self, n: int, bins: np.ndarray) -> np.ndarray:
        """X(b) (len(bins), 2 M) of the window of the last n closed periods at its record's
        bins b (module docstring: the periods' sums, each shifted by its start)."""
        rows = [self._index[int(b) * self.denominator // n] for b in bins]
        periods = list(self._closed)[-n:]
        out = np.zeros((len(rows), 2 * self.channels), dtype=complex)
        b = np.asarray(bins, dtype=np.int64)
        for q, sums in enumerate(periods):
            out += np.exp(-2j * np.pi * ((b * q) % n) / n)[:, None] * sums[rows]
        return out

    def _response(self, n: int, own, union: np.ndarray, nb: np.ndarray) -> ResponseEstimate:
        m = self.channels
        x = self.transform(n, union * n)
        zn = self.transform(n, nb.ravel())[:, m:].reshape(*nb.shape, m)
        w = 2.0 * np.pi * union / (self.window_frames * self.dt_s)
        return response_from_transforms(x[:, :m], x[:, m:], zn, w, own, union, self.names,
                                        self.names)
