"""The T2 model with a run's identified moment derivatives in place of its own, and the
margins of the design's law around it: the model-based margins a flight-test team computes
once it has identified the airframe, beside those read off the measured loop itself
(`controllers.identification.loop_margins`).

The prior is the undamaged T2 linearized at the run's trim (`harness.aircraft.linearize`),
the model the team has before the flight, with its own moment derivatives there
(`identification_truth.true_derivatives`). The equation error (`identification.
estimate_derivatives`) estimates the pitch row C_m (alpha, q_hat, delta_e) and the roll row C_l
(beta, p_hat, r_hat, delta_a, delta_r). The identified model moves the prior's moments by what
the estimates change, theta_j - theta_j(model):

    Delta M = qbar S c sum_j Delta theta_j x_j,   Delta L = qbar S b sum_j Delta theta_j x_j,

with each regressor x_j linearized about the trim in the model's states (m/s, rad/s) and
segments (rad):

    alpha = atan2(w, u):  d/du = -w / (u^2 + w^2),  d/dw = u / (u^2 + w^2)
    beta = asin(v / V):   d/dv = cos(beta) / V,  d/du = -u v / (V^3 cos beta),  d/dw = -w v / (..)
    q_hat = q c / 2V, p_hat = p b / 2V, r_hat = r b / 2V:  d/dq = c / 2V (V in ft/s as c, b;
                          the rates are zero at the trim, so V's own perturbation drops out)
    delta_a, delta_e, delta_r: the segments projected on `identification.effector_axes`,

and the angular accelerations moved by J^-1 (Delta L, Delta M, 0) (Euler's equations at zero
body rate; J the inertia tensor, slug ft^2). The command-to-surface path takes the delays
measured from the surface positions (`identified_run.surface_delays`) beyond the design's
(an injected input latency). The yaw row, the forces, the actuators' lag and gain and the
sensor side of the loop stay the prior's: a change of the yaw moment or a sensor latency is
in the measured loop but not in this model.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace

import numpy as np

from controllers.analysis import baseline_loop_gain
from controllers.design import PLANT_STATES, Design
from controllers.identification.equation_error import RowEstimate
from controllers.identification.time_delay import first_order_lag
from controllers.margins import common_delay_margin
from harness.aircraft.linearize import LinearModel, linearize
from harness.aircraft.sim import FT, STATE_NAMES, T2Sim
from harness.aircraft.trim import TrimPoint
from harness.flight.design import command_path
from harness.flight.faulted_loop import design_plant
from harness.flight.identification import (
    COEFFICIENTS,
    LINEAR_LAWS,
    MARGIN_GRID_RAD_S,
    LinearPlant,
    ModelMargins,
    channel_space_directions,
    effector_axes,
    linear_prediction,
    plant_input_loops,
)
from harness.flight.identification_truth import trim_geometry, true_derivatives

MODEL_DRAWS = 100  # draws of the estimates for the model's common delay margin's 1 sigma
# what the identified model keeps of the prior (`harness identify` prints it)
KEPT = ("the yaw moment, the forces, the actuators' lag and gain and the sensor side are the "
        "undamaged model's")


@dataclass(frozen=True)
class ModelPrior:
    """The undamaged T2 at a run's trim and what moves it per unit of each coefficient.

    model: the linearization (A (10, 10), B (10, 17)); coefficients: its own moment derivatives
    (1/rad, `true_derivatives`); sensitivity: {coefficient: (3, 27)} the change of the p, q, r
    rows of [A | B] per unit of the coefficient (rad/s^2 per state or input unit);
    regressors: `regressor_rows` at the trim."""

    model: LinearModel
    coefficients: dict[str, float]
    sensitivity: dict[str, np.ndarray]
    regressors: dict[str, np.ndarray]   # `regressor_rows`: each regressor's (27,) linearization


def regressor_rows(tp: TrimPoint, chord_ft: float, span_ft: float, n_inputs: int
                   ) -> dict[str, np.ndarray]:
    """{regressor: (10 + n_inputs,)} each equation-error regressor's derivative with respect to
    the model's states (STATE_NAMES, m/s and rad/s) and inputs (segments, rad) at the trim
    (module docstring)."""
    st = tp.state
    u, v, w = st.u, st.v, st.w
    speed = math.sqrt(u * u + v * v + w * w)                 # m/s
    v_ft = speed / FT
    ix = {name: i for i, name in enumerate(STATE_NAMES)}
    n = len(STATE_NAMES) + n_inputs
    rows = {name: np.zeros(n) for name in COEFFICIENTS}
    uw = u * u + w * w
    rows["alpha"][ix["u"]], rows["alpha"][ix["w"]] = -w / uw, u / uw
    cos_beta = math.sqrt(uw) / speed
    rows["beta"][ix["v"]] = cos_beta / speed
    rows["beta"][ix["u"]] = -u * v / (speed ** 3 * cos_beta)
    rows["beta"][ix["w"]] = -w * v / (speed ** 3 * cos_beta)
    rows["q_hat"][ix["q"]] = chord_ft / (2.0 * v_ft)
    rows["p_hat"][ix["p"]] = span_ft / (2.0 * v_ft)
    rows["r_hat"][ix["r"]] = span_ft / (2.0 * v_ft)
    projection = np.linalg.pinv(effector_axes())             # (3, 16): roll, pitch, yaw
    for name, axis in (("delta_a", 0), ("delta_e", 1), ("delta_r", 2)):
        rows[name][len(STATE_NAMES):len(STATE_NAMES) + projection.shape[1]] = projection[axis]
    return rows


def model_prior(tp: TrimPoint, sim: T2Sim) -> ModelPrior:
    """The prior of `tp` (the undamaged T2; leaves `sim` at the trim with no faults set)."""
    sim.set_damage(0)
    coefficients = true_derivatives(tp, sim)
    geometry = trim_geometry(tp, sim)
    inverse_inertia = np.linalg.inv(sim.inertia_tensor())      # 1 / (slug ft^2)
    model = linearize(tp, sim)
    qs = geometry["qbar_psf"] * geometry["S_sqft"]
    rows = regressor_rows(tp, geometry["cbar_ft"], geometry["b_ft"], len(model.inputs))
    sensitivity = {}
    for regressor, coefficient in COEFFICIENTS.items():
        pitch = coefficient.startswith("C_m")
        moment = np.zeros(3)                                    # (L, M, N) lbf ft per unit
        moment[1 if pitch else 0] = qs * (geometry["cbar_ft"] if pitch else geometry["b_ft"])
        sensitivity[coefficient] = np.outer(inverse_inertia @ moment, rows[regressor])
    return ModelPrior(model, coefficients, sensitivity, rows)


def closed_loop_instruments(design: Design, prior: ModelPrior, channels: tuple[str, ...]
                            ) -> Callable[[np.ndarray, np.ndarray], dict[str, np.ndarray]]:
    """(w (K,) rad/s, R (K, n) the OMS's transforms on `channels`) -> {regressor: (K,)
    complex}: the prior's prediction of each equation-error regressor under the OMS alone,
    the instruments of `estimate_rows`. The plant input u = (I + L)^-1 D R through the
    design's baseline loop L (instruments need only correlate with the regressors and not with
    the turbulence, so the baseline's loop serves every law), the command path's delay and
    actuator lag (`harness.flight.design.command_path`) to the surfaces, the prior airframe
    to the states, then each regressor's linearization (`regressor_rows`)."""
    plant = design_plant(design, prior.model, np.zeros(len(design.channels)), "the prior")
    directions = channel_space_directions(design, channels)                    # (M, n)
    delay_s, actuator_hz = command_path()
    state_index = [STATE_NAMES.index(name) for name in PLANT_STATES]
    segment_index = [prior.model.inputs.index(name) for name in design.segments]

    def instruments(w: np.ndarray, oms: np.ndarray) -> dict[str, np.ndarray]:
        response = plant.response(w)                                           # (K, 9, M)
        loop = baseline_loop_gain(design, w, response)                         # (K, M, M)
        eye = np.eye(loop.shape[1])[None]
        u = np.linalg.solve(eye + loop, directions[None] @ oms[:, :, None])[:, :, 0]
        u = u * (np.exp(-1j * w * delay_s) * first_order_lag(w, actuator_hz))[:, None]
        x = (response @ u[:, :, None])[:, :, 0]
        full = np.zeros((len(w), len(STATE_NAMES) + len(prior.model.inputs)), dtype=complex)
        full[:, state_index] = x[:, :len(PLANT_STATES)]
        full[:, [len(STATE_NAMES) + j for j in segment_index]] = u @ design.mixing.T
        return {name: full @ row for name, row in prior.regressors.items()}

    return instruments


