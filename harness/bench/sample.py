"""A benchmark leg's samples and what is printed of them: median, min and max of N runs of
the leg, of its baseline (measured in the same process, sample by sample just before the
leg's) and of their ratio, taken pair by pair so that a drift of the machine's speed moves
both alike."""

from __future__ import annotations

import os
import statistics
from dataclasses import dataclass, field


def spread(values: list[float]) -> dict[str, float]:
    """{median, min, max} of `values` (at least one)."""
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def ratio_text(values: list[float]) -> str:
    """`values` (ratios) as printed: "median [min, max]", three decimals."""
    s = spread(values)
    return f"{s['median']:.3f} [{s['min']:.3f}, {s['max']:.3f}]"


@dataclass
class Leg:
    """One leg: `values` (in `unit`), the `baseline` named `baseline_name` (same unit or its
    own `baseline_unit`) and `ratios` (what `ratio_name` says), one of each per sample."""

    name: str
    unit: str
    baseline_name: str
    ratio_name: str
    values: list[float] = field(default_factory=list)
    baseline: list[float] = field(default_factory=list)
    ratios: list[float] = field(default_factory=list)
    baseline_unit: str = ""
    goal: str = ""
    extra: dict = field(default_factory=dict)  # labelled figures beside the leg's own

    def add(self, value: float, baseline: float, ratio: float) -> None:
        self.values.append(value)
        self.baseline.append(baseline)
        self.ratios.append(ratio)

    def to_dict(self) -> dict:
        return {"leg": self.name, "unit": self.unit, "samples": len(self.values),
                "value": spread(self.values),
                "baseline": {"name": self.baseline_name,
                             "unit": self.baseline_unit or self.unit,
                             **spread(self.baseline)},
                "ratio": {"name": self.ratio_name, **spread(self.ratios)},
                "goal": self.goal, "extra": self.extra}

    def lines(self) -> list[str]:
        """The leg as printed: value, baseline and ratio, each median [min, max]."""
        v, b = spread(self.values), spread(self.baseline)
        out = [f"{self.name} ({len(self.values)} samples)",
               f"  {_fmt(v)} {self.unit}",
               f"  baseline {self.baseline_name}: {_fmt(b)} {self.baseline_unit or self.unit}",
               f"  ratio {self.ratio_name}: {ratio_text(self.ratios)}"
               + (f"   goal {self.goal}" if self.goal else "")]
        for key, value in self.extra.items():
            out.append(f"  {key}: {value}")
        return out


def _fmt(s: dict[str, float]) -> str:
    return f"{s['median']:.4g} [{s['min']:.4g}, {s['max']:.4g}]"


def machine() -> dict:
    """Where the figures were measured: cores this process may use, load averages."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"cores": cores, "cpu_count": os.cpu_count(), "loadavg": list(os.getloadavg())}
