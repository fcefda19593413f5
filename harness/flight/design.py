"""The AirSTAR design at a T2 flight condition: trim, linearize, controllers.design.

`design_from_trim` is what the runner, the ground-process tests and `harness design` use;
`load_design` reads a design file back and refuses one for another aircraft with one line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from controllers import requirements
from controllers.analysis import (
    LEARNING_RATE_MARGIN,
    RULE_FREQUENCIES,
    adaptive_margin,
    baseline_loop_gain,
    design_excursion,
    flight_gain_set,
    scaled,
)
from controllers.design import (
    FLIGHT,
    PLANT_STATES,
    Design,
    LoopDynamics,
    design_airstar,
    with_margins,
)
from controllers.errors import ControllerInputError
from controllers.margins import common_delay_margin
from controllers.requirements import Requirement
from harness.core.errors import HarnessError
from harness.core.inputfiles import MAX_JSON_BYTES, decode_text, read_capped

AIRSTAR_ALT_FT = 800.0     # the AirSTAR flight-test condition (Section 4.8)
AIRSTAR_ALPHA_DEG = 3.0
# The seed's AirSTAR faults (Sections 4.8.4-4.8.6): C_m_alpha fraction, C_l_p increment. The
# first is the one the fault-sensitivity requirement uses (controllers.requirements).
AIRSTAR_FAULTS: dict[str, tuple[float, float]] = {
    "Cm_alpha -50%, Cl_p +0.2 (cases 4, 5)": (-0.5, 0.2),
    "Cm_alpha -75%, Cl_p +0.3 (case 6)": (-0.75, 0.3),
}


def t2_design(alt_ft: float = AIRSTAR_ALT_FT, alpha_deg: float | None = AIRSTAR_ALPHA_DEG,
              airspeed_ft_s: float | None = None, sim=None, gamma_scale: float = 1.0,
              kappa_e: float | None = None) -> Design:
    """Trim the T2, linearize it and build the design (raises HarnessError on bad input)."""
    return design_from_trim(_trim(alt_ft, alpha_deg, airspeed_ft_s, sim), sim, gamma_scale,
                            kappa_e)


def _trim(alt_ft: float, alpha_deg: float | None, airspeed_ft_s: float | None, sim):
    from harness.aircraft.trim import trim

    if airspeed_ft_s is not None:
        alpha_deg = None
    return trim(alt_ft, alpha_deg=alpha_deg, airspeed_ft_s=airspeed_ft_s, sim=sim)


@dataclass(frozen=True)
class DesignReport:
    """A design with its checked requirements and the baseline's modes under the faults."""

    design: Design
    requirements: list[Requirement]
    fault_modes: dict[str, dict]
    baseline_margin_s: float | None
    adaptive_margin_s: float | None


def design_report(alt_ft: float = AIRSTAR_ALT_FT, alpha_deg: float | None = AIRSTAR_ALPHA_DEG,
                  airspeed_ft_s: float | None = None, gamma_scale: float = 1.0,
                  kappa_e: float | None = None) -> DesignReport:
    """`harness design`: the design at a condition and its requirements (the faulted plants
    come from linearizing the T2 with each of `AIRSTAR_FAULTS` set on JSBSim)."""
    from harness.aircraft.sim import T2Sim

    sim = T2Sim()
    tp = _trim(alt_ft, alpha_deg, airspeed_ft_s, sim)
    design = with_margins(design_from_trim(tp, sim, gamma_scale, kappa_e))
    faulted = faulted_plants(tp, sim)
    base = common_delay_margin(baseline_loop_gain(design))
    at = design_excursion(design)
    adaptive = adaptive_margin(design, at=at)
    # the kept fraction as the rule computes it (its grid, its 4x learning rates)
    w = RULE_FREQUENCIES
    rule = adaptive_margin(design, scaled(design.dfmrac, LEARNING_RATE_MARGIN,
                                          design.gamma_kappa2()), at, w)
    kept = None if rule is None else rule / common_delay_margin(baseline_loop_gain(design, w), w)
    return DesignReport(design, requirements.check(design, base, kept, faulted),
                        requirements.fault_modes(design, faulted), base, adaptive)


def faulted_plants(tp, sim) -> dict[str, np.ndarray]:
    """Plant A (6, 6) [u v w p q r] of the T2 at `tp` with each AIRSTAR fault set (as a card's
    aero-method faults: `harness.flight.faulted_loop.linearized_under`)."""
    from harness.flight.faulted_loop import linearized_under
    from harness.flight.faults import FaultState

    out = {}
    for label, (fraction, dclp) in AIRSTAR_FAULTS.items():
        state = FaultState(t=0.0, cm_alpha_fraction=fraction, cl_p_increment=dclp)
        lm = linearized_under(tp, sim, state)
        idx = [lm.states.index(s) for s in PLANT_STATES]
        out[label] = np.asarray(lm.A)[np.ix_(idx, idx)]
    return out


