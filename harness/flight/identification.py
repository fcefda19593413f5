"""What one flown OMS maneuver measures: the plant-input margins and the pitch and roll
derivatives of a run, with the linear model's prediction and the simulation's truth beside them.

Reads a run's manifest (``excitation``, written by `harness.flight.runner` from the card's
`harness.flight.plan.PlantExcitation`) and time history (``oms_<ch>``, ``u_plant_<ch>``, the
true states and surface positions, `harness.core.columns`); the numerics are
`controllers.identification` (docs/guide/identification.md):

- margins: `estimate_response` from the injected r to the plant input u = v + r over the whole
  windows after the first (its start transient dropped), then `plant_input_margins` (L = S^-1 - I);
- prediction: the design's linear loop at the plant input (`controllers.analysis`, the frozen
  adaptive element for DF-MRAC), seen through the same channels: S_n = P (I + L)^-1 D with D
  the channels' directions in the design's channel space and P its pseudo-inverse (for the
  baseline, whose output lies in the span of the ganging, exact: push-through identity); with
  the run's faults in force, the same law around the faulted airframe
  (`harness.flight.faulted_loop`: re-linearized, the input latency as e^{-s tau});
- derivatives: `estimate_rows` with the measured angular accelerations (``pdot qdot rdot``,
  what JSBSim computed in the frame at the state it propagated to first, the next row's,
  with the frame's surface positions; the
  j w X form would see its Adams-Bashforth integrator's lag, measured: C_m_q 21 % low) on the
  moment rows in coefficient form (Klein and Morelli,
  *Aircraft System Identification*, 2006, eqs 3.35: I_yy q_dot = qbar S c C_m and
  I_xx p_dot - I_xz r_dot = qbar S b C_l, the gyroscopic products left out as second order),
  regressed on alpha, q c / 2V, the symmetric elevator; beta, p b / 2V, r b / 2V, antisymmetric
  aileron, rudder (surface positions, rad), so the estimates are C_m_alpha, C_m_q, ... directly;
  the body rates measured (as a flight test has them) or, `air_relative`, those the aero model
  used (``p_aero q_aero r_aero``: less the rotational turbulence, which only a simulation knows);
  by least squares, or by instrumental variables with given instruments;
- truth: central differences of JSBSim's aero moment coefficients at the trim, with the card's
  aero-method C_m_alpha fraction and C_l_p increment (`harness.cards.faults`) applied
  (`harness.flight.identification_truth`).

The sliding windows are `harness.flight.sliding_identification`; the truth, the identified
model and a run folder read as `harness identify` reads it, `harness.flight.identified_run`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Protocol

import numpy as np
import pandas as pd

from controllers.analysis import adaptive_loop_gain, baseline_loop_gain
from controllers.design import Design
from controllers.identification.equation_error import RowEstimate, estimate_rows
from controllers.identification.errors import IdentificationInputError
from controllers.identification.frequency_response import (
    ResponseEstimate,
    estimate_response,
    fourier_at,
)
from controllers.identification.loop_margins import (
    IdentifiedMargins,
    plant_input_margins,
    single_loops,
)
from controllers.margins import (
    LoopMargin,
    common_delay_margin,
    disk_margin_of,
    margins_from_loop_gain,
)
from harness.aircraft.surfaces import SEGMENTS
from harness.cards.metric_names import IDENTIFIED
from harness.core.errors import HarnessError
from harness.flight import record

LINEAR_LAWS = ("baseline", "dfmrac", "dfmrac_alr", "mrac")  # laws with a linear loop
MARGIN_DRAWS = 200
FT = 0.3048  # m per ft
DESIGN_FILE = "design.json"  # the run's design, written beside its record (runner)
# the derivatives estimated: row -> regressors (coefficient names of each regressor)
PITCH_ROW = ("alpha", "q_hat", "delta_e")
ROLL_ROW = ("beta", "p_hat", "r_hat", "delta_a", "delta_r")
COEFFICIENTS = {"alpha": "C_m_alpha", "q_hat": "C_m_q", "delta_e": "C_m_delta_e",
                "beta": "C_l_beta", "p_hat": "C_l_p", "r_hat": "C_l_r", "delta_a": "C_l_delta_a",
                "delta_r": "C_l_delta_r"}
REPORTED = tuple(COEFFICIENTS.values())   # every row's, in row order
UNDAMAGED_LOOP = "the design's (undamaged T2, design.json)"
# the body rates the derivatives are regressed on (`RunIdentification.rates`)
MEASURED_RATES = "the measured body rates p, q, r (as a flight test has them)"
# how the derivatives were estimated (`RunIdentification.estimator`)
LEAST_SQUARES = "least squares"
INSTRUMENTAL = ("instrumental variables (the instruments: the undamaged model's closed-loop "
                "response to the OMS)")
AIR_RELATIVE_RATES = ("the aero model's air-relative body rates p_aero, q_aero, r_aero "
                      "(less the rotational turbulence: simulation truth)")


class UnmodelledFault(HarnessError):
    """A run's fault state holds a fault no linear loop models (message: which)."""