def identified_model(prior: ModelPrior, estimates: Mapping[str, float]) -> LinearModel:
    """The prior with the coefficients of `estimates` ({coefficient: 1/rad}) in place of its
    own; ValueError for a coefficient the prior does not have or a non-finite value."""
    ab = np.hstack((prior.model.A, prior.model.B))
    rates = [prior.model.states.index(s) for s in ("p", "q", "r")]
    for name, value in estimates.items():
        if name not in prior.sensitivity:
            raise ValueError(f"no moment derivative {name!r} in the model "
                             f"({', '.join(prior.sensitivity)})")
        if not math.isfinite(value):
            raise ValueError(f"{name} = {value}: not finite")
        ab[rates] += (value - prior.coefficients[name]) * prior.sensitivity[name]
    n = prior.model.A.shape[1]
    return replace(prior.model, A=ab[:, :n], B=ab[:, n:])


def _estimates(rows: Mapping[str, RowEstimate], values: Mapping[str, np.ndarray]
               ) -> dict[str, float]:
    return {COEFFICIENTS[name]: float(x) for key, row in rows.items()
            for name, x in zip(row.names, values[key], strict=True)}


def design_channel_latency(design: Design, channels: tuple[str, ...],
                           latency_s: np.ndarray) -> np.ndarray:
    """(M,) s: the latency of each design channel from that of the excitation channel that
    moves it (`latency_s` (n,)); 0 for a design channel no excitation channel moves."""
    moves = np.abs(channel_space_directions(design, channels)) > 1e-12     # (M, n)
    return np.array([float(latency_s[np.flatnonzero(row)[0]]) if row.any() else 0.0
                     for row in moves])


