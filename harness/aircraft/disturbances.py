"""Random disturbances of a run, each from its own stream seeded by the card.

- `random_stream(seed, name)` (`harness.core.streams`, here for the models' callers): an
  independent, reproducible numpy Generator per named stream (``"sensor_noise"``,
  ``"turbulence"``, ...), so adding a stream never changes another one.
- `SensorErrors`: T2 sensor white noise (1 sigma) and constant bias from NASA's flight-data
  estimates (`harness.aircraft.t2_data`, generated from t2_params.toml [sensors.*]).
- `DrydenTurbulence`: MIL-F-8785C Dryden gusts (u, v, w linear, p rotational) in body axes,
  discretized exactly (Van Loan) and started from the stationary distribution; the linear
  gusts enter JSBSim through `gust_properties` (``atmosphere/gust-*-fps``, NED; JSBSim zeroes
  ``turb-*`` itself when its own turbulence is off, and has no input for rotational gusts).
- `jsbsim_turbulence_properties`: JSBSim's own MIL-F-8785C Dryden model (turb-type 3), which
  also drives p, q, r gusts into the aero rates, seeded through ``atmosphere/randomseed``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache

import numpy as np

from harness.aircraft import fast_paths, t2_data
from harness.aircraft.sim import SENSOR_FIELDS  # order of SensorFrame.as_array()
from harness.core.streams import random_stream  # noqa: F401  (the streams these models draw)

FT = 0.3048
KT = 1852.0 / 3600.0


class SensorErrors:
    """Adds NASA's T2 sensor noise and bias to a true sensor vector (SENSOR_FIELDS order).

    u, v, w (not measured on T2) and t stay exact. `noise_scale` and `bias_scale` multiply
    the tabulated values (0 turns a part off). Draws one normal per field every frame, so the
    stream position depends only on the frame count.
    """

    def __init__(self, rng: np.random.Generator, noise_scale: float = 1.0,
                 bias_scale: float = 1.0) -> None:
        self._rng = rng
        self.std = noise_scale * np.array([t2_data.SENSOR_NOISE_STD.get(f, 0.0)
                                           for f in SENSOR_FIELDS])
        self.bias = bias_scale * np.array([t2_data.SENSOR_BIAS.get(f, 0.0)
                                           for f in SENSOR_FIELDS])

    def apply(self, true_values: np.ndarray) -> np.ndarray:
        """Measured values (17,) for the true values (17,), SI units."""
        z = self._rng.standard_normal(len(SENSOR_FIELDS))
        return np.asarray(true_values, dtype=float) + self.bias + self.std * z

    def noise(self, n_frames: int) -> np.ndarray:
        """(n_frames, 17) the scaled noise of the next n_frames frames at once: row j is
        what the j-th `apply` from here would add besides the bias (the same draws)."""
        return self.std * self._rng.standard_normal((n_frames, len(SENSOR_FIELDS)))


def dryden_scales(h_m: float, w20_kt: float) -> tuple[np.ndarray, np.ndarray]:
    """MIL-F-8785C scale lengths L_u, L_v, L_w (m) and intensities sigma_u, v, w (m/s).

    Low-altitude model (h < 1000 ft): L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
    sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4 (h in ft).
    Above 1000 ft the model is held at its 1000 ft value (isotropic, L = 1000 ft, sigma =
    0.1 W20): a simplification of the standard's medium/high-altitude model, whose sigma comes
    from exceedance charts; give ``sigma_m_s`` to `DrydenTurbulence` to set it explicitly.
    """
    h_ft = float(np.clip(h_m / FT, 10.0, 1000.0))
    k = 0.177 + 0.000823 * h_ft
    l_uv = h_ft / k**1.2
    sigma_w = 0.1 * w20_kt * KT
    sigma_uv = sigma_w / k**0.4
    return (np.array([l_uv, l_uv, h_ft]) * FT, np.array([sigma_uv, sigma_uv, sigma_w]))


@lru_cache(maxsize=64)
def _discretized(dt: float, n: int, a_bytes: bytes,
                 b_bytes: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretization (Van Loan) of x' = A x + B w, w white of spectral density pi,
    for A (n, n) and B given by their float64 bytes: the transition matrix Phi, the
    Cholesky factors of the frame's noise covariance Qd and of the stationary covariance P0
    (Phi P0 Phi' + Qd = P0). Computed once per (dt, A, B) in a process; read-only."""
    from scipy.linalg import expm, solve_discrete_lyapunov  # once per (dt, A, B) in a process

    a = np.frombuffer(a_bytes).reshape(n, n)
    b = np.frombuffer(b_bytes).reshape(n, -1)
    q = np.pi * (b @ b.T)
    m = expm(np.block([[-a, q], [np.zeros((n, n)), a.T]]) * dt)
    phi = m[n:, n:].T
    qd = phi @ m[:n, n:]
    qd_chol = np.linalg.cholesky(0.5 * (qd + qd.T) + 1e-18 * np.eye(n))
    p0 = solve_discrete_lyapunov(phi, qd)
    p0_chol = np.linalg.cholesky(0.5 * (p0 + p0.T) + 1e-18 * np.eye(n))
    for x in (m, phi, qd_chol, p0_chol):
        x.flags.writeable = False
    return phi, qd_chol, p0_chol


