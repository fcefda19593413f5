"""The names of a run's metrics: what a pass criterion may read, and the card's thresholds.

The vocabulary a card is checked against when it is loaded (`harness.cards.criteria`,
`harness.cards.card`); the metrics themselves are computed from a recorded history by
`harness.flight.metrics`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from harness.aircraft.surfaces import SEGMENTS, SURFACE_GROUPS
from harness.cards.inputs import AXES

ERROR_GROUPS: tuple[str, ...] = ("rms_error", "peak_error", "rms_ref_error", "peak_ref_error")
PER_AXIS_GROUPS: tuple[str, ...] = (*ERROR_GROUPS, "final_rms_error")
SURFACE_METRIC_GROUPS: tuple[str, ...] = ("rms_surface_rate", "saturated_s", "rate_saturated_s")
# whether the rate error decays (harness.flight.metrics.oscillation): per axis, numbers
OSCILLATION_GROUPS: tuple[str, ...] = ("tail_rms_ratio", "tail_quiet_ratio", "tail_crossings")
SCALARS: tuple[str, ...] = ("flown_s", "verdict")
# what a plant-input OMS measures (harness.flight.identification; a card with an excitation):
# identified.<name>, SI, dB and deg where named
IDENTIFIED: tuple[str, ...] = ("delay_margin_s", "delay_margin_std_s", "delay_margin_floor_s",
                               "disk_alpha", "disk_alpha_std", "disk_gain_margin_db",
                               "disk_phase_margin_deg",
                               # the identified model's (`harness.flight.identified_run`)
                               "model_delay_margin_s", "model_disk_alpha")
STRING_METRICS: tuple[str, ...] = ("verdict",)  # every other metric is a number (or None)


@dataclass(frozen=True)
class MetricSettings:
    """Thresholds of the recovery and saturation metrics (card units)."""

    recovery_band_deg_s: float = 2.0
    recovery_band_fraction: float = 0.1
    recovery_hold_s: float = 1.0
    saturation_tolerance_deg: float = 0.1
    settle_window_s: float = 2.0
    oscillation_window_s: float = 3.0  # the tail whose rate error is set against the run's


def window_names(n_onsets: int) -> tuple[str, ...]:
    """Names of the windows for `n_onsets` distinct fault onsets."""
    return ("pre_fault",) + tuple(f"fault_{k}" for k in range(1, n_onsets + 1))


def is_known_metric(path: Sequence[str], n_onsets: int, identified: bool = False) -> bool:
    """Whether `path` (below the controller name) names a metric this module computes
    (`identified`: the card has a plant-input excitation, so ``identified.*`` exist)."""
    path = tuple(path)
    if identified and len(path) == 2 and path[0] == "identified":
        return path[1] in IDENTIFIED
    members = {*SEGMENTS, *SURFACE_GROUPS}
    if len(path) == 1:
        return path[0] in SCALARS
    if len(path) == 2:
        return ((path[0] in (*PER_AXIS_GROUPS, *OSCILLATION_GROUPS) and path[1] in AXES)
                or (path[0] in SURFACE_METRIC_GROUPS and path[1] in members))
    if len(path) == 3 and path[0] == "recovery_time_s":
        return path[1] in window_names(n_onsets)[1:] and path[2] in AXES
    if len(path) == 4 and path[0] == "windows":
        return (path[1] in window_names(n_onsets) and path[2] in ERROR_GROUPS
                and path[3] in AXES)
    return False
