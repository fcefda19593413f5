"""Kalman-filter modifications and KF adaptive laws (seed Chapters II and III) on a
state-feedback augmenting adaptive controller (eqs 2, 4-8).

    u = u_n - u_ad,  u_n = -K_1 x + K_2 r,  u_ad = W_hat^T beta(x)          (2), (5), (6)
    x_m_dot = A_m x_m + B_m r  (+ B u_e with hedging)                         (4)
    e = x - x_m,  P from 0 = A_m^T P + P A_m + Q_m                            (8)

Weight-update rules (one class each, the seed's equation numbers at the lines):
  GradientUpdate        eq 7 with sigma (36), e (10) and ALR (33) terms — the comparison laws
  KFeModification       eqs 27-29  (KF alternative to e-modification)
  KFALR                 eq 34      (KF alternative to ALR)
  UeModification        eqs 37-39  (u_e-modification for actuator dynamics and limits)
  KFAdaptiveGain        eqs 64-65 (KF_sigma-AC) and 66-67 (KF_e-AC)
Hedging (reference model driven by B u_e) is an option of the law, used with eq 36.

Discretisation (stated; deterministic): sampled every dt. The data term beta e^T P B is taken
explicitly (forward Euler); linear damping terms on W_hat are taken implicitly at the new weight
(backward Euler), so high modification gains cannot make the discretisation itself unstable. The
scalar Kalman variances (28, 38, and 65/67 with S = s I) use the exact solution of
s_dot = q - c s^2 over the frame with c held; the matrix variance of eq 34 uses
S+ = (I + dt S M)^-1 (S + dt Q). The reference model and the actuator estimate are propagated
with their exact zero-order-hold transitions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.special import expit

from controllers.dfmrac import DerivativeFreeGain
from controllers.mrac import GradientWeights


def logistic(x: np.ndarray) -> np.ndarray:
    """1 / (1 + e^-x), the sigmoid of Sections 2.4 and 3.6."""
    return expit(np.asarray(x, dtype=float))


@dataclass(frozen=True)
class LogisticBasis:
    """beta(x) = [1 (if bias), 1/(1 + e^-x_i)...] and its Jacobian beta_x (s x n)."""

    n_states: int
    bias: bool = True

    @property
    def size(self) -> int:
        return self.n_states + (1 if self.bias else 0)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        f = logistic(x[: self.n_states])
        return np.concatenate(([1.0], f)) if self.bias else f

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        f = logistic(x[: self.n_states])
        jac = np.diag(f * (1.0 - f))
        return np.vstack([np.zeros((1, self.n_states)), jac]) if self.bias else jac


def scalar_riccati_step(s: float, c: float, q: float, dt: float) -> float:
    """Exact s(t + dt) of s_dot = q - c s^2 with c >= 0, q > 0 held (eqs 28, 38, 65, 67)."""
    if c <= 0.0:
        return s + q * dt
    a = np.sqrt(q * c)
    s_inf = np.sqrt(q / c)
    th = np.tanh(a * dt)
    return float(s_inf * (s + s_inf * th) / (s_inf + s * th))


@dataclass
class StepInput:
    """What a weight-update rule sees each frame (shapes: s basis terms, m inputs, n states)."""

    beta: np.ndarray          # (s,)
    e_pb: np.ndarray          # e^T P B, (m,)
    e_norm: float             # |e|
    beta_x: np.ndarray        # (s, n)
    u_e: float                # |u_s - u| (estimated actuator output minus command)
    e_vec: np.ndarray | None = None   # e = x - x_m, (n,)
    x: np.ndarray | None = None       # plant state x(t), (n,) (CMRAC filters)
    u_prev: np.ndarray | None = None  # control held over the last frame [t - dt, t), (m,)


class GradientUpdate:
    """Eq 7 with the sigma (36), e (10) and ALR (33) modifications:
    W_dot = gamma [beta e^T P B - sigma W - sigma_e |e| W - k_grad beta_x beta_x^T W].

    A thin adapter onto the project's standard MRAC core `controllers.mrac.GradientWeights`
    (same semi-implicit Euler: data term explicit, damping implicit).
    """

    def __init__(self, gamma: float, sigma: float = 0.0, e_sigma: float = 0.0,
                 k_grad: float = 0.0) -> None:
        for name, v in (("gamma", gamma), ("sigma", sigma), ("e_sigma", e_sigma),
                        ("k_grad", k_grad)):
            if not (np.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")
        self.gamma, self.sigma, self.e_sigma, self.k_grad = gamma, sigma, e_sigma, k_grad
        self._core: GradientWeights | None = None

    def reset(self) -> None:
        if self._core is not None:
            self._core.reset()

    def step(self, W: np.ndarray, z: StepInput, dt: float) -> np.ndarray:
        if self._core is None or self._core.weights.shape != W.shape:
            self._core = GradientWeights(W.shape[0], W.shape[1], self.gamma, dt,
                                         sigma=self.sigma, e_sigma=self.e_sigma,
                                         k_grad=self.k_grad)
        self._core.weights[...] = W
        gram = z.beta_x @ z.beta_x.T if self.k_grad else 0.0                # (33)
        return self._core.update(z.beta, z.e_pb, z.e_norm, gram).copy()     # (7), (10), (36)


class KFeModification:
    """Eqs 27-29: W_dot = gamma [beta e^T P B - sigma_kf |e| s / r W], s_dot = -|e| s^2/r + q."""

    def __init__(self, gamma: float, sigma_kf: float, q: float = 1.0, r: float = 1e-3,
                 s0: float = 1.0) -> None:
        if min(gamma, sigma_kf, q, r, s0) <= 0.0:
            raise ValueError("KF e-modification needs gamma, sigma_kf, q, r, s0 > 0")
        self.gamma, self.sigma_kf, self.q, self.r, self.s0 = gamma, sigma_kf, q, r, s0
        self.reset()

    def reset(self) -> None:
        self.s = self.s0

    def step(self, W: np.ndarray, z: StepInput, dt: float) -> np.ndarray:
        self.s = scalar_riccati_step(self.s, z.e_norm / self.r, self.q, dt)    # (28)
        damp = self.sigma_kf * z.e_norm * self.s / self.r                      # (27)
        return (W + dt * self.gamma * np.outer(z.beta, z.e_pb)) / \
            (1.0 + dt * self.gamma * damp)                                     # (29)


class UeModification:
    """Eqs 37-39: W_dot = gamma [beta e^T P B - sigma W - sigma_ue |u_e| s / r W],
    s_dot = -|u_e| s^2 / r + q, with u_e = u_s - u from the law's actuator estimate."""

    def __init__(self, gamma: float, sigma: float, sigma_ue: float, q: float = 1.0,
                 r: float = 1e-3, s0: float = 1.0) -> None:
        if min(gamma, sigma_ue, q, r, s0) <= 0.0 or sigma < 0.0:
            raise ValueError("u_e-modification needs gamma, sigma_ue, q, r, s0 > 0, sigma >= 0")
        self.gamma, self.sigma, self.sigma_ue = gamma, sigma, sigma_ue
        self.q, self.r, self.s0 = q, r, s0
        self.reset()

    def reset(self) -> None:
        self.s = self.s0

    def step(self, W: np.ndarray, z: StepInput, dt: float) -> np.ndarray:
        self.s = scalar_riccati_step(self.s, abs(z.u_e) / self.r, self.q, dt)   # (38)
        damp = self.sigma + self.sigma_ue * abs(z.u_e) * self.s / self.r        # (36), (37)
        return (W + dt * self.gamma * np.outer(z.beta, z.e_pb)) / \
            (1.0 + dt * self.gamma * damp)                                      # (39)