def _block_diag(blocks: list[np.ndarray]) -> np.ndarray:
    """The block-diagonal matrix of 2-D float64 `blocks`: the values
    `scipy.linalg.block_diag` gives (copied, zeros elsewhere), without its per-call cost."""
    out = np.zeros((sum(blk.shape[0] for blk in blocks), sum(blk.shape[1] for blk in blocks)))
    row = col = 0
    for blk in blocks:
        rows, cols = blk.shape
        out[row:row + rows, col:col + cols] = blk
        row, col = row + rows, col + cols
    return out


class DrydenTurbulence:
    """Body-axis Dryden gusts [u_g, v_g, w_g] (m/s) and p_g (rad/s), one sample per `step`.

    Filters (MIL-F-8785C, V true airspeed, b span):
      H_u = s_u sqrt(2 L_u / (pi V)) / (1 + L_u s / V)
      H_v = s_v sqrt(L_v / (pi V)) (1 + sqrt(3) L_v s / V) / (1 + L_v s / V)^2, H_w alike
      H_p = s_w sqrt(0.8 / V) (pi / (4 b))^(1/6) / (L_w^(1/3) (1 + 4 b s / (pi V)))
    driven by white noise of spectral density pi (the normalisation for which H_u gives the
    variance s_u^2). The parameters are frozen at the flight condition (V_m_s, h_m) given.
    """

    def __init__(self, rng: np.random.Generator, dt: float, airspeed_m_s: float, h_m: float,
                 span_m: float, w20_kt: float, sigma_m_s: float | None = None) -> None:
        lengths, sigmas = dryden_scales(h_m, w20_kt)
        if sigma_m_s is not None:
            sigmas = np.full(3, float(sigma_m_s))
        v = float(airspeed_m_s)
        lu, lv, lw = lengths
        blocks = [self._first_order(lu / v, sigmas[0] * np.sqrt(2 * lu / (np.pi * v))),
                  self._second_order(lv / v, sigmas[1] * np.sqrt(lv / (np.pi * v))),
                  self._second_order(lw / v, sigmas[2] * np.sqrt(lw / (np.pi * v)))]
        k_p = sigmas[2] * np.sqrt(0.8 / v) * (np.pi / (4 * span_m)) ** (1 / 6) / lw ** (1 / 3)
        blocks.append(self._first_order(4 * span_m / (np.pi * v), k_p))
        a, b, self._c = (_block_diag([blk[i] for blk in blocks]) for i in range(3))
        n = a.shape[0]
        # The intensities enter only C: the discretized dynamics depend on the airspeed,
        # the scale lengths, the span and dt, the same for every run at one condition.
        self._phi, self._qd_chol, self._p0_chol = _discretized(dt, n, a.tobytes(), b.tobytes())
        self._rng = rng
        self._x = self._p0_chol @ rng.standard_normal(n)

    @staticmethod
    def _first_order(tau: float, gain: float):
        """K / (1 + tau s) as (A, B, C)."""
        return np.array([[-1 / tau]]), np.array([[1.0]]), np.array([[gain / tau]])

    @staticmethod
    def _second_order(tau: float, gain: float):
        """K (1 + sqrt(3) tau s) / (1 + tau s)^2 as (A, B, C), controllable canonical form."""
        a = np.array([[0.0, 1.0], [-1 / tau**2, -2 / tau]])
        c = np.array([[gain / tau**2, gain * np.sqrt(3) / tau]])
        return a, np.array([[0.0], [1.0]]), c

    def step(self) -> np.ndarray:
        """Advance one frame; return [u_g, v_g, w_g] (m/s, body) and p_g (rad/s), shape (4,)."""
        y = self._c @ self._x
        self._x = self._phi @ self._x + self._qd_chol @ self._rng.standard_normal(len(self._x))
        return y

    def sequence(self, n_frames: int) -> np.ndarray:
        """(n_frames, 4) the next n_frames `step`s at once: the same draws (taken in one call)
        and the same products, so bit for bit what n_frames calls of `step` return.

        The state-independent products (the noise through the Cholesky factor, the output
        matrix on every state) are taken as stacked matrix-vector products, which numpy
        evaluates with the same BLAS matrix-vector kernel per row as `step`'s ``@``; only
        the recursion itself loops in Python, writing each state into its row of one array.

        (*) Phi is a transposed view (column-major strides, `_discretized`), for which ``@``
        calls ``cblas_dgemv(RowMajor, Trans, ...)`` (numpy/_core/src/umath/matmul.c.src,
        ``gemv``), the column-major non-transposed kernel; ``ndarray.dot`` of its
        column-major copy calls ``cblas_dgemv(ColMajor, NoTrans, ...)``
        (numpy/_core/src/common/cblasfuncs.c): the same kernel, the same sums (a C-ordered
        copy would not be: ``dot`` then takes the transposed kernel). Given an output row,
        ``dot`` zeroes it and makes that same call into it (``cblas_matrixproduct``: a new
        result or ``out`` alike), and ``np.add`` into the row is `step`'s ``+``.
        tests/test_disturbances.py checks ``sequence`` against ``step`` bit for bit."""
        n = len(self._x)
        z = self._rng.standard_normal((n_frames, n))
        noise = np.matmul(self._qd_chol, z[:, :, None])[:, :, 0]
        states = np.empty((n_frames + 1, n))
        states[0] = self._x
        rows = list(states)  # row k: the state of frame k (views)
        transition = np.asfortranarray(self._phi).dot  # = `phi @ x`, half the overhead (*)
        add = np.add
        for x, x_next, noise_k in zip(rows[:-1], rows[1:], noise, strict=True):
            transition(x, x_next)
            add(x_next, noise_k, x_next)
        self._x = states[n_frames].copy()
        return np.matmul(self._c, states[:n_frames, :, None])[:, :, 0]


