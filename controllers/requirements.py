"""The emulated test article's written requirements, checked on design data (no JSBSim).

The baseline's specification (`controllers.design.LQRWeights`) and the flight gain set's rule
(`controllers.analysis.flight_gain_set`) as checked requirements {name, value, limit, met}:

* handling qualities of the rate-command response, MIL-F-8785C (MIL-STD-1797A keeps the
  same numbers) Level 1, Class III (large transport; the GTM), Category A (precise
  tracking, the flight-test maneuvers): roll-mode time constant <= 1.4 s (3.3.1.2),
  short-period damping 0.35..1.30 (3.2.2.1.2), dutch roll damping >= 0.19 and
  zeta * omega_n >= 0.35 rad/s (3.3.1.1). The T2 is 5.5 % dynamically scaled: times scale by
  sqrt(0.055) (Froude), so 1.4 s -> 0.33 s and 0.35 rad/s -> 1.49 rad/s on the T2. Roll-mode
  time constant: the time the closed loop takes to 63.2 % of a roll-rate step (equivalent
  first-order); short-period and dutch roll: the closed-loop oscillatory modes with the
  largest pitch (w, q) and sideslip/yaw (v, r) share of their eigenvector.
* time-delay margin on top of the inherent latencies (`Design.loop`): >= 0.12 s (the seed's
  case 3 flew 0.1 s), linear prediction here; the flown one is `harness sweep --delay-margin`.
* DF-MRAC + ALR keeps >= 0.9 of the baseline's margin (the seed's 4.8.3 claim), linear at
  the envelope of the AirSTAR maneuvers with its learning rates 4x the flight set's (the
  rule of `controllers.analysis.flight_gain_set`; flown: `harness sweep --delay-margin`).
* sensitive to the seed's faults: under C_l_p +0.2 (with C_m_alpha -50 %, cases 4 and 5)
  the closed-loop roll mode (the oscillatory mode of p and its integrator) loses >= 20 % of
  its damping, "much more oscillatory" (seed 4.8.4, Figure 59) taken as a visible change.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from controllers.design import Design
from controllers.reference_model import reference_model_zoh

FROUDE_TIME_SCALE = math.sqrt(0.055)   # T2 time / full-scale time
ROLL_MODE_MAX_S = 1.4 * FROUDE_TIME_SCALE
SHORT_PERIOD_DAMPING = (0.35, 1.30)
DUTCH_ROLL_DAMPING_MIN = 0.19
DUTCH_ROLL_ZETA_OMEGA_MIN = 0.35 / FROUDE_TIME_SCALE
DELAY_MARGIN_MIN_S = 0.12
KEPT_MARGIN_MIN = 0.9
FAULT_DAMPING_DROP_MIN = 0.20
_PITCH = (2, 4, 7)          # w q q_I
_LATERAL = (1, 5, 8)        # v r r_I
_ROLL = (3, 6)              # p p_I


@dataclass(frozen=True)
class Requirement:
    """One checked requirement: value against limit ('<=' or '>=')."""

    name: str
    value: float | None
    limit: float
    sense: str
    unit: str
    source: str

    @property
    def met(self) -> bool:
        if self.value is None or not math.isfinite(self.value):
            return self.value is None and self.sense == ">="   # None: infinite margin
        return self.value <= self.limit if self.sense == "<=" else self.value >= self.limit

    def to_dict(self) -> dict:
        """JSON-ready: a non-finite value becomes None (an infinite margin)."""
        value = self.value if self.value is not None and math.isfinite(self.value) else None
        return {**asdict(self), "value": value, "met": self.met}


@dataclass(frozen=True)
class Mode:
    """A closed-loop oscillatory mode: damping, natural frequency (rad/s)."""

    damping: float
    omega_rad_s: float


def oscillatory_mode(a: np.ndarray, states: tuple[int, ...]) -> Mode:
    """The least-damped oscillatory mode of dx/dt = A x whose eigenvector is largest (in
    normalized magnitude) on `states` among those modes that are dominated by them."""
    lam, vec = np.linalg.eig(a)
    scale = np.max(np.abs(vec), axis=1, keepdims=True)
    best: Mode | None = None
    for j, z in enumerate(lam):
        if z.imag <= 1e-9:
            continue
        share = np.abs(vec[:, j]) / np.maximum(scale[:, 0], 1e-300)
        others = np.delete(share, list(states))
        if share[list(states)].max() < others.max():
            continue
        mode = Mode(float(-z.real / abs(z)), float(abs(z)))
        if best is None or mode.damping < best.damping:
            best = mode
    if best is None:
        return Mode(1.0, 0.0)     # no oscillatory mode of that kind: critically damped or more
    return best


def step_time(a_m: np.ndarray, b_m: np.ndarray, axis: int, level: float = 0.632,
              dt: float = 0.005, horizon_s: float = 10.0) -> float:
    """Time (s) the reference model's rate `axis` (0 p, 1 q, 2 r) takes to reach `level` of
    a unit step command on that axis (inf if it does not within the horizon)."""
    n = a_m.shape[0]
    phi, gam = reference_model_zoh(a_m, b_m, dt)
    x, u = np.zeros(n), np.eye(3)[axis]
    for k in range(int(horizon_s / dt)):
        x = phi @ x + gam @ u
        if x[3 + axis] >= level:
            return (k + 1) * dt
    return math.inf


def faulted_closed_loop(design: Design, a_plant_faulted: np.ndarray) -> np.ndarray:
    """The baseline's closed loop A - B G K1 with the plant block replaced by a faulted one."""
    a = design.a.copy()
    a[:6, :6] = a_plant_faulted
    return a - design.b @ design.allocation @ design.k1