class LinearPlant(Protocol):
    """An airframe for the linear prediction in place of the design's own
    (`harness.flight.faulted_loop.FaultedPlant`)."""

    def response(self, w: np.ndarray) -> np.ndarray:
        """(len(w), 9, M) its response at jw in the design's coordinates."""

    def label(self) -> str:
        """Which loop it is, in words."""


@dataclass(frozen=True)
class RunExcitation:
    """The manifest's ``excitation``: channels, frames and harmonics of the flown OMS."""

    channels: tuple[str, ...]
    dt_s: float
    start_frame: int
    window_frames: int
    windows: int
    harmonics: tuple[tuple[int, ...], ...]
    relative_peak_factors: tuple[float, ...]

    @property
    def analysed(self) -> tuple[int, int]:
        """Frames [n0, n1) analysed: every window but the first."""
        return (self.start_frame + self.window_frames,
                self.start_frame + self.windows * self.window_frames)

    @classmethod
    def from_manifest(cls, folder: Path, manifest: dict) -> RunExcitation:
        ex = manifest.get("excitation")
        if not isinstance(ex, dict):
            raise HarnessError(f"run {folder} flew no plant-input excitation (its card has no "
                               f"'excitation:'); nothing to identify")
        try:
            return cls(tuple(map(str, ex["channels"])), float(ex["dt_s"]),
                       int(ex["start_frame"]), int(ex["window_frames"]), int(ex["windows"]),
                       tuple(tuple(int(k) for k in ks) for ks in ex["harmonics"]),
                       tuple(float(r) for r in ex["relative_peak_factors"]))
        except (KeyError, TypeError, ValueError):
            raise HarnessError(f"run {folder}: the manifest's excitation is malformed") from None


@dataclass(frozen=True)
class LinearPrediction:
    """The design's plant-input loop seen through the excitation channels."""

    frequencies_rad_s: np.ndarray          # (K,)
    return_ratio: np.ndarray               # (K, n, n)
    loops: tuple[LoopMargin, ...]
    common_delay_margin_s: float | None
    disk_alpha: float
    disk_gain_margin_db: float | None
    disk_phase_margin_deg: float
    fine_rad_s: np.ndarray                 # (K',) the grid of the margins
    fine_single_loops: np.ndarray          # (K', n) l_i with the others closed


@dataclass(frozen=True)
class ModelMargins:
    """The design's law around an identified model (`harness.flight.identified_model`): its
    linear prediction through the excitation channels (loops, common delay margin, disk
    margin) and the common delay margin's 1 sigma over `draws` draws of the estimates (None:
    fewer than two cross)."""

    prediction: LinearPrediction
    common_delay_margin_std_s: float | None
    draws: int
    coefficients: tuple[str, ...]       # the prior's coefficients replaced by estimates
    latency_s: np.ndarray               # (n,) per excitation channel, beyond the design's
    kept: str                           # what the model keeps of the prior, in words


