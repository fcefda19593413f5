"""Standard MRAC weight update, eq 7, with the sigma (eq 36/41), e (eq 10) and ALR (eq 33)
modifications, integrated at the frame rate.

dW/dt = Gamma [beta e^T P B - sigma W - sigma_e ||e|| W - k_grad beta_x beta_x^T W]  (eqs 7, 10, 33)

Integration method (stated, Remark 4.15): semi-implicit Euler with step dt. The data term uses
the current frame's beta(x_k), e_k; the modification (damping) terms are taken at the new weight
W_k (backward Euler), so a large gain cannot make the discretization of the damping unstable:
  W_k (I + dt Gamma_j (sigma + sigma_e ||e_k|| + k_grad S_k))
      = W_{k-1} + dt Gamma_j beta_k e_k^T P B
Without modifications this is exactly eq 95 (Remark 4.3): W_k = W_{k-1} + gamma dt beta e^T P B.
Shapes: W (s, m); beta (s,); e^T P B (m,); S = beta_x beta_x^T diagonal (s,) or dense (s, s).
"""

from __future__ import annotations

import numpy as np

from controllers.dfmrac import diagonal_gain
from controllers.errors import GainConditionError


class GradientWeights:
    """The eq 7 integrator of the adaptive weights, with optional eq 10 / eq 33 modifications."""

    def __init__(self, size: int, channels: int, gamma: float | np.ndarray, dt_s: float,
                 sigma: float = 0.0, e_sigma: float = 0.0, k_grad: float = 0.0) -> None:
        self.size, self.channels = int(size), int(channels)
        self.gamma = diagonal_gain(gamma, self.channels, "gamma")
        for name, val in (("sigma", sigma), ("e_sigma", e_sigma), ("k_grad", k_grad)):
            if not (val >= 0.0 and np.isfinite(val)):
                raise GainConditionError(f"{name} = {val} must be >= 0 (eqs 10, 33)")
        if not dt_s > 0.0:
            raise GainConditionError(f"dt = {dt_s} s must be > 0")
        self.dt = float(dt_s)
        self.sigma, self.e_sigma, self.k_grad = float(sigma), float(e_sigma), float(k_grad)
        self._dt_gamma = self.dt * self.gamma  # (m,)
        self.weights = np.zeros((self.size, self.channels))
        self._step = np.zeros((self.size, self.channels))

    def reset(self) -> None:
        self.weights.fill(0.0)

    def update(self, beta: np.ndarray, e_pb: np.ndarray, e_norm: float = 0.0,
               gram: float | np.ndarray = 0.0) -> np.ndarray:
        """One frame: returns W_k (internal array; copy to keep). gram = beta_x beta_x^T."""
        w = self.weights
        np.multiply(beta[:, None], e_pb * self._dt_gamma, out=self._step)
        w += self._step                                           # eq 7 data term (Euler)
        damp = self.sigma + self.e_sigma * float(e_norm)          # eq 36 / eq 10
        g = np.asarray(gram, dtype=float)
        if self.k_grad and g.ndim == 2:                           # eq 33, dense beta_x beta_x^T
            eye = np.eye(self.size)
            for j in range(self.channels):
                a = eye * (1.0 + self._dt_gamma[j] * damp) + self._dt_gamma[j] * self.k_grad * g
                w[:, j] = np.linalg.solve(a, w[:, j])
        elif damp or (self.k_grad and np.any(g)):                 # diagonal: exact elementwise
            d = damp + self.k_grad * np.broadcast_to(g, (self.size,))
            den = d[:, None] * self._dt_gamma
            den += 1.0
            w /= den
        return w