def design_from_trim(tp, sim=None, gamma_scale: float = 1.0, kappa_e: float | None = None,
                     linear_model=None, **design_options) -> Design:
    """The design at a harness.aircraft.trim.TrimPoint, from harness.aircraft.linearize
    (HarnessError on failure).

    design_options go to controllers.design.design_airstar (channels, ganging, weights, ...);
    linear_model: the linearization at `tp` to design from (default: harness.aircraft.linearize's).
    The adaptive parameters are the `flight` gain set at this condition
    (controllers.analysis.flight_gain_set), Gamma times `gamma_scale`.
    """
    from harness.aircraft.linearize import linearize
    from harness.aircraft.sim import SENSOR_FIELDS

    if not (gamma_scale > 0.0 and math.isfinite(gamma_scale)):
        raise HarnessError(f"--gamma-scale must be > 0, got {gamma_scale}")
    if kappa_e is not None and not (kappa_e > 0.0 and math.isfinite(kappa_e)):
        raise HarnessError(f"--kappa-e must be > 0 (eqs 142-143), got {kappa_e}")
    lm = linear_model if linear_model is not None else linearize(tp, sim)
    condition = {"alt_ft": float(tp.alt_ft), "alpha_deg": float(tp.alpha_deg),
                 "airspeed_ft_s": float(tp.airspeed_ft_s), "theta_deg": float(tp.theta_deg),
                 "damage_case": int(tp.damage_case)}
    try:
        design = design_airstar(np.asarray(lm.A), np.asarray(lm.B), tuple(lm.states),
                                tuple(lm.inputs), _trim_plant(tp),
                                np.asarray(tp.surfaces, dtype=float), float(tp.throttle),
                                tuple(SENSOR_FIELDS), condition,
                                **{"loop": vehicle_loop(), **design_options})
        design = design.with_params(dfmrac=flight_gain_set(design), gain_set=FLIGHT)
        if gamma_scale != 1.0:
            gam = tuple(float(g) for g in gamma_scale * design.gamma_kappa2())
            design = design.with_params(dfmrac=replace(design.dfmrac, gamma_kappa2=gam))
        if kappa_e is not None:
            design = design.with_params(dfmrac=replace(design.dfmrac, kappa12=float(kappa_e),
                                                       kappa22=float(kappa_e)))
        return design
    except ControllerInputError as exc:
        raise HarnessError(f"design at {tp.alt_ft:g} ft: {exc}") from None


def command_path() -> tuple[float, float]:
    """(delay s, actuator bandwidth Hz) of the T2's path from a surface command at the plant
    input to the surface's position (aircraft/gtm_t2/t2_params.json): AirSTAR's uplink and the
    actuator's command delay, then the first-order actuator."""
    from harness.aircraft.sim import model_params

    p = model_params()
    return (p["actuators"]["command_delay_s"] + p["loop_latencies"]["uplink_delay_s"],
            float(p["actuators"]["bandwidth_hz"]))


def vehicle_loop() -> LoopDynamics:
    """The T2's loop dynamics besides the airframe (aircraft/gtm_t2/t2_params.json): 5 Hz
    actuators; delays: actuator command, AirSTAR's uplink (`command_path`) and sensor bus,
    half a frame of the controller's hold; the 16 Hz anti-aliasing filter."""
    from harness.aircraft.sim import FRAME_DT, model_params

    lat = model_params()["loop_latencies"]
    command_delay, actuator_hz = command_path()
    delay = command_delay + lat["sensor_bus_delay_s"] + 0.5 * FRAME_DT
    return LoopDynamics(actuator_hz=actuator_hz, delay_s=delay,
                        filter_hz=float(lat["anti_aliasing_hz"]))


def _trim_plant(tp) -> np.ndarray:
    """u v w (m/s), p q r (rad/s) at the trim point (the first 6 of
    harness.aircraft.sim.STATE_NAMES)."""
    from harness.aircraft.sim import STATE_NAMES

    x = tp.state.as_array()
    return np.array([x[STATE_NAMES.index(s)] for s in ("u", "v", "w", "p", "q", "r")])


def load_design(path: Path, aircraft: str = "gtm_t2") -> Design:
    """Read a design file; one-line HarnessError if missing, malformed or for another aircraft."""
    text = decode_text(read_capped(path, "design", MAX_JSON_BYTES), path, "design")
    try:
        return Design.from_json(text, aircraft)
    except ControllerInputError as exc:
        raise HarnessError(f"{path}: {exc}") from None
