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

    All of it lives in one buffer `z` = [cmd (3), x_plant (6), x_I (3), x_m (9)], so that the
    laws read [cmd, x] = z[:12] and x = z[3:12] as views, and `advance` propagates the
    integrators and the reference model together with one product: [x_I, x_m] <- z T.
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
        self.z = np.zeros(r + 2 * n)
        self.cmd = self.z[:r]                 # r = [p_cmd q_cmd r_cmd] (rad/s)
        self.cmd_x = self.z[:r + n]           # [r, x]
        self.x = self.z[r:r + n]              # [x_plant, x_I]
        self._plant = self.z[r:r + 6]
        self._next = self.z[r + 6:]           # [x_I, x_m]: what `advance` writes
        self.x_m = self.z[r + n:]
        self.e = np.zeros(n)
        # [x_I, x_m](k+1) = z(k) T: x_I + dt (r - [p q r]) (eq 146), Phi x_m + Gam r (eq 4)
        t = np.zeros((self.z.size, self._next.size))
        t[:r, :3] = self.dt * np.eye(r)
        t[r + 3:r + 6, :3] = -self.dt * np.eye(3)
        t[r + 6:r + n, :3] = np.eye(n - 6)
        t[:r, 3:] = self._gam.T
        t[r + n:, 3:] = self._phi.T
        self._transition = t
        self._propagated = np.zeros(self._next.size)
        self._started = False

    def reset(self) -> None:
        self.z.fill(0.0)
        self.e.fill(0.0)
        self._started = False

    def measure(self, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        """Set x from the measurement y, the command r and the error e = x - x_m; returns
        x (a view of `z`)."""
        np.subtract(np.asarray(y, dtype=float)[self._idx], self._trim, out=self._plant)
        self.cmd[:] = cmd
        if not self._started:
            self.x_m[...] = self.x
            self._started = True
        np.subtract(self.x, self.x_m, out=self.e)
        return self.x

    def advance(self) -> None:
        """Propagate the integrators (eq 146: x_I' = r - y) and the reference model (eq 4,
        exact ZOH) to the next frame, with the command given to `measure`."""
        np.dot(self.z, self._transition, out=self._propagated)
        self._next[...] = self._propagated


class BaselineLaw:
    """u = G u_n, u_n = -K1 x + K2 r (eq 2 through the allocation G), channels = trim + u."""

    name = "baseline"

    def __init__(self, design: Design) -> None:
        self.design = design
        self.servo = RateServo(design)
        g = design.allocation
        # G u_n = G (K2 r - K1 x) = [r, x] . [(G K2)^T; -(G K1)^T]           (eq 2 through G)
        self._nominal_gain = np.vstack([(g @ design.k2).T, -(g @ design.k1).T])
        self._trim = design.trim_channels.copy()

    def reset(self) -> None:
        self.servo.reset()

    def nominal(self) -> np.ndarray:
        """G u_n (M,) rad for the state and command of this frame (a new array)."""
        return self.servo.cmd_x.dot(self._nominal_gain)

    def signals(self) -> dict[str, float]:
        """Internal signals of the last `update`, for recording: the reference-model error
        e = x - x_m of p, q, r (rad/s); laws with an adaptive element add theirs."""
        e = self.servo.e
        return {"e_p": float(e[3]), "e_q": float(e[4]), "e_r": float(e[5])}

    def update(self, t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        self.servo.measure(y, cmd)
        out = self.nominal()
        out += self._trim
        self.servo.advance()
        return out
