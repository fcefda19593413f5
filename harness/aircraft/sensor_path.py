"""AirSTAR's inherent loop latencies on the aircraft side: the sensor path and the uplink.

NASA's T2 simulation (GTM_DesignSim, `gtm_design.slx`) puts, besides the actuators' 10 ms
command delay and 5 Hz servos (in the JSBSim model), these between the airframe and the
ground computer (values and block paths in `aircraft/gtm_t2/t2_params.json`,
``loop_latencies``):

* INS (MIDG II): attitude phi, theta, psi sampled at 50 Hz (zero-order hold), then 40 ms;
* anti-aliasing: a first-order 16 Hz filter on air data (alpha, beta, airspeed, and here the
  body velocities u v w and altitude derived from it) and on the rate gyros and accelerometers;
* sensor bus: 15 ms transport delay on every sensor field;
* uplink: 5 ms transport delay on the surface commands (`Uplink`).

The order is NASA's: sensor (with its noise and bias) -> anti-aliasing -> bus delay. Every
element starts at steady state on the first frame it sees. Delays are whole frames of the sim
(5 ms); the filter is discretized exactly for an input held over the frame.
"""

from __future__ import annotations

import math

import numpy as np

ATTITUDE_FIELDS = ("phi", "theta", "psi")
UNFILTERED_FIELDS = ("t",) + ATTITUDE_FIELDS       # the time stamp and the INS outputs


def _frames(delay_s: float, dt: float, what: str) -> int:
    k = round(delay_s / dt)
    if not math.isclose(k * dt, delay_s, rel_tol=0.0, abs_tol=1e-9):
        raise ValueError(f"{what} of {delay_s} s is not a whole number of {dt} s frames")
    return int(k)


class FrameDelay:
    """A FIFO of `frames` whole frames on a vector (0 frames: pass-through)."""

    def __init__(self, frames: int) -> None:
        self.frames = int(frames)
        self._buf: np.ndarray | None = None
        self._k = 0

    def reset(self, value: np.ndarray) -> None:
        """Steady state at `value` (the output is `value` for the first `frames` frames)."""
        self._buf = np.repeat(np.asarray(value, dtype=float)[None], max(self.frames, 1), 0)
        self._k = 0

    def push(self, value: np.ndarray) -> np.ndarray:
        """Put this frame's value in, get the one of `frames` frames ago (a new array)."""
        if self.frames == 0:
            return np.array(value, dtype=float)
        out = self._buf[self._k].copy()
        self._buf[self._k] = value
        self._k = (self._k + 1) % self.frames
        return out


class SensorPath:
    """INS hold and delay, anti-aliasing filter and bus delay on a sensor vector.

    fields: names of the vector's elements (harness.aircraft.sim.SENSOR_FIELDS); latencies: the
    ``loop_latencies`` of the model parameters; dt: frame [s]. `apply(y)` (shape (n,)) returns
    what reaches the link this frame (a new array).
    """

    def __init__(self, fields: tuple[str, ...], latencies: dict, dt: float) -> None:
        self.dt = dt
        n = len(fields)
        self._att = np.array([fields.index(f) for f in ATTITUDE_FIELDS if f in fields],
                             dtype=np.intp)
        self._filtered = np.array([f not in UNFILTERED_FIELDS for f in fields])
        tau = 1.0 / (2.0 * math.pi * latencies["anti_aliasing_hz"])
        self.filter_pole = math.exp(-dt / tau)          # y_f' = a y_f + (1 - a) y, per frame
        self._a = np.where(self._filtered, self.filter_pole, 0.0)
        self._b = 1.0 - self._a                          # the input's weight, once
        self.ins_hold = _frames(1.0 / latencies["ins_rate_hz"], dt, "the INS period")
        self._ins_delay = FrameDelay(_frames(latencies["ins_extra_delay_s"], dt,
                                             "the INS delay"))
        self._bus = FrameDelay(_frames(latencies["sensor_bus_delay_s"], dt, "the bus delay"))
        self._time = fields.index("t") if "t" in fields else None
        self._state = np.zeros(n)
        self._held = np.zeros(len(self._att))
        self._k = 0

    def reset(self, y0: np.ndarray) -> None:
        """Steady state at the sensor vector y0."""
        y0 = np.asarray(y0, dtype=float)
        self._state = y0.copy()
        self._held = y0[self._att].copy()
        self._ins_delay.reset(self._held)
        self._bus.reset(y0)
        self._k = 0

    def apply(self, y: np.ndarray) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        if self._k % self.ins_hold == 0:                # the INS samples at 50 Hz
            self._held = y[self._att]                   # (fancy indexing copies)
        self._k += 1
        s = self._state
        s *= self._a                                    # anti-aliasing (exact ZOH form)
        s += self._b * y
        s[self._att] = self._ins_delay.push(self._held)
        out = self._bus.push(s)
        if self._time is not None:
            out[self._time] = y[self._time]             # the frame's time stamp stays
        return out