@dataclass(frozen=True)
class Derivative:
    """One estimated coefficient (1/rad), its standard error and the simulation's truth."""

    name: str
    estimate: float
    standard_error: float
    truth: float | None


@dataclass(frozen=True)
class RunIdentification:
    """Everything `harness identify` reports for one run."""

    folder: Path
    law: str
    excitation: RunExcitation
    response: ResponseEstimate
    margins: IdentifiedMargins
    linear: LinearPrediction | None
    derivatives: tuple[Derivative, ...]
    flight_s: float                         # flight seconds the analysed windows took
    linear_loop: str = UNDAMAGED_LOOP       # which linear loop `linear` is (or why none)
    rates: str = MEASURED_RATES             # the body rates the derivatives were regressed on
    estimator: str = LEAST_SQUARES          # how, in words
    rows: dict[str, RowEstimate] = field(default_factory=dict)  # the equation error's rows
    model: ModelMargins | None = None       # the law around the identified model
    model_loop: str = "none: not computed"  # what `model` is (or why none)


def run_column(history: pd.DataFrame, name: str, folder: Path, n1: int) -> np.ndarray:
    """The run's column `name` as floats; one-line HarnessError if it is missing or shorter
    than the analysed windows' end `n1`."""
    if name not in history.columns:
        raise HarnessError(f"run {folder} has no column {name!r}; it was not flown with a "
                           f"plant-input excitation of this harness")
    x = history[name].to_numpy(dtype=float)
    if len(x) < n1:
        raise HarnessError(f"run {folder} ended at frame {len(x)} before its excitation's "
                           f"last window (frame {n1}); nothing to identify")
    return x


def channel_space_directions(design: Design, channels: tuple[str, ...]) -> np.ndarray:
    """(M, n) the excitation channels' directions in the design's channel space."""
    from harness.cards.excitation import channel_directions

    seg = channel_directions(list(channels), design_channel_set(design))
    return np.linalg.pinv(design.mixing) @ seg


def design_channel_set(design: Design) -> str:
    """The name of the design's channel set (`controllers.channel_sets`)."""
    from controllers.channel_sets import CHANNEL_SETS

    for name, (mixes, _) in CHANNEL_SETS.items():
        if tuple(mixes) == tuple(design.channels):
            return name
    raise HarnessError(f"the run's design has channels {design.channels} of no known set")


def plant_input_loops(design: Design, law: str, channels: tuple[str, ...],
                      plant: LinearPlant | None = None, gains: dict | None = None
                      ) -> Callable[[np.ndarray], np.ndarray]:
    """w (rad/s) -> (len(w), n, n): the design's linear plant-input loop of `law` seen through
    the excitation channels, L_n = S_n^-1 - I with S_n the channel-space sensitivity. `plant`:
    the airframe the law flies (None: the design's own); `gains`: the card controller's
    overrides of the law's parameters (as the shipped factories apply them,
    `controllers.law`)."""
    params = None
    if gains and law != "baseline":
        base = design.mrac if law == "mrac" else design.dfmrac
        params = replace(base, **{k: tuple(v) if isinstance(v, list) else v
                                  for k, v in gains.items()})
    d = channel_space_directions(design, channels)
    p = np.linalg.pinv(d)

    def through_channels(ws: np.ndarray) -> np.ndarray:
        pr = None if plant is None else plant.response(ws)
        full = (baseline_loop_gain(design, ws, pr) if law == "baseline" else
                adaptive_loop_gain(design, law, ws, params, pr))
        eye = np.eye(full.shape[1])[None]
        s_n = p[None] @ np.linalg.inv(eye + full) @ d[None]          # P S D
        return np.linalg.inv(s_n) - np.eye(len(channels))[None]      # L_n = S_n^-1 - I

    return through_channels


MARGIN_GRID_RAD_S = np.logspace(-2, 3, 2001)  # the linear margins' grid (rad/s)


