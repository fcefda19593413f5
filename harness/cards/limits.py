"""Knock-it-off limits: the envelope a run must stay in, checked every frame.

A frame is anything with the SensorFrame attributes (SI, radians): t, phi, alpha, az, h, p,
q, r. Load factor is n_z = -az / g0 with az the body-z specific force (accelerometer,
+ down), so level flight reads n_z = +1. The first limit exceeded ends the run with a
`KnockItOff` verdict carrying the limit, the value and the sim time; the runner keeps the
data recorded up to and including that frame. A NaN value exceeds every limit.

A run whose state or commands become non-finite (NaN, inf) ends with the verdict
``diverged`` (`nonfinite` finds them, cheaply enough to run on every frame).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, Field, model_validator

from harness.aircraft import fast_paths
from harness.cards.inputs import MAX_RATE_DEG_S
from harness.core.inputfiles import FORMAT_CONFIG, Bounded

G0 = 9.80665
FT = 0.3048
DEG = math.pi / 180.0

COMPLETED = "completed"
DIVERGED = "diverged"


def nonfinite(values: np.ndarray, names: Sequence[str]) -> str | None:
    """None when every value of the 1-D float array is finite, else ``"name=value, ..."`` of
    (up to three of) the non-finite ones."""
    fast = fast_paths.frame  # a float64 vector checked in C (a tested copy of this answer)
    if fast is not None and fast.all_finite(values):
        return None
    s = values.dot(values)  # one cheap reduction per frame; NaN/inf propagate
    if s - s == 0.0:
        return None
    bad = [f"{n}={v}" for n, v in zip(names, values.tolist(), strict=True)
           if not math.isfinite(v)]
    return ", ".join(bad[:3]) if bad else None  # no bad value: the squares overflowed


@dataclass(frozen=True)
class KnockItOff:
    """Verdict of a run ended by a limit: which one, the value, the bound, when (s)."""

    limit: str
    value: float
    bound: float
    t: float
    unit: str

    @property
    def verdict(self) -> str:
        """Short verdict string, e.g. ``knock-it-off:bank``."""
        return f"knock-it-off:{self.limit}"

    def __str__(self) -> str:
        return (f"knock-it-off: {self.limit} {self.value:.4g} {self.unit} beyond "
                f"{self.bound:.4g} {self.unit} at t={self.t:.3f} s")


class Range(BaseModel):
    """An allowed interval [min, max]."""

    model_config = FORMAT_CONFIG
    min: Bounded
    max: Bounded

    @model_validator(mode="after")
    def _ordered(self) -> Range:
        if not self.min < self.max:
            raise ValueError(f"min ({self.min}) must be below max ({self.max})")
        return self


class Limits(BaseModel):
    """Knock-it-off limits (card units). Defaults suit the T2 at up-and-away test points."""

    model_config = FORMAT_CONFIG

    bank_deg: float = Field(default=60.0, gt=0.0, le=180.0, description="|phi| limit (deg)")
    alpha_deg: Range = Range(min=-5.0, max=14.0)
    load_factor_g: Range = Range(min=-1.0, max=3.5)
    alt_ft: Range = Range(min=200.0, max=20000.0)
    p_deg_s: float = Field(default=200.0, gt=0.0, le=MAX_RATE_DEG_S,
                           description="|roll rate| limit (deg/s)")
    q_deg_s: float = Field(default=100.0, gt=0.0, le=MAX_RATE_DEG_S,
                           description="|pitch rate| limit (deg/s)")
    r_deg_s: float = Field(default=100.0, gt=0.0, le=MAX_RATE_DEG_S,
                           description="|yaw rate| limit (deg/s)")

    def check(self, frame) -> KnockItOff | None:
        """The first limit `frame` exceeds, or None. Pure: no state between frames."""
        t = float(frame.t)
        bank = abs(frame.phi) / DEG
        if not bank <= self.bank_deg:
            return KnockItOff("bank", bank, self.bank_deg, t, "deg")
        checks = (
            ("alpha", frame.alpha / DEG, self.alpha_deg, "deg"),
            ("load_factor", -frame.az / G0, self.load_factor_g, "g"),
            ("altitude", frame.h / FT, self.alt_ft, "ft"),
        )
        for name, value, rng, unit in checks:
            if value < rng.min:
                return KnockItOff(name, value, rng.min, t, unit)
            if not value <= rng.max:
                return KnockItOff(name, value, rng.max, t, unit)
        for axis, bound in (("p", self.p_deg_s), ("q", self.q_deg_s), ("r", self.r_deg_s)):
            rate = abs(getattr(frame, axis)) / DEG
            if not rate <= bound:
                return KnockItOff(f"{axis}_rate", rate, bound, t, "deg/s")
        return None

    def checker(self) -> LimitCheck:
        """This card's limits as plain numbers, for a check every frame (`LimitCheck`)."""
        return LimitCheck(self)

    def margins(self, frame) -> list[tuple[str, float, str]]:
        """(limit, distance to its nearer bound, unit) of every limit at `frame` (card
        units; negative: exceeded), for a live display."""
        out = [("bank", self.bank_deg - abs(frame.phi) / DEG, "deg")]
        for name, value, rng, unit in (
                ("alpha", frame.alpha / DEG, self.alpha_deg, "deg"),
                ("load_factor", -frame.az / G0, self.load_factor_g, "g"),
                ("altitude", frame.h / FT, self.alt_ft, "ft")):
            out.append((name, min(value - rng.min, rng.max - value), unit))
        for axis, bound in (("p", self.p_deg_s), ("q", self.q_deg_s), ("r", self.r_deg_s)):
            out.append((f"{axis}_rate", bound - abs(getattr(frame, axis)) / DEG, "deg/s"))
        return out


class LimitCheck:
    """`Limits.check` for every frame of a flight: the bounds read once into plain floats.

    `__call__(frame)` evaluates the same expressions on the frame as `Limits.check` (so a
    value on a bound or NaN is judged the same) and, only when one is outside, asks
    `Limits.check` which limit it is: the same `KnockItOff`, or None.
    """

    def __init__(self, limits: Limits) -> None:
        self.limits = limits
        self._bounds = (limits.bank_deg, limits.alpha_deg.min, limits.alpha_deg.max,
                        limits.load_factor_g.min, limits.load_factor_g.max,
                        limits.alt_ft.min, limits.alt_ft.max,
                        limits.p_deg_s, limits.q_deg_s, limits.r_deg_s)
        # the same bounds and the constants the expressions use, for the C copy of
        # `__call__` (harness.aircraft._frame.within_limits)
        self.native_bounds = self._bounds + (DEG, G0, FT)

    def __call__(self, frame) -> KnockItOff | None:
        bank, a_lo, a_hi, n_lo, n_hi, h_lo, h_hi, p_max, q_max, r_max = self._bounds
        if (abs(frame.phi) / DEG <= bank and a_lo <= frame.alpha / DEG <= a_hi
                and n_lo <= -frame.az / G0 <= n_hi and h_lo <= frame.h / FT <= h_hi
                and abs(frame.p) / DEG <= p_max and abs(frame.q) / DEG <= q_max
                and abs(frame.r) / DEG <= r_max):
            return None
        return self.limits.check(frame)

