"""DF-MRAC (eq 76) with the modification terms of the seed's Table 1, as a weight-update rule
for `controllers.kalman_modification.AugmentingAdaptiveLaw`.

Table 1, with phi_1 = Omega_1, phi_2 = kappa_2 and phi_2_hat = kappa_m:

    W(t) = Omega_1 W(t - tau) + kappa_2 [beta e^T P B - kappa_m (S(t) W(t) + C(t))]   (111)

  original  S = 0                                         (76), (78)
  sigma     S = I                                         Remark 4.11
  e         S = |e| I
  ALR       S = beta_x beta_x^T                           Remark 4.11
  optimal   S = -(B^T P A_m^-1 B) beta beta^T             (m = 1)
  Q         S = q q^T, C = -q c^T, q = int_{t-t_d}^t beta, c = (B^T B)^-1 B^T [e(t) - e(t-t_d)
            - int A_m e] + int u_ad                          (m = 1)
  K         S = dt I, C = int_{t-t_d}^{t-dt} W            (rectangle rule, current frame implicit)
CMRAC is not implemented: its predictor error e_Y is defined only in the seed's Ref. 50.

The core (the implicit solve for W(t) and the tau/dt ring buffer) is the project's
`controllers.dfmrac.DerivativeFreeWeights`; this module only supplies S(t) and C(t).
"""

from __future__ import annotations

import numpy as np

from controllers.dfmrac import DerivativeFreeWeights
from controllers.kalman_modification import StepInput

MODIFICATIONS = ("original", "sigma", "e", "alr", "optimal", "q", "k")


class _Window:
    """Sum over the last `frames` pushed values (a moving rectangle-rule integral / dt)."""

    def __init__(self, frames: int, shape: tuple[int, ...]) -> None:
        self.buf = np.zeros((frames, *shape))
        self.total = np.zeros(shape)
        self.k = 0

    def push(self, value: np.ndarray) -> np.ndarray:
        """Add value, drop the oldest; returns the value dropped (pushed `frames` ago)."""
        old = self.buf[self.k].copy()
        self.total += value - old
        self.buf[self.k] = value
        self.k = (self.k + 1) % len(self.buf)
        return old


class DFMRACUpdate:
    """Eq 76 / Table 1 rule: step(W, z, dt) -> W(t). Needs the law's P, B, A_m for the optimal
    and Q terms (given by `bind`, which AugmentingAdaptiveLaw calls)."""

    def __init__(self, omega1: float, kappa2: float, tau: float, modification: str = "original",
                 kappa_m: float = 0.0, t_d: float = 0.1) -> None:
        if modification not in MODIFICATIONS:
            raise ValueError(f"unknown DF-MRAC modification {modification!r}; known: "
                             + ", ".join(MODIFICATIONS))
        if modification != "original" and not kappa_m > 0.0:
            raise ValueError(f"modification {modification!r} needs kappa_m > 0 (eq 111)")
        self.omega1, self.kappa2, self.tau = omega1, kappa2, tau
        self.modification, self.kappa_m, self.t_d = modification, kappa_m, t_d
        self._core: DerivativeFreeWeights | None = None
        self._PB = self._B = self._A_m = None

    def bind(self, P: np.ndarray, B: np.ndarray, A_m: np.ndarray) -> None:
        self._PB, self._B, self._A_m = P @ B, B, A_m

    def reset(self) -> None:
        self._core = None

    def _start(self, W: np.ndarray, z: StepInput, dt: float) -> None:
        s, m = W.shape
        km = self.kappa_m if self.modification != "original" else 0.0
        self._core = DerivativeFreeWeights(s, m, self.omega1, self.kappa2, self.tau, dt,
                                           kappa_m=km)
        if self.modification in ("optimal", "q") and m != 1:
            raise ValueError(f"the {self.modification!r} modification is implemented for m = 1")
        frames = max(1, int(round(self.t_d / dt)))
        n = len(z.beta_x[0]) if z.beta_x.size else 0
        self._beta_win = _Window(frames, (s,))
        self._ame_win = _Window(frames, (m,))
        self._uad_win = _Window(frames, (m,))
        self._e_hist = _Window(frames, (max(n, 1),))
        self._w_win = _Window(frames, (s, m))
        self._e = np.zeros(max(n, 1))

    def step(self, W: np.ndarray, z: StepInput, dt: float) -> np.ndarray:
        if self._core is None:
            self._start(W, z, dt)
        core = self._core
        s = len(z.beta)
        mod = self.modification
        damping = coupling = None
        if mod == "sigma":
            damping = np.ones(s)
        elif mod == "e":
            damping = np.full(s, z.e_norm)
        elif mod == "alr":
            damping = z.beta_x @ z.beta_x.T
        elif mod == "optimal":
            c = float((self._PB.T @ np.linalg.solve(self._A_m, self._B))[0, 0])  # B^T P A_m^-1 B
            damping = -c * np.outer(z.beta, z.beta)
        elif mod == "q":
            damping, coupling = self._q_terms(W, z, dt)
        elif mod == "k":
            damping = np.full(s, dt)
            coupling = dt * self._w_win.total * core.coupling_scale()
        W_new = core.update(z.beta, z.e_pb, damping, coupling).copy()          # (76), (111)
        if mod == "k":
            self._w_win.push(W_new)
        return W_new

    def _q_terms(self, W: np.ndarray, z: StepInput, dt: float):
        """Q-modification: S = q q^T, kappa_m C Gamma with C = -q c (m = 1)."""
        e = z.e_vec
        B_pinv = np.linalg.pinv(self._B)                       # (B^T B)^-1 B^T, (m, n)
        e_old = self._e_hist.push(e)
        self._beta_win.push(z.beta * dt)
        self._ame_win.push(B_pinv @ self._A_m @ e * dt)
        self._uad_win.push(W.T @ z.beta * dt)                  # u_ad of the last frame's W
        q = self._beta_win.total
        c = B_pinv @ (e - e_old) - self._ame_win.total + self._uad_win.total
        coupling = -np.outer(q, c) * self._core.coupling_scale()
        return np.outer(q, q), coupling
