"""The design with a named channel set (controllers.channel_sets.CHANNEL_SETS) at a T2 trim point,
and the control-power measurements the GTM damage cards' account rests on (README).

`seed-gtm-6` is the seed's Section 4.7 set (elevator, aileron, rudder, left spoilers, right
spoilers, stabilizer; controllers.design states each mapping decision and its source). Its
spoiler columns of B are the upward slope: the T2's spoilers sit on their lower stop at trim,
where harness.aircraft.linearize's central difference sees half of it (the table is flat below 0).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import scipy.optimize

from controllers.channel_sets import AIRSTAR, CHANNEL_SETS, ONE_SIDED_SEGMENTS
from controllers.design import PLANT_STATES, Design
from harness.core.errors import HarnessError

ONE_SIDED_STEP_RAD = math.radians(0.25)  # harness.aircraft.linearize's surface step, taken upward


def linear_model(tp, sim=None):
    """harness.aircraft.linearize's model at `tp` with the spoilers' B columns the upward slope
    (f(u0 + e) - f(u0)) / e, e = 0.25 deg."""
    from harness.aircraft.linearize import linearize
    from harness.aircraft.sim import SEGMENTS, AircraftState, T2Sim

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
    """The condition's design (harness.flight.design.design_from_trim) with channel set `name`."""
    from harness.flight.design import design_from_trim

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


def channel_limits_deg(name: str) -> dict[str, tuple[float, float]]:
    """Per channel of set `name`: the deflection range (deg) about a zero trim all its
    segments allow (NASA's position limits, aircraft/gtm_t2/t2_params.json); a "-segment"
    is mirrored. The spoiler pairs: 0..15 deg (the inboard panel's stop)."""
    from harness.aircraft.sim import model_params

    lim = {s["name"]: (s["min_deg"], s["max_deg"]) for s in model_params()["segments"]}
    out = {}
    for ch, segs in CHANNEL_SETS[name][0].items():
        lo, hi = -math.inf, math.inf
        for entry in segs:
            a, b = lim[entry.lstrip("-")]
            a, b = (-b, -a) if entry.startswith("-") else (a, b)
            lo, hi = max(lo, a), min(hi, b)
        out[ch] = (lo, hi)
    return out


def pure_yaw_power(b_moment: np.ndarray, channels: tuple[str, ...],
                   limits_deg: dict[str, tuple[float, float]] | None = None) -> float:
    """The largest |r_dot| (rad/s^2) the channels give with p_dot = q_dot = 0 (a linear
    program), each channel within its limits_deg (default: +-1 deg, the one-sided spoiler
    channels 0..1 deg: the power per degree)."""
    if limits_deg is None:
        limits_deg = {c: (0.0, 1.0) if c.startswith("spoilers") else (-1.0, 1.0)
                      for c in channels}
    bounds = [(math.radians(limits_deg[c][0]), math.radians(limits_deg[c][1]))
              for c in channels]
    best = 0.0
    for sign in (1.0, -1.0):
        res = scipy.optimize.linprog(-sign * b_moment[2], A_eq=b_moment[:2], b_eq=[0.0, 0.0],
                                     bounds=bounds, method="highs")
        if res.status == 0:
            best = max(best, abs(float(b_moment[2] @ res.x)))
    return best


def yaw_account(tp, sim=None) -> dict:
    """The numbers README's account of the vertical-tail-off case rests on, at `tp` (the
    undamaged trim) undamaged and with NASA's damage case 2 (Vertical Tail Off): the open-loop
    plant's largest real pole (1/s), N_beta (r_dot per rad of sideslip, 1/s^2), and per channel
    set the pure-yaw power per degree and at the surfaces' limits (rad/s^2) and the sideslip
    whose yaw moment that balances (deg)."""
    from harness.aircraft.sim import T2Sim

    sim = sim or T2Sim()
    out: dict = {}
    for label, case in (("undamaged", 0), ("vertical_tail_off", 2)):
        t = replace(tp, damage_case=case)
        lm = linear_model(t, sim)
        si = [lm.states.index(s) for s in PLANT_STATES]
        a = np.asarray(lm.A)[np.ix_(si, si)]
        n_beta = float(a[5, 1]) * float(np.linalg.norm(np.asarray(t.state.as_array())[:3]))
        row = {"max_real_pole_1_s": float(np.linalg.eigvals(a).real.max()),
               "n_beta_1_s2": n_beta, "channel_sets": {}}
        for name in CHANNEL_SETS:
            ch, b = plant_b(t, name, sim)
            at_limits = pure_yaw_power(b[3:6], ch, channel_limits_deg(name))
            row["channel_sets"][name] = {
                "pure_yaw_per_deg_rad_s2": pure_yaw_power(b[3:6], ch),
                "pure_yaw_at_limits_rad_s2": at_limits,
                "balanced_beta_deg": math.degrees(at_limits / abs(n_beta))}
        out[label] = row
    return out


def vtail_oracle_design(tp, sim=None) -> Design:
    """An experiment, not a law of the seed: the baseline LQR-PI (same weights) designed on
    the vertical-tail-off T2 (linearized at `tp` with damage case 2) with the seed's six
    channels and yaw ganged to the spoiler pair (right +, left -: with the stops, a yaw
    command raises one side, a split by sign) instead of the lost rudder. If it holds the
    damaged T2, the channel set can; if it departs, no law could."""
    from harness.flight.design import design_from_trim

    t = replace(tp, damage_case=2)
    channels, ganging = CHANNEL_SETS["seed-gtm-6"]
    ganging = {**ganging, "rudder": (0.0, 0.0, 0.0), "spoilers_left": (0.0, 0.0, -1.0),
               "spoilers_right": (0.0, 0.0, 1.0)}
    return design_from_trim(t, sim, linear_model=linear_model(t, sim), channels=channels,
                            ganging=ganging)


def open_loop_poles(tp, sim=None) -> np.ndarray:
    """Eigenvalues of the plant A [u v w p q r] at `tp` (its damage case included)."""
    lm = linear_model(tp, sim)
    si = [lm.states.index(s) for s in PLANT_STATES]
    return np.linalg.eigvals(np.asarray(lm.A)[np.ix_(si, si)])
