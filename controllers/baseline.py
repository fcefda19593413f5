"""Baseline robust-servomechanism LQR with integral action (Section 4.7) and the frame
bookkeeping every AirSTAR law shares: trim removal, rate-error integrators, reference model."""

from __future__ import annotations

import numpy as np

from controllers import kernels
from controllers.design import PLANT_STATES, Design
from controllers.errors import DesignMismatchError
from controllers.reference_model import reference_model_zoh


class RateServo:
    """Per-frame state of the design model: x = [x_plant, x_I] and the reference state x_m.

    x_plant = y[u v w p q r] - trim (m/s, rad/s). Integrators x_I += dt (cmd - [p q r])
    (forward Euler, the controller's own integral action). Reference model eq 4 with
    A_m, B_m from the design, discretized exactly for a command held over the frame (ZOH).
    x_m starts at x of the first frame (e = 0 at engagement).

    All of it lives in one buffer `z` = [cmd (3), x_plant (6), x_I (3), x_m (9)]. Everything a
    law needs of it is linear in z: r = z R, x = z X, x_m = z X_m, e = z (X - X_m), and the
    next [x_I, x_m] = z T (eqs 146 and 4). A law stacks the maps it needs into one matrix and
    gets all of them with one product a frame (`LinearTerms`), then hands the next state
    back to `advance`.
    """

    def __init__(self, design: Design) -> None:
        missing = [f for f in PLANT_STATES if f not in design.sensor_fields]
        if missing:
            raise DesignMismatchError(f"the design's sensor fields lack {missing}")
        self.dt = design.dt_s
        self._idx = np.array([design.sensor_fields.index(f) for f in PLANT_STATES])
        self._trim = design.trim_plant.copy()
        n, r = design.b_m.shape
        self._phi, self._gam = reference_model_zoh(design.a_m, design.b_m, self.dt)
        self.z = np.zeros(r + 2 * n)
        self.cmd = self.z[:r]                 # r = [p_cmd q_cmd r_cmd] (rad/s)
        self.x = self.z[r:r + n]              # [x_plant, x_I]
        self._plant = self.z[r:r + 6]
        self._next = self.z[r + 6:]           # [x_I, x_m]: what `advance` writes
        self.x_m = self.z[r + n:]
        eye = np.eye(self.z.size)
        self.cmd_map = eye[:, :r]             # r = z R      (len z, 3)
        self.x_map = eye[:, r:r + n]          # x = z X      (len z, n)
        self.error_map = self.x_map - eye[:, r + n:]   # e = x - x_m = z (X - X_m)
        # [x_I, x_m](k+1) = z(k) T: x_I + dt (r - [p q r]) (eq 146), Phi x_m + Gam r (eq 4)
        t = np.zeros((self.z.size, self._next.size))
        t[:r, :3] = self.dt * np.eye(r)
        t[r + 3:r + 6, :3] = -self.dt * np.eye(3)
        t[r + 6:r + n, :3] = np.eye(n - 6)
        t[:r, 3:] = self._gam.T
        t[r + n:, 3:] = self._phi.T
        self.transition = t
        self._started = False

    def reset(self) -> None:
        self.z.fill(0.0)
        self._started = False

    def measure(self, y: np.ndarray, cmd: np.ndarray) -> None:
        """Take in the measurement y and the command r of this frame."""
        np.subtract(np.asarray(y, dtype=float)[self._idx], self._trim, out=self._plant)
        self.cmd[:] = cmd
        if not self._started:
            self.x_m[...] = self.x
            self._started = True

    def advance(self, next_state: np.ndarray) -> None:
        """Move to the next frame: [x_I, x_m] = `next_state`, the z T columns of this frame's
        `LinearTerms` (eq 146: x_I' = r - y; eq 4, exact ZOH)."""
        self._next[...] = next_state


