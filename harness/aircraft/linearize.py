"""Numerical linearization of the T2 about a trim, and its longitudinal / lateral modes.

x = [u v w p q r phi theta psi h] (m/s, rad/s, rad, m); u = the 16 surface segments [rad]
and throttle (0..1, both engines, spool at steady state); y = the sensed outputs of
harness.aircraft.sim.SensorFrame (less time). Central differences on JSBSim's own accelerations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.aircraft.sim import SEGMENTS, SENSOR_FIELDS, STATE_NAMES, AircraftState, T2Sim
from harness.aircraft.trim import TrimPoint

INPUT_NAMES: tuple[str, ...] = SEGMENTS + ("throttle",)
OUTPUT_NAMES: tuple[str, ...] = SENSOR_FIELDS[1:]
_ANGLE_OUTPUTS = {"phi", "theta", "psi"}
# perturbation sizes: states (SI) and inputs (rad, throttle fraction)
_DX = np.array([0.05, 0.05, 0.05, 0.01, 0.01, 0.01, 0.005, 0.005, 0.005, 1.0])
_DU = np.array([math.radians(0.25)] * len(SEGMENTS) + [0.01])
LONGITUDINAL = ("u", "w", "q", "theta")
LATERAL = ("v", "p", "r", "phi")


@dataclass(frozen=True)
class LinearModel:
    """x_dot = A x + B u, y = C x + D u about `trim` (perturbations, SI units)."""

    A: np.ndarray  # (10, 10)
    B: np.ndarray  # (10, 17)
    C: np.ndarray  # (16, 10)
    D: np.ndarray  # (16, 17)
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    trim: dict

    def subsystem(self, states: tuple[str, ...], inputs: tuple[str, ...] | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) restricted to the named states (and inputs; default all)."""
        i = [self.states.index(s) for s in states]
        j = [self.inputs.index(s) for s in (inputs or self.inputs)]
        return self.A[np.ix_(i, i)], self.B[np.ix_(i, j)]

    def to_dict(self) -> dict:
        return {"states": list(self.states), "inputs": list(self.inputs),
                "outputs": list(self.outputs), "A": self.A.tolist(), "B": self.B.tolist(),
                "C": self.C.tolist(), "D": self.D.tolist(), "trim": self.trim,
                "units": {"states": "m/s, rad/s, rad, m", "inputs": "rad, throttle 0..1"}}

    @classmethod
    def from_dict(cls, d: dict) -> LinearModel:
        return cls(A=np.array(d["A"], dtype=float), B=np.array(d["B"], dtype=float),
                   C=np.array(d["C"], dtype=float), D=np.array(d["D"], dtype=float),
                   states=tuple(d["states"]), inputs=tuple(d["inputs"]),
                   outputs=tuple(d["outputs"]), trim=dict(d["trim"]))


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def linearize(tp: TrimPoint, sim: T2Sim | None = None) -> LinearModel:
    """Central-difference linearization of JSBSim's equations of motion about `tp`."""
    sim = sim or T2Sim()
    sim.set_damage(tp.damage_case)
    x0 = tp.state.as_array()
    u0 = np.concatenate([tp.surfaces_rad, [tp.throttle]])
    out_idx = [SENSOR_FIELDS.index(n) for n in OUTPUT_NAMES]
    ang = np.array([n in _ANGLE_OUTPUTS for n in OUTPUT_NAMES])

    def evaluate(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        st = AircraftState.from_array(x)
        xdot = sim.derivatives(st, u[:-1], u[-1])
        y = sim.frame().as_array()[out_idx]
        return xdot, y

    def jac(perturb: np.ndarray, n: int, which: str) -> tuple[np.ndarray, np.ndarray]:
        J = np.zeros((len(x0), n))
        Jy = np.zeros((len(OUTPUT_NAMES), n))
        for k in range(n):
            e = np.zeros(n)
            e[k] = perturb[k]
            if which == "x":
                fp, yp = evaluate(x0 + e, u0)
                fm, ym = evaluate(x0 - e, u0)
            else:
                fp, yp = evaluate(x0, u0 + e)
                fm, ym = evaluate(x0, u0 - e)
            J[:, k] = (fp - fm) / (2.0 * perturb[k])
            dy = yp - ym
            dy[ang] = _wrap(dy[ang])
            Jy[:, k] = dy / (2.0 * perturb[k])
        return J, Jy

    A, C = jac(_DX, len(x0), "x")
    B, D = jac(_DU, len(u0), "u")
    sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)  # leave the sim at the trim
    return LinearModel(A=A, B=B, C=C, D=D, states=STATE_NAMES, inputs=INPUT_NAMES,
                       outputs=OUTPUT_NAMES, trim=tp.to_dict())