class KFALR:
    """Eq 34: W_dot = gamma [beta e^T P B - sigma |e| W - k_kf S beta_x R^-1 beta_x^T W],
    S_dot = -S beta_x R^-1 beta_x^T S + Q, with Q = q I_s, R = r I_n, S_0 = s0 I_s.

    Dimension note: the constraint W^T beta_x = 0 has l = n columns, so R is n x n; the seed's
    "R = 1e-3 I_3" (Section 2.4, s = 3) is read as R = 1e-3 I.
    """

    def __init__(self, gamma: float, k_kf: float, sigma: float = 0.0, q: float = 1.0,
                 r: float = 1e-3, s0: float = 1.0) -> None:
        if min(gamma, k_kf, q, r, s0) <= 0.0 or sigma < 0.0:
            raise ValueError("KF-ALR needs gamma, k_kf, q, r, s0 > 0 and sigma >= 0")
        self.gamma, self.k_kf, self.sigma, self.q, self.r, self.s0 = gamma, k_kf, sigma, q, r, s0
        self.S: np.ndarray | None = None

    def reset(self) -> None:
        self.S = None

    def step(self, W: np.ndarray, z: StepInput, dt: float) -> np.ndarray:
        s = len(z.beta)
        eye = np.eye(s)
        if self.S is None:
            self.S = self.s0 * eye
        M = z.beta_x @ z.beta_x.T / self.r                               # phi R^-1 phi^T
        self.S = np.linalg.solve(eye + dt * self.S @ M, self.S + dt * self.q * eye)   # (34)
        self.S = 0.5 * (self.S + self.S.T)
        damp = self.sigma * z.e_norm * eye + self.k_kf * self.S @ M                   # (34)
        return np.linalg.solve(eye + dt * self.gamma * damp,
                               W + dt * self.gamma * np.outer(z.beta, z.e_pb))        # (34)