class LinearTerms:
    """Named column blocks of the linear maps of the servo state z that a law stacks:
    ``terms = LinearTerms(servo, [("u_n", map), ...])``; after ``terms.evaluate()`` each name
    is a view (1-D) of the frame's values, valid until the next frame's `evaluate`. Always
    included: `error` (e = x - x_m of the frame) and `next_state` (for `RateServo.advance`)."""

    def __init__(self, servo: RateServo, blocks: list[tuple[str, np.ndarray]]) -> None:
        blocks = [*blocks, ("error", servo.error_map), ("next_state", servo.transition)]
        self._z = servo.z
        self._maps = np.hstack([m for _, m in blocks])
        self.values = np.zeros(self._maps.shape[1])
        self.offsets: dict[str, int] = {}  # where each block starts in `values`
        start = 0
        for name, m in blocks:
            setattr(self, name, self.values[start:start + m.shape[1]])
            self.offsets[name] = start
            start += m.shape[1]

    def evaluate(self) -> None:
        """All blocks for the servo's state of this frame: z @ maps (one product)."""
        np.dot(self._z, self._maps, out=self.values)


class BaselineLaw:
    """u = G u_n, u_n = -K1 x + K2 r (eq 2 through the allocation G), channels = trim + u."""

    name = "baseline"

    def __init__(self, design: Design) -> None:
        self.design = design
        self.servo = RateServo(design)
        self._trim = design.trim_channels.copy()
        self.terms = LinearTerms(self.servo, [("nominal", self.nominal_map())])
        self._kernel_out = np.zeros(len(design.channels))  # the C frame's channels (rad)
        self._kernel = kernels.law_frame(self._kernel_spec()) if type(self) is BaselineLaw \
            else None

    def __getstate__(self) -> dict:
        # the C frame holds this object's arrays; a copy's (or an unpickled law's) arrays are
        # new ones (numpy copies views as arrays of their own), so the copy runs its Python code
        return {**self.__dict__, "_kernel": None}

    def _kernel_spec(self) -> dict | None:
        """The arrays of this law's frame for `controllers.kernels` (None: no fast path)."""
        return {**self._servo_spec(), "kind": 0, "nominal_off": self.terms.offsets["nominal"]}

    def _servo_spec(self) -> dict:
        """The servo's and the linear terms' part of a `_kernel_spec`."""
        sv, terms = self.servo, self.terms
        return {"servo": sv, "y_idx": sv._idx.astype(np.int64), "trim_plant": sv._trim,
                "z": sv.z, "r": sv.cmd.size, "n": sv.x.size, "n_idx": sv._idx.size,
                "maps": terms._maps, "values": terms.values, "n_values": terms.values.size,
                "next_off": terms.offsets["next_state"], "m": self._trim.size,
                "out": self._kernel_out, "trim": self._trim}

    def nominal_map(self) -> np.ndarray:
        """z -> G u_n (M,) rad, u_n = K2 r - K1 x                          (eq 2 through G)."""
        g, sv = self.design.allocation, self.servo
        return sv.cmd_map @ (g @ self.design.k2).T - sv.x_map @ (g @ self.design.k1).T

    def reset(self) -> None:
        self.servo.reset()

    def signals(self) -> dict[str, float]:
        """Internal signals of the last `update`, for recording: the reference-model error
        e = x - x_m of p, q, r (rad/s); laws with an adaptive element add theirs."""
        e = self.terms.error
        return {"e_p": float(e[3]), "e_q": float(e[4]), "e_r": float(e[5])}

    def update(self, t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        """One frame (controllers.law): the C frame of `controllers.kernels` where it is in use
        and takes these inputs, else `python_update`, its definition."""
        if self._kernel is not None and self._kernel(y, cmd):
            return self._kernel_out.copy()
        return self.python_update(t, y, cmd)

    def segments_frame(self, mixing: np.ndarray, offset: np.ndarray,
                       ) -> tuple[kernels.SegmentsFrame, np.ndarray] | None:
        """`update` and the segments mixing (S, M) @ channels + offset (S,) rad in one C call
        (`controllers.kernels.segments_frame`: the call and its segments buffer), or None where
        this law runs its Python code. A call that returns False ran nothing: `update` then.
        The channels of the last call are in `channels_out`."""
        if self._kernel is None:
            return None
        return kernels.segments_frame(self._kernel, mixing, offset)

    @property
    def channels_out(self) -> np.ndarray:
        """The channels (M,) rad of the C frame's last call (a view of its buffer)."""
        return self._kernel_out

    def python_update(self, t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        """`update` in numpy, the definition of its C frame."""
        self.servo.measure(y, cmd)
        self.terms.evaluate()
        out = self.terms.nominal + self._trim
        self.servo.advance(self.terms.next_state)
        return out