def check(design: Design, baseline_margin_s: float | None, kept_margin: float | None,
          faulted: dict[str, np.ndarray]) -> list[Requirement]:
    """The requirements of the design (baseline and flight gain set).

    baseline_margin_s: the baseline's common input delay margin with the vehicle's loop
    dynamics (None: infinite); kept_margin: the adaptive law's over the baseline's, as the
    flight gain set's rule checks it (None: infinite);
    faulted: {label: faulted plant A (6, 6)}; the first entry is the fault the sensitivity
    requirement uses (C_l_p +0.2).
    """
    hq = "MIL-F-8785C Level 1, Class III, Cat. A, Froude-scaled to the T2"
    sp = oscillatory_mode(design.a_m, _PITCH)
    dr = oscillatory_mode(design.a_m, _LATERAL)
    reqs = [
        Requirement("roll_mode_time_constant_s", step_time(design.a_m, design.b_m, 0),
                    ROLL_MODE_MAX_S, "<=", "s", hq + " (1.4 s full scale)"),
        Requirement("short_period_damping_min", sp.damping, SHORT_PERIOD_DAMPING[0], ">=",
                    "", hq),
        Requirement("short_period_damping_max", sp.damping, SHORT_PERIOD_DAMPING[1], "<=",
                    "", hq),
        Requirement("dutch_roll_damping", dr.damping, DUTCH_ROLL_DAMPING_MIN, ">=", "", hq),
        Requirement("dutch_roll_zeta_omega_rad_s", dr.damping * dr.omega_rad_s,
                    DUTCH_ROLL_ZETA_OMEGA_MIN, ">=", "rad/s", hq + " (0.35 rad/s full scale)"),
        Requirement("baseline_delay_margin_s", baseline_margin_s, DELAY_MARGIN_MIN_S, ">=", "s",
                    "seed 4.8.3: case 3 flew 0.1 s; linear, on top of the inherent latencies"),
        Requirement("adaptive_kept_delay_margin", kept_margin, KEPT_MARGIN_MIN, ">=", "",
                    "seed 4.8.3: DF-MRAC + ALR preserves the baseline's time-delay margin; "
                    "linear, maneuver envelope, 4x learning rates"),
    ]
    if faulted:
        label, a_f = next(iter(faulted.items()))
        before = oscillatory_mode(design.a_m, _ROLL)
        after = oscillatory_mode(faulted_closed_loop(design, a_f), _ROLL)
        reqs.append(Requirement(f"roll_damping_drop[{label}]",
                                1.0 - after.damping / before.damping, FAULT_DAMPING_DROP_MIN,
                                ">=",
                                "", "seed 4.8.4, Figure 59: the baseline's roll response "
                                    "much more oscillatory under the fault"))
    return reqs


def fault_modes(design: Design, faulted: dict[str, np.ndarray]) -> dict[str, dict]:
    """Closed-loop roll, dutch roll and short period of the baseline, nominal and faulted."""
    out = {"nominal": design.a_m}
    out.update({k: faulted_closed_loop(design, a) for k, a in faulted.items()})
    return {k: {"roll": asdict(oscillatory_mode(a, _ROLL)),
                "dutch_roll": asdict(oscillatory_mode(a, _LATERAL)),
                "short_period": asdict(oscillatory_mode(a, _PITCH))} for k, a in out.items()}