def linear_prediction(design: Design, law: str, channels: tuple[str, ...], w: np.ndarray,
                      plant: LinearPlant | None = None, gains: dict | None = None
                      ) -> LinearPrediction | None:
    """The linear model's plant-input loop through the excitation channels at `w` (rad/s),
    and its margins on a fine grid; None for a law with no linearization. `plant`, `gains`:
    as in `plant_input_loops`."""
    if law not in LINEAR_LAWS:
        return None
    through_channels = plant_input_loops(design, law, channels, plant, gains)
    fine = MARGIN_GRID_RAD_S
    loops = through_channels(fine)
    disk = disk_margin_of(through_channels)
    return LinearPrediction(w, through_channels(w),
                            tuple(margins_from_loop_gain(loops, list(channels), fine)),
                            common_delay_margin(loops, fine), disk.alpha, disk.gain_margin_db,
                            disk.phase_margin_deg, fine, single_loops(loops))


def effector_axes() -> np.ndarray:
    """(16, 3) the ganged roll, pitch and yaw axes (rad of segment per rad): the equation
    error's delta_a, delta_e, delta_r are the segment positions projected on them."""
    from harness.cards.excitation import channel_directions

    return channel_directions(["roll", "pitch", "yaw"], "airstar")


def _effectors(history: pd.DataFrame, trim_deg: dict, n: int) -> dict[str, np.ndarray]:
    """Symmetric elevator, antisymmetric aileron and rudder positions (rad from trim): the
    projections of the segment positions on the ganging's axis directions."""
    axes = effector_axes()                                                  # (16, 3)
    trim = np.radians([trim_deg[s] for s in SEGMENTS])
    # row k: the positions JSBSim's aero used in frame k (with the state of row k + 1)
    pos = np.column_stack([history[f"{s}_pos"].to_numpy(dtype=float)[:n] for s in SEGMENTS])
    eff = (pos - trim) @ np.linalg.pinv(axes).T
    return {"delta_a": eff[:, 0], "delta_e": eff[:, 1], "delta_r": eff[:, 2]}


STATE_COLUMNS = ("p", "q", "r", "alpha", "beta", "V")   # the equation error's state regressors
ACCELERATION_COLUMNS = ("pdot", "qdot", "rdot")         # and its measured derivatives


Instruments = Callable[[np.ndarray, np.ndarray], Mapping[str, np.ndarray]]