@dataclass(frozen=True)
class Mode:
    """One dynamic mode: oscillatory (freq_hz, damping) or real (time_constant_s)."""

    name: str
    eigenvalue: complex
    freq_hz: float | None = None
    damping: float | None = None
    time_constant_s: float | None = None

    def to_dict(self) -> dict:
        d: dict = {"name": self.name,
                   "eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag]}
        if self.freq_hz is not None:
            d["freq_hz"], d["damping"] = self.freq_hz, self.damping
        else:
            d["time_constant_s"] = self.time_constant_s
        return d


def _oscillatory(name: str, lam: complex) -> Mode:
    wn = abs(lam)
    return Mode(name, lam, freq_hz=wn / (2.0 * math.pi), damping=-lam.real / wn)


def _real(name: str, lam: complex) -> Mode:
    tc = math.inf if lam.real == 0.0 else -1.0 / lam.real  # negative: unstable (divergence)
    return Mode(name, lam, time_constant_s=tc)


def modes(lm: LinearModel) -> list[Mode]:
    """Short period, phugoid, Dutch roll, roll subsidence and spiral of the trim.

    Longitudinal subset (u w q theta), lateral-directional subset (v p r phi).
    """
    out: list[Mode] = []
    lon = np.linalg.eigvals(lm.subsystem(LONGITUDINAL)[0])
    osc = sorted((lam for lam in lon if lam.imag > 1e-9), key=abs, reverse=True)
    real = sorted((lam for lam in lon if abs(lam.imag) <= 1e-9), key=lambda v: v.real)
    if len(osc) == 2:
        out += [_oscillatory("short period", osc[0]), _oscillatory("phugoid", osc[1])]
    elif len(osc) == 1:  # one pair split into real roots
        out.append(_oscillatory("phugoid" if abs(osc[0]) < 1.0 else "short period", osc[0]))
        names = ("short period", "short period") if abs(osc[0]) < 1.0 else ("phugoid", "phugoid")
        out += [_real(n, complex(v)) for n, v in zip(names, real, strict=False)]
    else:
        out += [_real("short period" if i < 2 else "phugoid", complex(v))
                for i, v in enumerate(real)]
    lat = np.linalg.eigvals(lm.subsystem(LATERAL)[0])
    osc = [lam for lam in lat if lam.imag > 1e-9]
    real = sorted((complex(lam) for lam in lat if abs(lam.imag) <= 1e-9), key=lambda v: v.real)
    out += [_oscillatory("dutch roll", lam) for lam in osc]
    if len(real) >= 2:
        out += [_real("roll", real[0]), _real("spiral", real[-1])]
    elif len(real) == 1:
        out.append(_real("spiral" if abs(real[0].real) < 0.5 else "roll", real[0]))
    return out


def cm_alpha(tp: TrimPoint, sim: T2Sim | None = None, d_alpha: float = 0.002) -> float:
    """Pitch stiffness Cm_alpha [1/rad] of the aero moment about the cg at the trim.

    Central difference in alpha at constant airspeed and controls, on JSBSim's aero pitching
    moment about the cg; faults set on `sim` are included.
    """
    sim = sim or T2Sim()
    st = tp.state
    V = math.sqrt(st.u**2 + st.v**2 + st.w**2)
    a0 = math.atan2(st.w, st.u)
    cm = []
    for a in (a0 + d_alpha, a0 - d_alpha):
        s = AircraftState(V * math.cos(a), st.v, V * math.sin(a), 0.0, 0.0, 0.0,
                          st.phi, st.theta, st.psi, st.h)
        sim.derivatives(s, tp.surfaces_rad, tp.throttle)
        q_s_c = sim["aero/qbar-psf"] * sim["metrics/Sw-sqft"] * sim["metrics/cbarw-ft"]
        cm.append(sim["moments/m-aero-lbsft"] / q_s_c)
    sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    return (cm[0] - cm[1]) / (2.0 * d_alpha)
