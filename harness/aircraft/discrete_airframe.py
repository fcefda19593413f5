"""The T2's airframe as JSBSim integrates it frame by frame, linearized about a trim.

The body-axis linear model (`harness.aircraft.linearize`) is the continuous airframe. JSBSim
steps it with its own integrators (`simulation/integrator/*`, as the harness leaves them):
the inertial velocity by Adams-Bashforth 2 (translational rate: 3), the body rates and the
attitude by rectangular Euler (rotational rate and position: 1), each from the accelerations
of the frame before, which the surface positions of that frame set. The body velocity the
sensors and the aerodynamics see is the inertial velocity seen from the rotated body.

Linearized about a straight trim (rates zero), with X = [dV_i (3), dw (3), da (3)] (inertial
velocity m/s in the trim's body axes, body rates rad/s, small body rotation rad) and the
segment or channel input d held over a frame:

    dV_b = dV_i + [V0]x da                       (the body velocity, m/s)
    acc  = A_F [dV_b; dw] + B_F d + G da         (force / mass plus gravity's rotation)
    dw'  = A_M [dV_b; dw] + B_M d                (the moment rows of A)
    dV_i(k+1) = dV_i + T (3/2 acc(k) - 1/2 acc(k-1)),  dw(k+1) = dw + T dw',
    da(k+1) = da + T dw

with A_F the force part of A's u v w rows (A less the kinematic [V0]x on the rates) and G
gravity's columns of A (on phi theta psi) taken to the body rotation by A's own attitude
kinematics (d[phi theta psi] = E^-1 da, E^-1 the rows of A on the rates). As T -> 0 the
response is the continuous model's (tests/test_flown_loop.py).
"""

from __future__ import annotations

import numpy as np

from harness.aircraft.linearize import LinearModel
from harness.aircraft.trim import TrimPoint

BODY_STATES = ("u", "v", "w", "p", "q", "r")
EULER_ANGLES = ("phi", "theta", "psi")


def skew(v: np.ndarray) -> np.ndarray:
    """[v]x (3, 3): [v]x a = v x a."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class DiscreteAirframe:
    """`response(w)`: (len(w), 6, M) the body velocities and rates [u v w p q r] per unit
    input of `b_inputs` (a (10, M) slice of the model's B, e.g. segments @ mixing), held over
    frames of `dt_s`, at z = e^{jwT}."""

    def __init__(self, model: LinearModel, tp: TrimPoint, b_inputs: np.ndarray,
                 dt_s: float) -> None:
        idx = [model.states.index(s) for s in BODY_STATES]
        euler = [model.states.index(s) for s in EULER_ANGLES]
        full = np.asarray(model.A, dtype=float)
        a = full[np.ix_(idx, idx)]
        b = np.asarray(b_inputs, dtype=float)[idx]
        s = tp.state
        self.v0 = np.array([s.u, s.v, s.w])                     # m/s, body
        # gravity on the body rotation: its Euler-angle columns through E^-1 (A's kinematics)
        gravity = full[np.ix_(idx[:3], euler)] @ full[np.ix_(euler, idx[3:])]
        a_force = a[:3].copy()
        a_force[:, 3:] -= skew(self.v0)                         # the kinematic -w x V0
        # [dV_b; dw] = S X, X = [dV_i, dw, da]
        self._sel = np.zeros((6, 9))
        self._sel[:3, :3] = np.eye(3)
        self._sel[:3, 6:] = skew(self.v0)
        self._sel[3:, 3:6] = np.eye(3)
        self._acc = a_force @ self._sel                          # acc = A_F S X + G da
        self._acc[:, 6:] += gravity
        self._rot = a[3:] @ self._sel                            # dw' = A_M S X
        self._b_force, self._b_moment = b[:3], b[3:]
        self.dt_s = float(dt_s)

    def response(self, w: np.ndarray) -> np.ndarray:
        w = np.asarray(w, dtype=float)
        t = self.dt_s
        z = np.exp(1j * w * t)                                   # (N,)
        m = self._b_force.shape[1]
        c = 1.5 - 0.5 / z                                        # Adams-Bashforth 2
        zm1 = (z - 1.0)[:, None, None]
        lhs = zm1 * np.eye(9)[None].astype(complex)
        rhs = np.zeros((len(z), 9, m), dtype=complex)
        lhs[:, :3] -= t * c[:, None, None] * self._acc[None]
        rhs[:, :3] = t * c[:, None, None] * self._b_force[None]
        lhs[:, 3:6] -= t * self._rot[None]
        rhs[:, 3:6] = t * self._b_moment[None]
        lhs[:, 6:, 3:6] -= t * np.eye(3)[None]
        return self._sel[None] @ np.linalg.solve(lhs, rhs)
