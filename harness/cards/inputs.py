"""Programmed test inputs (PTIs): the pilot's rate commands a card scripts, in sim time.

Each input is a pure function of sim time ``t`` (s; a float or an array of any shape, so it is
vectorizable) that returns the commanded body rate in rad/s with the shape of ``t``. Card
fields are in deg/s (``amplitude_deg_s``); the conversion to rad/s happens in `evaluate`.
Every input is zero outside ``[start_s, end_s)``; intervals are half-open, so a doublet
sampled at a frame rate whose period divides ``width_s`` sums to exactly zero.

Shapes (A = amplitude, w = width):
- ``doublet``:  +A for w, then -A for w (total 2w).
- ``3-2-1-1``:  +A 3w, -A 2w, +A w, -A w (total 7w), the classic 3-2-1-1 with unit w.
- ``pulse``:    +A for w.
- ``sine``:     A sin(2 pi f tau + phase), tau = t - start, for duration_s.
- ``chirp``:    A sin(phi(tau)), instantaneous frequency swept f0 -> f1 (linear or log).
- ``multisine``: sum_k A_k sin(2 pi f_k tau + phi_k), Schroeder phases by default.
- ``trace``:    a sampled trace from a CSV file (time, deg/s), shifted by start_s.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import (
    BaseModel,
    Field,
    PrivateAttr,
    ValidationInfo,
    model_validator,
)

from harness.core.errors import HarnessError
from harness.core.inputfiles import FORMAT_CONFIG, MAX_CSV_BYTES, decode_text, read_capped

DEG = np.pi / 180.0
# Physical ranges of every input field (the card's JSON Schema states them as minimum/maximum):
MAX_TIME_S = 600.0        # s: the longest card (start, width and duration of an input)
MAX_RATE_DEG_S = 360.0    # deg/s: |rate command|; the T2's knock-it-off default is 200 deg/s
MAX_FREQUENCY_HZ = 100.0  # Hz: the Nyquist frequency of the 200 Hz frame
MAX_PHASE_DEG = 360.0     # deg: |phase|

Seconds = Annotated[float, Field(ge=0.0, le=MAX_TIME_S)]
Span = Annotated[float, Field(gt=0.0, le=MAX_TIME_S)]
Rate = Annotated[float, Field(ge=-MAX_RATE_DEG_S, le=MAX_RATE_DEG_S)]
Frequency = Annotated[float, Field(gt=0.0, le=MAX_FREQUENCY_HZ)]
Phase = Annotated[float, Field(ge=-MAX_PHASE_DEG, le=MAX_PHASE_DEG)]


class _Input(BaseModel):
    """Fields common to every programmed input."""

    model_config = FORMAT_CONFIG

    start_s: Seconds = Field(description="sim time the input starts (s)")

    # Every kind provides `end_s` (s, property) and `evaluate(t) -> rad/s, shape of t`.


def _window(t: np.ndarray, start: float, end: float) -> np.ndarray:
    """Boolean mask of start <= t < end."""
    return (t >= start) & (t < end)


def _steps(t: np.ndarray, start: float, width: float, levels: tuple[float, ...]) -> np.ndarray:
    """Piecewise-constant signal: ``levels[k]`` on [start + k w, start + (k+1) w)."""
    out = np.zeros_like(t)
    k = np.floor((t - start) / width)
    for i, level in enumerate(levels):
        out = np.where(k == i, level, out)
    # Guard the boundaries against rounding of (t - start) / width.
    return np.where(_window(t, start, start + width * len(levels)), out, 0.0)


class Doublet(_Input):
    """+A for width_s, then -A for width_s (integrates to zero)."""

    kind: Literal["doublet"]
    width_s: Span = Field(description="duration of each half (s)")
    amplitude_deg_s: Rate = Field(description="first-half rate command (deg/s), signed")

    @property
    def end_s(self) -> float:
        return self.start_s + 2.0 * self.width_s

    def evaluate(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        a = self.amplitude_deg_s * DEG
        return _steps(t, self.start_s, self.width_s, (a, -a))


class ThreeTwoOneOne(_Input):
    """3-2-1-1: +A for 3w, -A for 2w, +A for w, -A for w."""

    kind: Literal["3-2-1-1"]
    width_s: Span = Field(description="unit pulse width w (s); total length 7 w")
    amplitude_deg_s: Rate = Field(description="rate command of the first step (deg/s), signed")

    @property
    def end_s(self) -> float:
        return self.start_s + 7.0 * self.width_s

    def evaluate(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        a = self.amplitude_deg_s * DEG
        return _steps(t, self.start_s, self.width_s, (a, a, a, -a, -a, a, -a))


class Pulse(_Input):
    """A single rectangular pulse of amplitude A and width w."""

    kind: Literal["pulse"]
    width_s: Span = Field(description="pulse width (s)")
    amplitude_deg_s: Rate = Field(description="rate command (deg/s), signed")

    @property
    def end_s(self) -> float:
        return self.start_s + self.width_s

    def evaluate(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.where(_window(t, self.start_s, self.end_s), self.amplitude_deg_s * DEG, 0.0)


class Sine(_Input):
    """A sin(2 pi f (t - start) + phase) for duration_s."""

    kind: Literal["sine"]
    frequency_hz: Frequency
    duration_s: Span
    amplitude_deg_s: Rate
    phase_deg: Phase = 0.0

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def evaluate(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        tau = t - self.start_s
        y = np.sin(2 * np.pi * self.frequency_hz * tau + self.phase_deg * DEG)
        return np.where(_window(t, self.start_s, self.end_s), self.amplitude_deg_s * DEG * y, 0.0)


class Chirp(_Input):
    """Frequency sweep from f0_hz to f1_hz over duration_s, starting at zero phase.

    linear: f(tau) = f0 + (f1 - f0) tau / T, phi = 2 pi (f0 tau + (f1 - f0) tau^2 / (2T));
    log:    f(tau) = f0 k^(tau/T), k = f1/f0, phi = 2 pi f0 T (k^(tau/T) - 1) / ln k.
    """

    kind: Literal["chirp"]
    f0_hz: Frequency
    f1_hz: Frequency
    duration_s: Span
    amplitude_deg_s: Rate
    sweep: Literal["linear", "log"] = "linear"

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def frequency_hz(self, t: np.ndarray | float) -> np.ndarray:
        """Instantaneous frequency (Hz) at sim time(s) `t` (inside the sweep)."""
        tau = np.clip(np.asarray(t, dtype=float) - self.start_s, 0.0, self.duration_s)
        x = tau / self.duration_s
        if self.sweep == "linear":
            return self.f0_hz + (self.f1_hz - self.f0_hz) * x
        return self.f0_hz * (self.f1_hz / self.f0_hz) ** x

    def evaluate(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        tau = np.clip(t - self.start_s, 0.0, self.duration_s)
        f0, f1, big_t = self.f0_hz, self.f1_hz, self.duration_s
        if self.sweep == "linear" or np.isclose(f0, f1):
            phase = 2 * np.pi * (f0 * tau + (f1 - f0) * tau**2 / (2 * big_t))
        else:
            k = f1 / f0
            x = tau / big_t
            # k ** x in Python's float power (libm pow) for an array too: numpy's vectorised
            # pow differs from it in the last bit, and a time alone (np.float64) takes it.
            growth = (np.array([k ** v for v in x.ravel().tolist()]).reshape(x.shape)
                      if np.ndim(x) else k ** x)
            phase = 2 * np.pi * f0 * big_t * (growth - 1.0) / np.log(k)
        y = self.amplitude_deg_s * DEG * np.sin(phase)
        return np.where(_window(t, self.start_s, self.end_s), y, 0.0)


class Multisine(_Input):
    """Sum of sines sum_k A_k sin(2 pi f_k tau + phi_k) for duration_s.

    ``phases_deg: schroeder`` uses Schroeder's low-peak-factor phases
    phi_k = -pi k (k - 1) / N (k = 1..N) for equal amplitudes.
    """

    kind: Literal["multisine"]
    frequencies_hz: list[Frequency] = Field(min_length=1, max_length=1000)
    amplitudes_deg_s: list[Rate] = Field(min_length=1, max_length=1000)
    phases_deg: list[Phase] | Literal["schroeder"] = "schroeder"
    duration_s: Span

    @model_validator(mode="after")
    def _same_lengths(self) -> Multisine:
        n = len(self.frequencies_hz)
        if len(self.amplitudes_deg_s) != n:
            raise ValueError(f"amplitudes_deg_s has {len(self.amplitudes_deg_s)} entries, "
                             f"frequencies_hz has {n}")
        if isinstance(self.phases_deg, list) and len(self.phases_deg) != n:
            raise ValueError(f"phases_deg has {len(self.phases_deg)} entries, "
                             f"frequencies_hz has {n}")
        return self

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def phases_rad(self) -> np.ndarray:
        """Component phases (rad), shape (N,)."""
        n = len(self.frequencies_hz)
        if self.phases_deg == "schroeder":
            k = np.arange(1, n + 1)
            return -np.pi * k * (k - 1) / n
        return np.asarray(self.phases_deg) * DEG

    def evaluate(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        tau = (t - self.start_s)[..., None]
        f = np.asarray(self.frequencies_hz)
        a = np.asarray(self.amplitudes_deg_s) * DEG
        y = np.sum(a * np.sin(2 * np.pi * f * tau + self.phases_rad()), axis=-1)
        return np.where(_window(t, self.start_s, self.end_s), y, 0.0)


class Trace(_Input):
    """A sampled rate-command trace from a CSV file (relative to the card's folder).

    The CSV has a header row; ``time_column`` holds seconds from the trace start and
    ``value_column`` the command in deg/s. Between samples the command is interpolated
    linearly (``linear``) or held (``hold``); outside the trace it is zero.
    """

    kind: Literal["trace"]
    file: str = Field(min_length=1, max_length=255)
    time_column: str = Field(default="t_s", max_length=255)
    value_column: str = Field(default="rate_deg_s", max_length=255)
    interpolation: Literal["linear", "hold"] = "linear"

    _t: np.ndarray = PrivateAttr(default_factory=lambda: np.zeros(0))
    _v: np.ndarray = PrivateAttr(default_factory=lambda: np.zeros(0))

    @model_validator(mode="after")
    def _load(self, info: ValidationInfo) -> Trace:
        base = Path((info.context or {}).get("base_dir", "."))
        t, v = read_trace_csv(base / self.file, self.time_column, self.value_column)
        self._t, self._v = t, v * DEG
        return self

    @property
    def end_s(self) -> float:
        return self.start_s + float(self._t[-1])

    def evaluate(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        tau = t - self.start_s
        if self.interpolation == "linear":
            y = np.interp(tau, self._t, self._v)
        else:
            idx = np.clip(np.searchsorted(self._t, tau, side="right") - 1, 0, len(self._t) - 1)
            y = self._v[idx]
        inside = (tau >= self._t[0]) & (tau <= self._t[-1])
        return np.where(inside, y, 0.0)


def read_trace_csv(path: Path, time_column: str,
                   value_column: str) -> tuple[np.ndarray, np.ndarray]:
    """Read (t_s, value) columns of a CSV trace (at most MAX_CSV_BYTES); ValueError naming
    the problem. Times must be finite, start >= 0, increase and end by MAX_TIME_S; values
    finite and within +-MAX_RATE_DEG_S."""
    name = repr(str(path))
    try:
        text = decode_text(read_capped(path, "trace file", MAX_CSV_BYTES), path, "trace file")
        rows = list(csv.DictReader(io.StringIO(text, newline="")))
    except HarnessError as exc:
        raise ValueError(str(exc)) from None
    except csv.Error as exc:
        raise ValueError(f"trace file {name} is not CSV: {exc}") from None
    if not rows:
        raise ValueError(f"trace file {name} has no data rows")
    for col in (time_column, value_column):
        if col not in rows[0]:
            raise ValueError(f"trace file {name} has no column {col!r}")
    try:
        t = np.array([float(r[time_column]) for r in rows])
        v = np.array([float(r[value_column]) for r in rows])
    except (TypeError, ValueError):
        raise ValueError(f"trace file {name} has a non-numeric value") from None
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise ValueError(f"trace file {name} has a non-finite value (NaN or inf)")
    if len(t) < 2 or np.any(np.diff(t) <= 0) or t[0] < 0 or t[-1] > MAX_TIME_S:
        raise ValueError(f"trace file {name}: times must start >= 0, increase and end by "
                         f"{MAX_TIME_S:g} s")
    if np.max(np.abs(v)) > MAX_RATE_DEG_S:
        raise ValueError(f"trace file {name}: a rate command beyond +-{MAX_RATE_DEG_S:g} deg/s "
                         f"(got {v[np.argmax(np.abs(v))]:g})")
    return t, v


TestInput = Annotated[
    Doublet | ThreeTwoOneOne | Pulse | Sine | Chirp | Multisine | Trace,
    Field(discriminator="kind"),
]

AXES: tuple[str, ...] = ("p", "q", "r")


def rate_command(inputs: dict[str, list], t: np.ndarray | float) -> np.ndarray:
    """Sum of the inputs per axis at time(s) `t`: shape ``t.shape + (3,)``, rad/s, [p, q, r]."""
    t = np.asarray(t, dtype=float)
    out = np.zeros(t.shape + (3,))
    for i, axis in enumerate(AXES):
        for pti in inputs.get(axis, ()):
            out[..., i] += pti.evaluate(t)
    return out
