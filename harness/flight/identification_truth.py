"""The simulation's truth for `harness.flight.identification`: the JSBSim T2's own pitch and
roll moment derivatives at a run's trim (central differences of its aero moment coefficients,
as `harness.aircraft.linearize.cm_alpha` and `FeedbackDerivatives.from_trim` do), with the
fault state the run flew its analysed windows under set on the model (an aero-method
C_m_alpha fraction or C_l_p increment changes the model; a feedback-method one moves the
surfaces instead and leaves the airframe's derivatives as they are), and the trim's geometry
(dynamic pressure, wing area, chord, span, inertias) the coefficient form needs.
"""

from __future__ import annotations

import math

import numpy as np

from harness.aircraft.linearize import cm_alpha
from harness.aircraft.sim import FT, AircraftState, T2Sim
from harness.aircraft.trim import TrimPoint, trim
from harness.cards.card import Card
from harness.flight.faults import FaultState, fault_state
from harness.flight.identification import effector_axes

DELTA = 0.005  # rad (alpha, beta, surfaces) and dimensionless rate (q c/2V, p b/2V, r b/2V)


def trim_of(manifest_trim: dict, sim: T2Sim) -> TrimPoint:
    """The run's trim point, trimmed again at its altitude and angle of attack."""
    return trim(alt_ft=float(manifest_trim["alt_ft"]), alpha_deg=float(manifest_trim["alpha_deg"]),
                sim=sim)


def trim_geometry(tp: TrimPoint, sim: T2Sim) -> dict[str, float]:
    """qbar (psf), S (ft^2), c and b (ft), I_xx, I_yy, I_xz (slug ft^2) at the trim."""
    sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    sim.derivatives(tp.state, tp.surfaces_rad, tp.throttle)
    inertia = sim.inertia_tensor()
    return {"qbar_psf": sim["aero/qbar-psf"], "S_sqft": sim["metrics/Sw-sqft"],
            "cbar_ft": sim["metrics/cbarw-ft"], "b_ft": sim["metrics/bw-ft"],
            "ixx": float(inertia[0, 0]), "iyy": float(inertia[1, 1]),
            "ixz": float(-inertia[0, 2]) if inertia[0, 2] < 0 else float(inertia[0, 2])}


def true_derivatives(tp: TrimPoint, sim: T2Sim, card: Card | None = None, t_s: float = 0.0,
                     cm_alpha_nominal: float | None = None) -> dict[str, float]:
    """The pitch and roll moment derivatives (1/rad) of the model at the trim, with `card`'s
    fault state at sim time `t_s` set on it (None: the undamaged model; `sim` is left with no
    faults set): one per regressor of the equation error's rows
    (`harness.flight.identification.COEFFICIENTS`), C_m_alpha, C_m_q, C_m_delta_e, C_l_beta,
    C_l_p, C_l_r, C_l_delta_a, C_l_delta_r; the rates per unit of q c/2V, p b/2V, r b/2V, the
    surfaces per rad of the ganged axis (`effector_axes`)."""
    st = tp.state
    v = math.sqrt(st.u ** 2 + st.v ** 2 + st.w ** 2)       # m/s
    v_ft = v / FT                                            # ft/s, as c and b
    alpha0 = math.atan2(st.w, st.u)
    faulted = card is not None and bool(card.faults)
    if faulted:
        nominal = cm_alpha(tp, sim) if cm_alpha_nominal is None else cm_alpha_nominal
        fault_state(card.faults, t_s).apply_to(sim, nominal, alpha0)
    geometry = trim_geometry(tp, sim)
    c, b = geometry["cbar_ft"], geometry["b_ft"]

    def coefficient(alpha: float = alpha0, beta: float = 0.0, p: float = 0.0, q: float = 0.0,
                    r: float = 0.0, surfaces: np.ndarray | None = None) -> tuple[float, float]:
        s = AircraftState(v * math.cos(beta) * math.cos(alpha), v * math.sin(beta),
                          v * math.cos(beta) * math.sin(alpha), p, q, r,
                          st.phi, st.theta, st.psi, st.h)
        sim.derivatives(s, tp.surfaces_rad if surfaces is None else surfaces, tp.throttle)
        qs = sim["aero/qbar-psf"] * sim["metrics/Sw-sqft"]
        return (sim["moments/m-aero-lbsft"] / (qs * sim["metrics/cbarw-ft"]),
                sim["moments/l-aero-lbsft"] / (qs * sim["metrics/bw-ft"]))

    def central(i: int, **pm) -> float:
        (k, h), = pm.items()
        plus = coefficient(**{k: h(+DELTA)})[i]
        minus = coefficient(**{k: h(-DELTA)})[i]
        return (plus - minus) / (2 * DELTA)

    base, axes = tp.surfaces_rad, effector_axes()
    out = {"C_m_alpha": central(0, alpha=lambda d: alpha0 + d),
           "C_m_q": central(0, q=lambda d: d * 2 * v_ft / c),
           "C_m_delta_e": central(0, surfaces=lambda d: base + d * axes[:, 1]),
           "C_l_beta": central(1, beta=lambda d: d),
           "C_l_p": central(1, p=lambda d: d * 2 * v_ft / b),
           "C_l_r": central(1, r=lambda d: d * 2 * v_ft / b),
           "C_l_delta_a": central(1, surfaces=lambda d: base + d * axes[:, 0]),
           "C_l_delta_r": central(1, surfaces=lambda d: base + d * axes[:, 2])}
    if faulted:
        FaultState(t=0.0).apply_to(sim, nominal, alpha0)
    sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    return out