class KFAdaptiveGain:
    """KF-AC (Chapter III) with Q = q I, R = r I, S_0 = s0 I, so S = s I:
    e_mod=False: eqs 64-65, W_dot = s/r [beta e^T P B - sigma W],  s_dot = -sigma s^2/r + q;
    e_mod=True:  eqs 66-67, W_dot = s/r [beta e^T P B - sigma |e| W], s_dot = -sigma|e| s^2/r+q.
    The time-varying adaptation gain is Gamma(t) = s(t)/r (Figure 30)."""

    def __init__(self, sigma: float, q: float = 1.0, r: float = 0.01, s0: float = 1.0,
                 e_mod: bool = True) -> None:
        if min(sigma, q, r, s0) <= 0.0:
            raise ValueError("KF-AC needs sigma, q, r, s0 > 0")
        self.sigma, self.q, self.r, self.s0, self.e_mod = sigma, q, r, s0, e_mod
        self.reset()

    def reset(self) -> None:
        self.s = self.s0

    @property
    def adaptation_gain(self) -> float:
        return self.s / self.r

    def step(self, W: np.ndarray, z: StepInput, dt: float) -> np.ndarray:
        c = self.sigma * (z.e_norm if self.e_mod else 1.0)
        self.s = scalar_riccati_step(self.s, c / self.r, self.q, dt)           # (65) / (67)
        g = self.s / self.r
        return (W + dt * g * np.outer(z.beta, z.e_pb)) / (1.0 + dt * g * c)    # (64) / (66)


WeightRule = GradientUpdate | KFeModification | UeModification | KFALR | KFAdaptiveGain


@dataclass(frozen=True)
class ActuatorModel:
    """The law's model of the actuator (eq 40): u_s_dot = a (sat(u(t - delay)) - u_s)."""

    bandwidth: float
    amplitude_limit: float = float("inf")
    delay_frames: int = 0


@dataclass(frozen=True)
class InputGainUpdate:
    """Delayed-gain laws for input uncertainty, eqs 140-143 (125-126 when the taus and kappas
    equal those of eq 76): K_1e(t) = Xi_11 K_1e(t - tau_1e) + kappa_12 x e^T P B, and likewise
    K_2e with r; u_ad gains + K_1e^T x + K_2e^T r (eq 121)."""

    xi11: float
    xi21: float
    kappa12: float
    kappa22: float
    tau1e: float
    tau2e: float


@dataclass(frozen=True)
class StateFeedbackDesign:
    """A, B (n x n, n x m), K1 (m x n), K2 (m x r), Q_m (n x n), basis, dt (s), x_m0 the
    initial reference state; actuator: the law's actuator model (needed by u_e-mod/hedging);
    B_r (n x r): a command input of the plant itself (the integrator of eq 147), so that
    B_m = B K2 + B_r (eq 149); input_gains: eqs 121, 125-126 / 140-143."""

    A: np.ndarray
    B: np.ndarray
    K1: np.ndarray
    K2: np.ndarray
    Q_m: np.ndarray
    basis: Callable[[np.ndarray], np.ndarray]
    dt: float
    x_m0: np.ndarray
    actuator: ActuatorModel | None = None
    B_r: np.ndarray | None = None
    input_gains: InputGainUpdate | None = None