def _direction_cosines(phi: float, theta: float, psi: float) -> tuple[float, ...]:
    """The nine elements of C_bn (body <- NED) for the 3-2-1 Euler angles (rad), row by row.

    Taken in Python floats: `math.cos` and `math.sin` equal numpy's bit for bit here, and
    each product rounds as numpy's scalars do (checked in tests/test_disturbances.py)."""
    try:
        cf, sf = math.cos(phi), math.sin(phi)
        ct, st = math.cos(theta), math.sin(theta)
        cp, sp = math.cos(psi), math.sin(psi)
    except ValueError:  # an infinite angle: NaN, as numpy gives it
        cf, sf, ct, st, cp, sp = (float(f(a)) for a in (phi, theta, psi)
                                  for f in (np.cos, np.sin))
    return (ct * cp, ct * sp, -st,
            sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct,
            cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct)


def body_to_ned(vec_body: np.ndarray, phi: float, theta: float, psi: float) -> np.ndarray:
    """Rotate a body-axis vector (3,) to north-east-down with the 3-2-1 Euler angles (rad):
    C_bn' v, by numpy's matrix-vector product."""
    c_bn = np.array(_direction_cosines(phi, theta, psi)).reshape(3, 3)
    return c_bn.T @ np.asarray(vec_body, dtype=float)


