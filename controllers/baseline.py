"""Baseline robust-servomechanism LQR with integral action (Section 4.7) and the frame
bookkeeping every AirSTAR law shares: trim removal, rate-error integrators, reference model."""

from __future__ import annotations

import numpy as np
import scipy.linalg

from controllers.design import PLANT_STATES, Design
from controllers.errors import DesignMismatchError


class RateServo:
    """Per-frame state of the design model: x = [x_plant, x_I] and the reference state x_m.

    x_plant = y[u v w p q r] - trim (m/s, rad/s). Integrators x_I += dt (cmd - [p q r])
    (forward Euler, the controller's own integral action). Reference model eq 4 with
    A_m, B_m from the design, discretized exactly for a command held over the frame (ZOH).
    x_m starts at x of the first frame (e = 0 at engagement).
    """

    def __init__(self, design: Design) -> None:
        missing = [f for f in PLANT_STATES if f not in design.sensor_fields]
        if missing:
            raise DesignMismatchError(f"the design's sensor fields lack {missing}")
        self.dt = design.dt_s
        self._idx = np.array([design.sensor_fields.index(f) for f in PLANT_STATES])
        self._trim = design.trim_plant.copy()
        n, r = design.b_m.shape
        blk = np.zeros((n + r, n + r))
        blk[:n, :n], blk[:n, n:] = design.a_m, design.b_m
        phi = scipy.linalg.expm(blk * self.dt)
        self._phi, self._gam = phi[:n, :n].copy(), phi[:n, n:].copy()
        self.x = np.zeros(n)
        self.x_m = np.zeros(n)
        self.e = np.zeros(n)
        self._started = False

    def reset(self) -> None:
        self.x.fill(0.0)
        self.x_m.fill(0.0)
        self.e.fill(0.0)
        self._started = False

    def measure(self, y: np.ndarray) -> np.ndarray:
        """Set x from the measurement y and the error e = x - x_m; returns x (internal)."""
        self.x[:6] = np.asarray(y, dtype=float)[self._idx]
        self.x[:6] -= self._trim
        if not self._started:
            self.x_m[...] = self.x
            self._started = True
        np.subtract(self.x, self.x_m, out=self.e)
        return self.x

    def advance(self, cmd: np.ndarray) -> None:
        """Propagate the integrators and the reference model to the next frame."""
        self.x_m[...] = self._phi.dot(self.x_m) + self._gam.dot(cmd)  # eq 4, exact ZOH
        self.x[6:] += self.dt * (cmd - self.x[3:6])                 # eq 146: x_I' = r - y


class BaselineLaw:
    """u = G u_n, u_n = -K1 x + K2 r (eq 2 through the allocation G), channels = trim + u."""

    name = "baseline"

    def __init__(self, design: Design) -> None:
        self.design = design
        self.servo = RateServo(design)
        self._gk1 = design.allocation @ design.k1
        self._gk2 = design.allocation @ design.k2
        self._trim = design.trim_channels.copy()

    def reset(self) -> None:
        self.servo.reset()

    def nominal(self, x: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        """G u_n (M,) rad for state x and command cmd (a new array)."""
        return self._gk2.dot(cmd) - self._gk1.dot(x)

    def signals(self) -> dict[str, float]:
        """Internal signals of the last `update`, for recording: the reference-model error
        e = x - x_m of p, q, r (rad/s); laws with an adaptive element add theirs."""
        e = self.servo.e
        return {"e_p": float(e[3]), "e_q": float(e[4]), "e_r": float(e[5])}

    def update(self, t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        cmd = np.asarray(cmd, dtype=float)
        x = self.servo.measure(y)
        out = self.nominal(x, cmd)
        out += self._trim
        self.servo.advance(cmd)
        return out
