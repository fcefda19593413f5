"""Seed Section 4.6.1: scalar roll dynamics x' = L_p x + L_d [u + w(t) x] (eq 145) with a
square-wave ideal weight, closed by the nominal law plus an adaptive element (test helper).

L_p = -1, L_d = 1, A_m = -2, B_m = 2 (so K1 = 1, K2 = 2), Q_m = 2 -> P = 0.5, beta(x) = x.
The seed does not state the command; we use r(t) = square wave +-1 of period 8 s.
Plant and reference model are discretized exactly for inputs held over the control frame.
"""

from __future__ import annotations

import numpy as np

from controllers.basis import SeparableBasis
from controllers.dfmrac import DerivativeFreeWeights
from controllers.mrac import GradientWeights

L_P, L_D, A_M, B_M, Q_M = -1.0, 1.0, -2.0, 2.0, 2.0
K1, K2 = (L_P - A_M) / L_D, B_M / L_D
P = Q_M / (-2.0 * A_M)  # eq 8, scalar


def ideal_weight(t: np.ndarray) -> np.ndarray:
    """w(t): square wave, amplitude 1.0, period 5.0 s."""
    return np.where(np.mod(t, 5.0) < 2.5, 1.0, -1.0)


def command(t: np.ndarray) -> np.ndarray:
    return np.where(np.mod(t, 8.0) < 4.0, 1.0, -1.0)


def simulate(adaptive: str, t_end: float = 30.0, dt: float = 1e-3, gamma: float = 100.0,
             omega1: float = 0.5, kappa2: float = 200.0, tau: float = 0.01):
    """Run the loop; adaptive in {"none", "mrac", "dfmrac"}. Returns t, x, x_m, u, w_hat."""
    n = int(round(t_end / dt))
    t = np.arange(n) * dt
    w_true, r = ideal_weight(t), command(t)
    basis = SeparableBasis(1, (0,), kind="linear", bias=False)
    if adaptive == "mrac":
        law = GradientWeights(1, 1, gamma, dt)                       # eq 7, Euler (eq 95)
    elif adaptive == "dfmrac":
        law = DerivativeFreeWeights(1, 1, omega1, kappa2, tau, dt)   # eq 76 with eq 78
    x = xm = 0.0
    phim = np.exp(A_M * dt)
    gm = (phim - 1.0) / A_M * B_M
    xs, xms, us, ws = (np.zeros(n) for _ in range(4))
    for k in range(n):
        e = x - xm
        w_hat = 0.0
        if adaptive != "none":
            beta = basis.evaluate(np.array([x]))
            w_hat = float(law.update(beta, np.array([e * P * L_D]))[0, 0])
        u = -K1 * x + K2 * r[k] - w_hat * x                            # eqs 2, 5, 6
        xs[k], xms[k], us[k], ws[k] = x, xm, u, w_hat
        a = L_P + L_D * w_true[k]
        phi = np.exp(a * dt)
        gain = (phi - 1.0) / a if a != 0.0 else dt
        x = phi * x + gain * L_D * u
        xm = phim * xm + gm * r[k]
    return t, xs, xms, us, ws


def rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(v))))
