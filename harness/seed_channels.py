"""The design with a named channel set (controllers.design.CHANNEL_SETS) at a T2 trim point,
and the control-power measurements the GTM damage cards' account rests on (README).

`seed-gtm-6` is the seed's Section 4.7 set (elevator, aileron, rudder, left spoilers, right
spoilers, stabilizer; controllers.design states each mapping decision and its source). Its
spoiler columns of B are the upward slope: the T2's spoilers sit on their lower stop at trim,
where harness.linearize's central difference sees half of it (the table is flat below 0).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import scipy.optimize

from controllers.design import AIRSTAR, CHANNEL_SETS, ONE_SIDED_SEGMENTS, PLANT_STATES, Design
from harness.errors import HarnessError

ONE_SIDED_STEP_RAD = math.radians(0.25)  # harness.linearize's surface step, taken upward


def linear_model(tp, sim=None):
    """harness.linearize's model at `tp` with the spoilers' B columns the upward slope
    (f(u0 + e) - f(u0)) / e, e = 0.25 deg."""
    from harness.linearize import linearize
    from harness.sim import SEGMENTS, AircraftState, T2Sim

    sim = sim or T2Sim()
    lm = linearize(tp, sim)  # leaves the sim at tp with its damage case set
    x0 = tp.state.as_array()
    u0 = np.asarray(tp.surfaces_rad, dtype=float)
    f0 = sim.derivatives(AircraftState.from_array(x0), u0, tp.throttle)
    b = np.array(lm.B, dtype=float)
    for seg in ONE_SIDED_SEGMENTS:
        u = u0.copy()
        u[SEGMENTS.index(seg)] += ONE_SIDED_STEP_RAD
        f = sim.derivatives(AircraftState.from_array(x0), u, tp.throttle)
        b[:, lm.inputs.index(seg)] = (f - f0) / ONE_SIDED_STEP_RAD
    sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    return replace(lm, B=b)


def channel_set_design(tp, name: str, sim=None) -> Design:
    """The condition's design (harness.design.design_from_trim) with channel set `name`."""
    from harness.design import design_from_trim

    if name not in CHANNEL_SETS:
        raise HarnessError(f"unknown channel set {name!r}; use one of {', '.join(CHANNEL_SETS)}")
    if name == AIRSTAR:
        return design_from_trim(tp, sim)
    channels, ganging = CHANNEL_SETS[name]
    return design_from_trim(tp, sim, linear_model=linear_model(tp, sim), channels=channels,
                            ganging=ganging)


def plant_b(tp, name: str, sim=None) -> tuple[tuple[str, ...], np.ndarray]:
    """(channel names, B (6, M) of [u v w p q r] per rad of channel) at `tp`, its damage
    case included (tp.damage_case), with the channel set's mixing."""
    from controllers.design import mixing_matrix

    channels, _ = CHANNEL_SETS[name]
    lm = linear_model(tp, sim)
    segs = tuple(i for i in lm.inputs if i != "throttle")
    si = [lm.states.index(s) for s in PLANT_STATES]
    cols = [lm.inputs.index(s) for s in segs]
    b = np.asarray(lm.B)[np.ix_(si, cols)] @ mixing_matrix(segs, channels)
    return tuple(channels), b


def pure_yaw_power(b_moment: np.ndarray, channels: tuple[str, ...],
                   limit_rad: float = math.radians(1.0)) -> float:
    """The largest |r_dot| (rad/s^2) the channels give with p_dot = q_dot = 0 and every
    channel within +-limit_rad of trim, the spoiler channels (one-sided) only upward."""
    lo = [0.0 if c.startswith("spoilers") else -limit_rad for c in channels]
    bounds = list(zip(lo, [limit_rad] * len(channels), strict=True))
    best = 0.0
    for sign in (1.0, -1.0):
        res = scipy.optimize.linprog(-sign * b_moment[2], A_eq=b_moment[:2], b_eq=[0.0, 0.0],
                                     bounds=bounds, method="highs")
        if res.status == 0:
            best = max(best, abs(float(b_moment[2] @ res.x)))
    return best


def open_loop_poles(tp, sim=None) -> np.ndarray:
    """Eigenvalues of the plant A [u v w p q r] at `tp` (its damage case included)."""
    lm = linear_model(tp, sim)
    si = [lm.states.index(s) for s in PLANT_STATES]
    return np.linalg.eigvals(np.asarray(lm.A)[np.ix_(si, si)])