def estimate_derivatives(history: pd.DataFrame, ex: RunExcitation, trim: dict,
                         geometry: dict, folder: Path = Path("."),
                         air_relative: bool = False, instruments: Instruments | None = None
                         ) -> dict[str, RowEstimate]:
    """Frequency-domain equation error of the pitch and roll moment rows in coefficient form
    (module docstring) over the analysed windows; `air_relative`: with the body rates the
    aero model used (``<axis>_aero``, recorded with the accelerations) instead of the
    measured ones; `instruments(w (K,) rad/s, R (K, n) the OMS's transforms there)`: the
    instruments of every regressor ({name: (K,) complex}), for instrumental variables
    (`harness.flight.identified_model.closed_loop_instruments`) instead of least squares."""
    n0, n1 = ex.analysed
    c, b = geometry["cbar_ft"], geometry["b_ft"]
    # JSBSim's frame k propagates the state first, then computes the moments and accelerations
    # at the new state with the surface positions of the frame: pdot, qdot, rdot and the
    # positions of row k - 1 go with the state of row k (measured on a calm OMS record:
    # p[k+1] - p[k] = dt pdot[k-1] to 2e-9 of the largest step; paired with row k, calm-air
    # C_m_alpha came out 3.5 % low). n0 > 0: the first window is never analysed.
    h = {k: run_column(history, k, folder, n1)[n0:n1] for k in STATE_COLUMNS}
    h.update({k: run_column(history, k, folder, n1)[n0 - 1:n1 - 1] for k in ACCELERATION_COLUMNS})
    if air_relative:  # recorded with the accelerations: the rows of the state after them
        h.update({k: run_column(history, f"{k}_aero", folder, n1)[n0 - 1:n1 - 1] for k in "pqr"})
    eff = {k: x[n0 - 1:n1 - 1] for k, x in _effectors(history, trim["surfaces"], n1).items()}
    # the frame's own dynamic pressure and airspeed: the T2 has no autothrottle, and the OMS's
    # drag slows it (measured: 50 -> 48 m/s over the 1 deg card, 50 -> 35 m/s at 3 deg), so
    # the trim's would scale the coefficients by (V / V_trim)^2 (density: the trim's, the
    # altitude changes by a few tens of metres)
    v_ft = h["V"] / FT
    qbar = geometry["qbar_psf"] * (v_ft / trim["airspeed_ft_s"]) ** 2
    qsc, qsb = qbar * geometry["S_sqft"] * c, qbar * geometry["S_sqft"] * b
    states = {"m": geometry["iyy"] * h["q"] / qsc,
              "l": (geometry["ixx"] * h["p"] - geometry["ixz"] * h["r"]) / qsb,
              "alpha": h["alpha"], "beta": h["beta"], "q_hat": h["q"] * c / (2 * v_ft),
              "p_hat": h["p"] * b / (2 * v_ft), "r_hat": h["r"] * b / (2 * v_ft)}
    # the measured derivatives of the two moment rows (the other states are regressors only:
    # their derivative columns are not read)
    zero = np.zeros(n1 - n0)
    rates = {"m": geometry["iyy"] * h["qdot"] / qsc,
             "l": (geometry["ixx"] * h["pdot"] - geometry["ixz"] * h["rdot"]) / qsb}
    names = tuple(states)
    x = np.column_stack([states[k] for k in names])
    dx = np.column_stack([rates.get(k, zero) for k in names])
    u = np.column_stack([eff[k] for k in ("delta_e", "delta_a", "delta_r")])
    ks = sorted(k for kk in ex.harmonics for k in kk)
    given = None
    if instruments is not None:
        windows = (n1 - n0) // ex.window_frames
        oms = np.column_stack([run_column(history, f"oms_{c}", folder, n1)[n0:n1]
                               for c in ex.channels])
        w = 2.0 * np.pi * np.asarray(ks, dtype=float) / (ex.window_frames * ex.dt_s)
        given = instruments(w, fourier_at(oms, ex.dt_s, np.asarray(ks) * windows, n1 - n0))
    return estimate_rows(x, u, ex.dt_s, ex.window_frames, ks,
                         {"m": PITCH_ROW, "l": ROLL_ROW}, names,
                         ("delta_e", "delta_a", "delta_r"), derivatives=dx, instruments=given)


