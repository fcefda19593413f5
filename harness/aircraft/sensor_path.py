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


# the slots of SensorPath.counters: its counters and the layout the C fast path reads (int64)
_K, _INS_K, _BUS_K, _INS_HOLD, _INS_FRAMES, _BUS_FRAMES, _TIME, _N, _M = range(9)


class SensorPath:
    """INS hold and delay, anti-aliasing filter and bus delay on a sensor vector.

    fields: names of the vector's elements (harness.aircraft.sim.SENSOR_FIELDS); latencies: the
    ``loop_latencies`` of the model parameters; dt: frame [s]. `apply(y)` (shape (n,)) returns
    what reaches the link this frame (a new array).

    The state lives in two arrays, so that the C fast path `harness.aircraft._frame` (which
    `harness.flight.card_aircraft` calls) steps the same state in place: `workspace` (float64)
    = [filter state (n) | INS sample held (m) | INS FIFO (max(F_i, 1) x m) | bus FIFO
    (max(F_b, 1) x n) | filter pole a (n) | input weight 1 - a (n)] and `counters` (int64) =
    [frames seen, INS FIFO slot, bus FIFO slot, INS hold period, F_i, F_b, time-stamp field
    (-1: none), n, m, the m attitude fields], F the FIFO lengths in frames.
    """

    def __init__(self, fields: tuple[str, ...], latencies: dict, dt: float) -> None:
        self.dt = dt
        n = len(fields)
        att = [fields.index(f) for f in ATTITUDE_FIELDS if f in fields]
        m = len(att)
        self._att = np.array(att, dtype=np.intp)
        filtered = np.array([f not in UNFILTERED_FIELDS for f in fields])
        tau = 1.0 / (2.0 * math.pi * latencies["anti_aliasing_hz"])
        self.filter_pole = math.exp(-dt / tau)          # y_f' = a y_f + (1 - a) y, per frame
        self.ins_hold = _frames(1.0 / latencies["ins_rate_hz"], dt, "the INS period")
        ins = _frames(latencies["ins_extra_delay_s"], dt, "the INS delay")
        bus = _frames(latencies["sensor_bus_delay_s"], dt, "the bus delay")
        self._time = fields.index("t") if "t" in fields else None
        rows_i, rows_b = max(ins, 1), max(bus, 1)
        self.workspace = np.zeros(n + m + rows_i * m + rows_b * n + 2 * n)
        cut = np.cumsum([n, m, rows_i * m, rows_b * n, n])
        (self._state, self._held, ins_fifo, bus_fifo, self._a,
         self._b) = np.split(self.workspace, cut)
        self._ins_fifo, self._bus_fifo = ins_fifo.reshape(rows_i, m), bus_fifo.reshape(rows_b, n)
        self._a[:] = np.where(filtered, self.filter_pole, 0.0)
        self._b[:] = 1.0 - self._a                       # the input's weight, once
        self.counters = np.array([0, 0, 0, self.ins_hold, ins, bus,
                                  -1 if self._time is None else self._time, n, m, *att],
                                 dtype=np.int64)

    def reset(self, y0: np.ndarray) -> None:
        """Steady state at the sensor vector y0."""
        y0 = np.asarray(y0, dtype=float)
        self._state[:] = y0
        self._held[:] = y0[self._att]
        self._ins_fifo[:] = self._held
        self._bus_fifo[:] = y0
        self.counters[[_K, _INS_K, _BUS_K]] = 0

    def _fifo(self, fifo: np.ndarray, slot: int, frames: int, value: np.ndarray) -> np.ndarray:
        """Put `value` in the FIFO `fifo` of `frames` frames, get the value of `frames` frames
        ago (a new array; 0 frames: `value` itself)."""
        if frames == 0:
            return value.copy()
        k = int(self.counters[slot])
        out = fifo[k].copy()
        fifo[k] = value
        self.counters[slot] = (k + 1) % frames
        return out

    def apply(self, y: np.ndarray) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        c = self.counters
        k = int(c[_K])
        if k % self.ins_hold == 0:                      # the INS samples at 50 Hz
            self._held[:] = y[self._att]
        c[_K] = k + 1
        s = self._state
        s *= self._a                                    # anti-aliasing (exact ZOH form)
        s += self._b * y
        s[self._att] = self._fifo(self._ins_fifo, _INS_K, int(c[_INS_FRAMES]), self._held)
        out = self._fifo(self._bus_fifo, _BUS_K, int(c[_BUS_FRAMES]), s)
        if self._time is not None:
            out[self._time] = y[self._time]             # the frame's time stamp stays
        return out