GUST_PROPERTIES = ("atmosphere/gust-north-fps", "atmosphere/gust-east-fps",
                   "atmosphere/gust-down-fps")


def gust_ned_fps(gust_body_m_s: np.ndarray, phi: float, theta: float,
                 psi: float) -> list[float]:
    """[north, east, down] (ft/s) for body-axis linear gusts [u_g, v_g, w_g] (m/s): the
    values of `GUST_PROPERTIES`."""
    return [v / FT for v in body_to_ned(gust_body_m_s[:3], phi, theta, psi).tolist()]


class GustRotation:
    """`gust_ned_fps` for every frame of a flight, the same products, written to the gust
    properties' `setters` (north, east, down): the direction cosines go into one buffer kept
    for the flight (C_bn' a view of it, laid out as `body_to_ned`'s) instead of a new matrix
    each frame, computed there, and the values divided and written, by the C fast path
    (`harness.aircraft._frame`: direction_cosines, set_each) unless it declines. Call with a
    contiguous float64 gust (3,)."""

    def __init__(self, setters: tuple[Callable[[float], object], ...]) -> None:
        self._cosines = np.empty(9)
        self._c_nb = self._cosines.reshape(3, 3).T
        self._setters = tuple(setters)

    def __call__(self, gust_body_m_s: np.ndarray, phi: float, theta: float,
                 psi: float) -> None:
        fast = fast_paths.frame
        if fast is None or not fast.direction_cosines(self._cosines, phi, theta, psi):
            self._cosines[:] = _direction_cosines(phi, theta, psi)
        # `.dot` on this Fortran-ordered view makes the BLAS call `@` makes (column-major,
        # not transposed: numpy's cblasfuncs.c and matmul.c.src), with less overhead
        ned_m_s = self._c_nb.dot(gust_body_m_s)
        if fast is None or not fast.set_each(self._setters, ned_m_s, FT):
            for write, v in zip(self._setters, ned_m_s.tolist(), strict=True):
                write(v / FT)


def gust_properties(gust_body_m_s: np.ndarray, phi: float, theta: float,
                    psi: float) -> dict[str, float]:
    """JSBSim gust inputs (ft/s, NED) for body-axis linear gusts [u_g, v_g, w_g] (m/s)."""
    return dict(zip(GUST_PROPERTIES, gust_ned_fps(gust_body_m_s, phi, theta, psi),
                    strict=True))


def jsbsim_turbulence_properties(rng: np.random.Generator, w20_kt: float,
                                 severity: int) -> dict[str, float]:
    """Properties that switch on JSBSim's seeded milspec Dryden turbulence.

    Set them once after `initialize` and never again during the run: writing
    ``atmosphere/randomseed`` restarts JSBSim's generator. The seed is drawn from `rng`.
    Measured with JSBSim 1.3.3: the realisation repeats bit for bit in a fresh FDM (a new
    `T2Sim`) given the same calls, and in one put back by `T2Sim.reset`, but not in an FDM
    only re-initialised by JSBSim after earlier use (even one only used to trim).
    """
    return {
        "atmosphere/turb-type": 3.0,
        "atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps": w20_kt * KT / FT,
        "atmosphere/turbulence/milspec/severity": float(severity),
        "atmosphere/randomseed": float(rng.integers(1, 2**31 - 1)),
    }