def identify_run(folder: str | Path, truth: dict[str, float] | None = None,
                 geometry: dict | None = None, draws: int = MARGIN_DRAWS,
                 plant_for: Callable[[Design], LinearPlant | None] | None = None,
                 air_relative: bool = False, instruments: Instruments | None = None
                 ) -> RunIdentification:
    """Identify a recorded run (a `harness run` run folder). `geometry` (qbar, S, c, b,
    inertias at the trim: `harness.flight.identification_truth.trim_geometry`) enables the
    derivatives, `truth` ({coefficient: value}) their truth column. `plant_for(design)`: the
    airframe for the linear prediction when it is not the design's own (the run's faults in
    force, or another airspeed; None: the design's; `UnmodelledFault`: no prediction);
    `air_relative`: the derivatives on the aero model's air-relative body rates (`rows` of
    the result; its `model`: `harness.flight.identified_run`); `instruments`: by instrumental
    variables (`estimate_derivatives`).
    One-line HarnessError for a run that cannot be identified."""
    folder = Path(folder)
    manifest, history = record.read_run(folder)
    ex = RunExcitation.from_manifest(folder, manifest)
    n0, n1 = ex.analysed
    r = np.column_stack([run_column(history, f"oms_{c}", folder, n1)[n0:n1] for c in ex.channels])
    u = np.column_stack([run_column(history, f"u_plant_{c}", folder, n1)[n0:n1]
                         for c in ex.channels])
    law = str((manifest.get("controller") or {}).get("law", ""))
    if geometry is not None and "trim" not in manifest:
        raise HarnessError(f"run {folder}: the manifest has no trim; no derivatives")
    try:
        est = estimate_response(r, u, ex.dt_s, ex.window_frames, ex.harmonics,
                                input_names=ex.channels, output_names=ex.channels)
        margins = plant_input_margins(est, draws=draws, seed=int(manifest.get("seed", 0)))
        rows = (estimate_derivatives(history, ex, manifest["trim"], geometry, folder,
                                     air_relative, instruments)
                if geometry is not None else {})
    except IdentificationInputError as exc:
        raise HarnessError(f"run {folder}: {exc}") from None
    design_file = folder / DESIGN_FILE
    linear, linear_loop = None, f"none: the run folder has no {DESIGN_FILE}"
    if design_file.is_file():
        design = Design.from_json(design_file.read_text())
        try:
            plant = None if plant_for is None else plant_for(design)
        except UnmodelledFault as exc:
            linear_loop = f"none: the card's faults at mid-record: {exc}"
        else:
            linear_loop = UNDAMAGED_LOOP if plant is None else plant.label()
            linear = linear_prediction(design, law, ex.channels, est.frequencies_rad_s,
                                       plant, (manifest.get("controller") or {}).get("gains"))
            if linear is None:
                linear_loop = f"none: the law {law!r} has no linearization"
    derivs = []
    for row in rows.values():
        for name, value, se in zip(row.names, row.estimates, row.standard_errors, strict=True):
            coef = COEFFICIENTS[name]
            if coef in REPORTED:
                derivs.append(Derivative(coef, float(value), float(se),
                                         None if truth is None else truth.get(coef)))
    derivs.sort(key=lambda d: REPORTED.index(d.name))
    return RunIdentification(folder, law, ex, est, margins, linear, tuple(derivs),
                             (n1 - n0) * ex.dt_s, linear_loop,
                             AIR_RELATIVE_RATES if air_relative else MEASURED_RATES,
                             LEAST_SQUARES if instruments is None else INSTRUMENTAL, rows)


def identified_metrics(history: pd.DataFrame, plan_excitation, seed: int,
                       draws: int = MARGIN_DRAWS) -> dict[str, float | None]:
    """The loop's ``identified.*`` metrics (`harness.cards.metric_names.IDENTIFIED` less the
    identified model's, `harness.flight.identified_run.model_metrics`) of a flown history
    with the plan's excitation (`harness.flight.plan.PlantExcitation`); all None when
    the run ended before the last window or the estimate cannot be made."""
    d = plan_excitation.design
    ex = RunExcitation(plan_excitation.channels, d.dt_s, plan_excitation.start_frame,
                       d.window_frames, d.windows, d.harmonics,
                       tuple(d.relative_peak_factors))
    n0, n1 = ex.analysed
    empty = {k: None for k in IDENTIFIED if not k.startswith("model_")}  # the loop's only
    if len(history) < n1:
        return empty
    r = np.column_stack([history[f"oms_{c}"].to_numpy(dtype=float)[n0:n1] for c in ex.channels])
    u = np.column_stack([history[f"u_plant_{c}"].to_numpy(dtype=float)[n0:n1]
                         for c in ex.channels])
    try:
        est = estimate_response(r, u, ex.dt_s, ex.window_frames, ex.harmonics)
        m = plant_input_margins(est, draws=draws, seed=seed)
    except IdentificationInputError:
        return empty
    return {"delay_margin_s": m.common_delay_margin_s,
            "delay_margin_std_s": m.common_delay_margin_std_s,
            "delay_margin_floor_s": m.common_delay_margin_floor_s, "disk_alpha": m.disk_alpha,
            "disk_alpha_std": m.disk_alpha_std, "disk_gain_margin_db": m.disk_gain_margin_db,
            "disk_phase_margin_deg": m.disk_phase_margin_deg}
