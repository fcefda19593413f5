"""A reproducible seed example: cases x laws, the seed's claim, and how to check it."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from harness.reproduce.runner import Case, RunResult, SampledLaw, run_case

Results = dict[tuple[str, str], RunResult]


@dataclass(frozen=True)
class ClaimCheck:
    """One of the seed's claims, whether it holds in our reproduction, and the numbers."""

    claim: str
    holds: bool
    evidence: str


@dataclass(frozen=True)
class Scenario:
    """A named seed example (e.g. `wing-rock-kf-emod`, Section 2.4.1).

    cases() builds the situations; laws are (label, factory) pairs, each flown on every case
    unless `pairs` restricts which laws fly which case; check(results) returns the claims.
    `choices` lists values the seed leaves out and that we chose.
    """

    name: str
    section: str
    summary: str
    dt: float
    duration: float
    cases: Callable[[], Sequence[Case]]
    laws: Sequence[tuple[str, Callable[[], SampledLaw]]]
    check: Callable[[Results], list[ClaimCheck]]
    choices: Sequence[str] = ()
    pairs: Callable[[str, str], bool] | None = None
    method: str = "RK4 truth at dt, law sampled every dt (zero-order hold)"

    def run(self, duration_scale: float = 1.0) -> Results:
        """Fly every (case, law) pair; `duration_scale` < 1 gives the short versions."""
        if not 0.0 < duration_scale <= 1.0:
            raise ValueError(f"duration_scale must be in (0, 1], got {duration_scale}")
        results: Results = {}
        duration = self.duration * duration_scale
        for case in self.cases():
            for label, factory in self.laws:
                if self.pairs is not None and not self.pairs(case.label, label):
                    continue
                results[(case.label, label)] = run_case(case, label, factory(), duration,
                                                        self.dt)
        return results