class AugmentingAdaptiveLaw:
    """Eqs 2, 4-6 with a weight-update rule; `update(t, x, r)` returns u (m,).

    adaptive=False gives the nominal controller (2); hedge=True drives the reference model
    with B u_e (hedging of refs 39-40), u_e from the actuator model.
    """

    def __init__(self, design: StateFeedbackDesign, rule: WeightRule | None,
                 hedge: bool = False) -> None:
        d = design
        self.design, self.rule, self.hedge = d, rule, hedge
        self.A_m = d.A - d.B @ d.K1                                     # Assumption 2.2
        self.B_m = d.B @ d.K2 + (d.B_r if d.B_r is not None else 0.0)   # (4) / (149)
        self.P = sla.solve_continuous_lyapunov(self.A_m.T, -d.Q_m)     # (8)
        self.PB = self.P @ d.B
        n, m = d.B.shape
        r = self.B_m.shape[1]
        M = np.zeros((n + r + m, n + r + m))
        M[:n, :n] = self.A_m
        M[:n, n:n + r] = self.B_m
        M[:n, n + r:] = d.B
        E = sla.expm(M * d.dt)
        self._Phi, self._Gr, self._Gu = E[:n, :n], E[:n, n:n + r], E[:n, n + r:]
        if (hedge or isinstance(rule, UeModification)) and d.actuator is None:
            raise ValueError("hedging and u_e-modification need the design's actuator model")
        if d.actuator is not None:
            self._act_decay = float(np.exp(-d.actuator.bandwidth * d.dt))
        self._s = len(self._basis(np.zeros(n)))
        if hasattr(rule, "bind"):
            rule.bind(self.P, d.B, self.A_m, A=d.A, B_r=d.B_r)
        self._gains = None
        if d.input_gains is not None:
            g = d.input_gains
            self._gains = (
                DerivativeFreeGain(n, m, g.xi11, g.kappa12, g.tau1e, d.dt, "Xi_11"),   # (140)
                DerivativeFreeGain(r, m, g.xi21, g.kappa22, g.tau2e, d.dt, "Xi_21"))   # (141)
        self.reset()

    def _basis(self, x: np.ndarray) -> np.ndarray:
        b = self.design.basis
        return b.evaluate(x).copy() if hasattr(b, "evaluate") else b(x)

    def _jacobian(self, x: np.ndarray, size: int) -> np.ndarray:
        b = self.design.basis
        return b.jacobian(x) if hasattr(b, "jacobian") else np.zeros((size, len(x)))

    def reset(self) -> None:
        d = self.design
        n, m = d.B.shape
        self.x_m = np.array(d.x_m0, dtype=float)
        self.W_hat = np.zeros((self._s, m))
        self.u_s_hat = np.zeros(m)
        frames = d.actuator.delay_frames if d.actuator is not None else 0
        self._u_fifo = np.zeros((max(frames, 1), m))
        self._fifo_head = 0
        self.u_e = np.zeros(m)
        self._u_prev = np.zeros(m)
        if self.rule is not None:
            self.rule.reset()
        if self._gains is not None:
            for g in self._gains:
                g.reset()

    def update(self, t: float, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        d = self.design
        x = np.asarray(x, dtype=float)
        r = np.atleast_1d(np.asarray(r, dtype=float))
        e = x - self.x_m
        u_n = -d.K1 @ x + d.K2 @ r                                      # (2)
        u = u_n
        if self.rule is not None:
            beta = self._basis(x)
            z = StepInput(beta=beta, e_pb=e @ self.PB, e_norm=float(np.linalg.norm(e)),
                          beta_x=self._jacobian(x, len(beta)),
                          u_e=float(np.abs(self.u_e).sum()), e_vec=e, x=x,
                          u_prev=self._u_prev.copy())
            self.W_hat = self.rule.step(self.W_hat, z, d.dt)
            u_ad = self.W_hat.T @ beta                                  # (6)
            if self._gains is not None:
                K1e = self._gains[0].update(x, z.e_pb)                  # (125) / (140)
                K2e = self._gains[1].update(r, z.e_pb)                  # (126) / (141)
                u_ad = u_ad + K1e.T @ x + K2e.T @ r                     # (121)
            u = u_n - u_ad                                              # (5)
        self._u_prev = np.array(u, dtype=float)
        if d.actuator is not None:
            self._propagate_actuator(u)
        hedge_input = self.u_e if self.hedge else np.zeros_like(u)
        self.x_m = self._Phi @ self.x_m + self._Gr @ r + self._Gu @ hedge_input   # (4)
        return u

    def _propagate_actuator(self, u: np.ndarray) -> None:
        """u_s estimate by eq (40) with the modelled delay and limit; u_e = u_s - u."""
        act = self.design.actuator
        delayed = self._u_fifo[self._fifo_head].copy() if act.delay_frames else u
        if act.delay_frames:
            self._u_fifo[self._fifo_head] = u
            self._fifo_head = (self._fifo_head + 1) % act.delay_frames
        target = np.clip(delayed, -act.amplitude_limit, act.amplitude_limit)
        self.u_e = self.u_s_hat - u                                    # u_e = u_s - u
        self.u_s_hat = target + (self.u_s_hat - target) * self._act_decay  # (40), exact ZOH