def model_margins(design: Design, law: str, channels: tuple[str, ...], w: np.ndarray,
                  prior: ModelPrior, rows: Mapping[str, RowEstimate],
                  latency_s: np.ndarray | None = None, gains: dict | None = None,
                  draws: int = MODEL_DRAWS, seed: int = 0,
                  plant_of: Callable[[Design, LinearModel, np.ndarray, str], LinearPlant]
                  = design_plant,
                  ) -> ModelMargins | None:
    """Margins of `law` (its design, the card's `gains`) around the prior with the estimates
    of `rows` (`identification.estimate_derivatives`) in place of its own and `latency_s`
    (n,) per excitation channel beyond the design's loop dynamics (None: none), the loop seen
    through the excitation `channels` at `w` (rad/s) as `linear_prediction` does; None for a
    law with no linearization. The 1 sigma: `draws` draws of each row's estimates from its
    covariance (rows independent), seeded by `seed`. `plant_of(design, model, delay_s,
    description)`: the loop's airframe of a linearized model (`design_plant`, the design's
    continuous loop; `harness.flight.flown_loop.model_plant`'s, as flown). ValueError for a
    non-finite estimate or latency."""
    if law not in LINEAR_LAWS:
        return None
    latency = np.zeros(len(channels)) if latency_s is None else np.asarray(latency_s, float)
    if latency.shape != (len(channels),) or not np.all(np.isfinite(latency)):
        raise ValueError(f"latency {latency.tolist()} s: one finite value per excitation "
                         f"channel {list(channels)}")
    delay = design_channel_latency(design, channels, latency)

    def plant(values: Mapping[str, np.ndarray]):
        return plant_of(design, identified_model(prior, _estimates(rows, values)), delay,
                        "the identified derivatives")

    central = {k: r.estimates for k, r in rows.items()}
    prediction = linear_prediction(design, law, channels, w, plant(central), gains)
    rng = np.random.default_rng(seed)
    margins = []
    for _ in range(draws):
        drawn = {k: rng.multivariate_normal(r.estimates, r.covariance) for k, r in rows.items()}
        loops = plant_input_loops(design, law, channels, plant(drawn), gains)(MARGIN_GRID_RAD_S)
        margins.append(common_delay_margin(loops, MARGIN_GRID_RAD_S))
    crossed = [m for m in margins if m is not None]
    std = float(np.std(crossed, ddof=1)) if len(crossed) >= 2 else None
    return ModelMargins(prediction, std, draws, tuple(_estimates(rows, central)), latency, KEPT)
