"""Straight-and-level trim of the T2 at a given altitude and alpha or airspeed.

Six equations (body accelerations udot..rdot = 0) in six unknowns: airspeed or alpha,
throttle (both engines), elevator (all four segments), aileron (antisymmetric), rudder (both
segments) and bank angle, with beta = 0 and theta set for zero climb rate. Without a rudder
(damage cases that remove it) sideslip takes the rudder's place, rudder held at zero. The lateral
unknowns absorb the T2's small asymmetries (cg 0.14 in right of the centreline, engine toe
angles), so the trim is a true equilibrium of the full model.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from harness.aircraft.sim import DAMAGE_CASES, FT, SEGMENTS, AircraftState, T2Sim, model_params
from harness.core.errors import HarnessError

_IDX = {name: i for i, name in enumerate(SEGMENTS)}
ELEVATOR = tuple(_IDX[n] for n in ("elevator_lo", "elevator_li", "elevator_ri", "elevator_ro"))
RUDDER = (_IDX["rudder_u"], _IDX["rudder_l"])
AILERON_L, AILERON_R = _IDX["aileron_l"], _IDX["aileron_r"]


def surfaces_from_controls(elevator: float, aileron: float, rudder: float) -> np.ndarray:
    """Segment positions (16,) [rad] from trim controls [rad].

    aileron > 0: left trailing edge down, right trailing edge up (roll to the right).
    """
    s = np.zeros(len(SEGMENTS))
    s[list(ELEVATOR)] = elevator
    s[list(RUDDER)] = rudder
    s[AILERON_L], s[AILERON_R] = aileron, -aileron
    return s


@dataclass(frozen=True)
class TrimPoint:
    """A straight-and-level equilibrium. Angles in degrees, speed in ft/s, as users read them."""

    alt_ft: float
    airspeed_ft_s: float
    alpha_deg: float
    beta_deg: float
    theta_deg: float
    phi_deg: float
    elevator_deg: float
    aileron_deg: float
    rudder_deg: float
    throttle: float
    damage_case: int
    residual: float  # max |acceleration| at the solution, SI
    surfaces: tuple[float, ...]  # (16,) [rad]

    @property
    def state(self) -> AircraftState:
        V = self.airspeed_ft_s * FT
        a, b = math.radians(self.alpha_deg), math.radians(self.beta_deg)
        return AircraftState(V * math.cos(a) * math.cos(b), V * math.sin(b),
                             V * math.sin(a) * math.cos(b), 0.0, 0.0, 0.0,
                             math.radians(self.phi_deg), math.radians(self.theta_deg), 0.0,
                             self.alt_ft * FT)

    @property
    def surfaces_rad(self) -> np.ndarray:
        return np.array(self.surfaces)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["surfaces"] = dict(zip(SEGMENTS, (math.degrees(v) for v in self.surfaces), strict=True))
        d["surfaces_unit"] = "deg"
        return d


def _level_theta(u: float, v: float, w: float, phi: float) -> float:
    """Pitch attitude [rad] for zero climb rate: u sin(th) = (v sin(phi) + w cos(phi)) cos(th)."""
    return math.atan2(v * math.sin(phi) + w * math.cos(phi), u)


def _rudder_lost(damage: int) -> bool:
    if damage == 0:
        return False
    lost = model_params()["damage"][damage - 1]["surfaces_lost"]
    return "rudder upper" in lost and "rudder lower" in lost


def alpha_limits_deg() -> tuple[float, float]:
    """(lowest table alpha, stall alpha) of the clean airframe [deg]."""
    env = model_params()["aero_envelope"]
    return env["alpha_min_deg"], env["alpha_stall_deg"]


def trim(alt_ft: float, alpha_deg: float | None = None, airspeed_ft_s: float | None = None,
         damage: int = 0, sim: T2Sim | None = None) -> TrimPoint:
    """Trim straight and level at alt_ft with either alpha_deg or airspeed_ft_s given."""
    if (alpha_deg is None) == (airspeed_ft_s is None):
        raise HarnessError("give exactly one of alpha (--alpha-deg) or airspeed (--airspeed-ft-s)")
    if not math.isfinite(alt_ft) or alt_ft < 0.0:
        raise HarnessError(f"altitude must be >= 0 ft, got {alt_ft}")
    if not 0 <= damage <= len(DAMAGE_CASES):
        raise HarnessError(f"unknown damage case {damage}: use 0 (none) or 1..{len(DAMAGE_CASES)}")
    a_min, a_stall = alpha_limits_deg()
    if alpha_deg is not None and not a_min <= alpha_deg < a_stall:
        raise HarnessError(f"alpha {alpha_deg} deg is outside the trimmable range "
                           f"[{a_min:g}, {a_stall:g}) deg (aero table start, stall)")
    if airspeed_ft_s is not None and not airspeed_ft_s > 0.0:
        raise HarnessError(f"airspeed must be > 0 ft/s, got {airspeed_ft_s}")
    sim = sim or T2Sim()
    sim.set_damage(damage)
    h = alt_ft * FT
    elev_lo, elev_hi = _limits("elevator")
    ail = _limits("aileron")
    rud = _limits("rudder")
    no_rudder = _rudder_lost(damage)
    if no_rudder:
        rud = (-math.radians(20.0), math.radians(20.0))  # the 5th unknown is beta
    # unknowns: [speed-or-alpha, throttle, elevator, aileron, rudder, phi]
    if alpha_deg is not None:
        x0 = np.array([165.0 * FT, 0.5, math.radians(2.0), 0.0, 0.0, 0.0])
        lo = [5.0, 0.0, elev_lo, ail[0], rud[0], -0.5]
        hi = [150.0, 1.0, elev_hi, ail[1], rud[1], 0.5]
    else:
        x0 = np.array([math.radians(3.0), 0.5, math.radians(2.0), 0.0, 0.0, 0.0])
        lo = [math.radians(a_min), 0.0, elev_lo, ail[0], rud[0], -0.5]
        hi = [math.radians(a_stall), 1.0, elev_hi, ail[1], rud[1], 0.5]
    x0 = np.clip(x0, np.array(lo) + 1e-9, np.array(hi) - 1e-9)

    def unpack(x: np.ndarray) -> tuple[AircraftState, np.ndarray, float]:
        if alpha_deg is not None:
            V, a = x[0], math.radians(alpha_deg)
        else:
            V, a = airspeed_ft_s * FT, x[0]
        phi = x[5]
        beta, rudder = (x[4], 0.0) if no_rudder else (0.0, x[4])
        u, v, w = (V * math.cos(a) * math.cos(beta), V * math.sin(beta),
                   V * math.sin(a) * math.cos(beta))
        st = AircraftState(u, v, w, 0.0, 0.0, 0.0, phi, _level_theta(u, v, w, phi), 0.0, h)
        return st, surfaces_from_controls(x[2], x[3], rudder), x[1]

    scale = np.array([1.0, 1.0, 1.0, 10.0, 10.0, 10.0])  # rad/s^2 weighted like m/s^2 / 0.1 m

    def residual(x: np.ndarray) -> np.ndarray:
        st, surf, thr = unpack(x)
        return sim.derivatives(st, surf, thr)[:6] * scale

    from scipy.optimize import least_squares  # here: importing the trim costs no optimizer

    sol = least_squares(residual, x0, bounds=(lo, hi), x_scale=[10.0, 0.1, 0.05, 0.05, 0.05, 0.05],
                        xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=400)
    st, surf, thr = unpack(sol.x)
    res = float(np.max(np.abs(sim.derivatives(st, surf, thr)[:6])))
    what = f"alpha {alpha_deg} deg" if alpha_deg is not None else f"{airspeed_ft_s} ft/s"
    case = f" with damage case {damage} ({DAMAGE_CASES[damage - 1]})" if damage else ""
    if res > 1e-6:
        names = ("speed/alpha", "throttle", "elevator", "aileron",
                 "sideslip" if no_rudder else "rudder", "bank")
        hit = [n for n, v, a, b in zip(names, sol.x, lo, hi, strict=True)
               if min(v - a, b - v) < 1e-6]
        why = f" ({', '.join(hit)} at its limit)" if hit else ""
        raise HarnessError(f"no straight-and-level trim at {alt_ft:g} ft, {what}{case}: "
                           f"residual acceleration {res:.3g}{why}")
    V = math.sqrt(st.u**2 + st.v**2 + st.w**2)
    return TrimPoint(
        alt_ft=alt_ft, airspeed_ft_s=V / FT, alpha_deg=math.degrees(math.atan2(st.w, st.u)),
        beta_deg=math.degrees(math.asin(st.v / V)),
        theta_deg=math.degrees(st.theta), phi_deg=math.degrees(st.phi),
        elevator_deg=math.degrees(sol.x[2]), aileron_deg=math.degrees(sol.x[3]),
        rudder_deg=0.0 if no_rudder else math.degrees(sol.x[4]), throttle=float(thr),
        damage_case=damage,
        residual=res, surfaces=tuple(float(v) for v in surf))


def _limits(group: str) -> tuple[float, float]:
    segs = [s for s in model_params()["segments"] if s["group"] == group]
    return math.radians(segs[0]["min_deg"]), math.radians(segs[0]["max_deg"])
