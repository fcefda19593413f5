"""`harness identify --sliding`: the plant-input margins over sliding windows of whole OMS
periods through a run (for example through a fault onset), stamped in sim time, with the
run's fault changes as flown (`controllers.identification.sliding_window`); the identified
model per window is `harness.flight.identified_run.sliding_with_model`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.design import Design
from controllers.identification.errors import IdentificationInputError
from controllers.identification.sliding_window import (
    DEFAULT_PERIODS,
    WindowMargins,
    sliding_margins,
)
from harness.core.errors import HarnessError
from harness.flight import record
from harness.flight.identification import (
    DESIGN_FILE,
    MARGIN_DRAWS,
    LinearPrediction,
    ModelMargins,
    RunExcitation,
    linear_prediction,
    run_column,
)

FAULT_EVENT = re.compile(r"t=(?P<t>[0-9.]+)s faults: (?P<names>.+)")  # card_aircraft's events


@dataclass(frozen=True)
class SlidingIdentification:
    """`harness identify --sliding`: the margins of every sliding window of a run's OMS."""

    folder: Path
    law: str
    excitation: RunExcitation
    periods: int
    step_s: float
    windows: tuple[WindowMargins, ...]            # stamped in sim time (s)
    linear: LinearPrediction | None
    fault_changes: tuple[tuple[float, str], ...]  # (sim time s, the faults active from then)
    changed_inside: tuple[bool, ...]              # per window: a fault change after its start
    # per window, the identified model's margins (`harness.flight.identified_run`)
    model_windows: tuple[ModelMargins | None, ...] = ()
    model_loop: str = "none: not computed"


def step_frames_of(step_s: float, dt_s: float) -> int:
    """The sliding step in frames: a positive, finite whole number of frames of dt_s seconds."""
    if not (isinstance(step_s, (int, float)) and math.isfinite(step_s) and step_s > 0.0):
        raise HarnessError(f"--step-s must be a positive finite number of seconds, not "
                           f"{step_s!r}")
    frames = round(step_s / dt_s)
    if frames < 1 or abs(frames * dt_s - step_s) > 1e-9 * max(1.0, step_s):
        raise HarnessError(f"--step-s {step_s:g} s is not a whole number of the run's "
                           f"{dt_s:g} s frames")
    return frames


def fault_changes(manifest: dict) -> tuple[tuple[float, str], ...]:
    """When the run's active faults changed, as flown: (sim time s, 'cm_alpha, cl_p' or
    'none'), from the manifest's events (`harness.flight.card_aircraft`)."""
    out = []
    for event in manifest.get("events") or ():
        m = FAULT_EVENT.fullmatch(str(event))
        if m:
            out.append((float(m["t"]), m["names"]))
    return tuple(out)


def sliding_run(folder: str | Path, periods: int = DEFAULT_PERIODS, step_s: float | None = None,
                draws: int = MARGIN_DRAWS) -> SlidingIdentification:
    """The plant-input margins over sliding windows of `periods` whole OMS periods, stepped by
    `step_s` (default one period), over the run's windows after the first (its start
    transient dropped, as `identify_run`); one-line HarnessError for bad input."""
    folder = Path(folder)
    manifest, history = record.read_run(folder)
    ex = RunExcitation.from_manifest(folder, manifest)
    step = ex.window_frames if step_s is None else step_frames_of(step_s, ex.dt_s)
    n0, n1 = ex.analysed
    r = np.column_stack([run_column(history, f"oms_{c}", folder, n1)[n0:n1] for c in ex.channels])
    u = np.column_stack([run_column(history, f"u_plant_{c}", folder, n1)[n0:n1]
                         for c in ex.channels])
    law = str((manifest.get("controller") or {}).get("law", ""))
    try:
        windows = sliding_margins(r, u, ex.dt_s, ex.window_frames, ex.harmonics, periods, step,
                                  n0 * ex.dt_s, draws, int(manifest.get("seed", 0)),
                                  ex.channels)
    except IdentificationInputError as exc:
        raise HarnessError(f"run {folder}: {exc}") from None
    linear = None
    if (folder / DESIGN_FILE).is_file():
        design = Design.from_json((folder / DESIGN_FILE).read_text())
        linear = linear_prediction(design, law, ex.channels, windows[0].margins.frequencies_rad_s,
                                   gains=(manifest.get("controller") or {}).get("gains"))
    changes = fault_changes(manifest)
    frames = [round(c / ex.dt_s) for c, _ in changes]  # the events' frames (ms-rounded times)
    inside = tuple(any(n0 + w.start_frame < k < n0 + w.start_frame + w.frames for k in frames)
                   for w in windows)
    return SlidingIdentification(folder, law, ex, periods, step * ex.dt_s, windows, linear,
                                 changes, inside)
