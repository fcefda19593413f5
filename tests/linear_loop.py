"""Closed loop of an AirSTAR law on the 6-state linear design plant, in numpy (test helper).

The plant x_p' = A_p x_p + B_p (channels - trim) is discretized exactly for commands held over
the frame (ZOH at the design's dt). A matched "fault" may switch A_p at t_fault (e.g. a step of
M_alpha or L_p). The law sees the sensor array built from x_p + trim.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from controllers.design import PLANT_STATES, Design


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = b.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n], blk[:n, n:] = a, b
    e = scipy.linalg.expm(blk * dt)
    return e[:n, :n], e[:n, n:]


def doublet(t: np.ndarray, start: float, width: float, amp: float) -> np.ndarray:
    return amp * ((t >= start) & (t < start + width)) - amp * (
        (t >= start + width) & (t < start + 2 * width))


def run(design: Design, law, cmd: np.ndarray, a_fault: np.ndarray | None = None,
        t_fault: float = np.inf, fault_on: np.ndarray | None = None,
        delay_frames: np.ndarray | None = None) -> dict:
    """Fly cmd (n, 3) rad/s; returns t, x (n, 6), x_ref (n, 9) reference state, channels (n, M).

    The plant matrix is a_fault on frames where fault_on (n,) is True (default: t >= t_fault).
    delay_frames (M,) delays each channel's command by that many frames (latency emulation).
    """
    dt = design.dt_s
    n = cmd.shape[0]
    t = np.arange(n) * dt
    phi0, gam0 = zoh(design.a_plant, design.b_plant, dt)
    phi1, gam1 = zoh(a_fault, design.b_plant, dt) if a_fault is not None else (phi0, gam0)
    phim, gamm = zoh(design.a_m, design.b_m, dt)
    idx = [design.sensor_fields.index(f) for f in PLANT_STATES]
    y = np.zeros(len(design.sensor_fields))
    x = np.zeros(6)
    xr = np.zeros(design.a_m.shape[0])
    xs, xrs = np.zeros((n, 6)), np.zeros((n, xr.size))
    chans = np.zeros((n, len(design.channels)))
    on = (t >= t_fault) if fault_on is None else np.asarray(fault_on, dtype=bool)
    m = len(design.channels)
    lag = np.zeros(m, dtype=int) if delay_frames is None else np.asarray(delay_frames, dtype=int)
    fifo = np.tile(design.trim_channels, (int(lag.max()) + 1, 1))
    law.reset()
    for k in range(n):
        y[0] = t[k]
        y[idx] = x + design.trim_plant
        ch = law.update(t[k], y, cmd[k])
        xs[k], xrs[k], chans[k] = x, xr, ch
        phi, gam = (phi1, gam1) if on[k] else (phi0, gam0)
        fifo = np.roll(fifo, 1, axis=0)
        fifo[0] = ch
        applied = fifo[lag, np.arange(m)]
        x = phi @ x + gam @ (applied - design.trim_channels)
        xr = phim @ xr + gamm @ cmd[k]
    return {"t": t, "x": xs, "x_ref": xrs, "channels": chans}


def rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(v))))
