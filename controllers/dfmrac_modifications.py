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
  CMRAC     S = beta_f beta_f^T, C = -beta_f Y^T, so S W + C = beta_f e_Y^T       (Ref. 50)

CMRAC (Table 1 row "CMRAC [50]"; Lavretsky, combined/composite MRAC, AIAA GNC 2009). The seed
only names e_Y ("the predictor estimation error defined in Ref. 50"); we use Ref. 50's idea, an
estimate of the uncertainty from filtered signals that never differentiates x. With the plant
of eqs 1/5-6, x_dot = A x + B (u + W^T beta(x)), u = u_n - u_ad, u_ad = W_hat^T beta (so the
ideal W_hat is W), apply H(s) = lambda_f / (s + lambda_f) (filters at rest at t = 0) to x, u and
beta: x_f, u_f, beta_f (beta_f as in Table 1). Since s H(s) = lambda_f (1 - H(s)), the filtered
derivative is x_dot_f = H[x_dot] = lambda_f (x - x_f) (the x(0) term decays as e^{-lambda_f t}),
and the filtered plant is x_dot_f = A x_f + B (u_f + H[W^T beta]). For constant W, H[W^T beta]
= W^T beta_f, so with B of full column rank and B^+ = (B^T B)^-1 B^T (B^+ B = I_m):

    Y   = B^+ (lambda_f (x - x_f) - A x_f) - u_f   = W^T beta_f    (m,)   filtered uncertainty
    e_Y = W_hat^T beta_f - Y                       = W_tilde^T beta_f     predictor error

and the Table 1 term -phi_2_hat beta_f e_Y^T = -kappa_m beta_f beta_f^T W_tilde drives W_hat
toward W (gradient of |e_Y|^2 / 2). e_Y contains W_hat(t), so it is solved implicitly with the
other terms by the core (S = beta_f beta_f^T dense, C = -beta_f Y^T). B^+ is the linear solve
(B^T B)^-1 B^T computed once (no SVD pinv with a cut-off); a rank-deficient B is rejected. The
pseudo-inverse-free alternative e_Y' = B^T (B (W_hat^T beta_f + u_f) - x_dot_f + A x_f) =
B^T B e_Y only reweights e_Y by B^T B > 0; we keep e_Y in the units of u_ad (as Y, W^T beta_f)
so that phi_2_hat means the same here as in the other rows. The plant may have no command input
of its own (B_r of eq 147): that term would enter Y and is not modelled, so it is rejected.

Discretisation (exact, at the law's step dt, a = exp(-lambda_f dt)): u is held over each frame
(ZOH), so u_f(t) = a u_f(t - dt) + (1 - a) u(t - dt) is exact; x and beta(x) are continuous, so
they are filtered with the exact first-order-hold (linear between the samples t - dt and t, both
known at t, hence causal) solution x_f(t) = a x_f(t - dt) + c0 x(t - dt) + c1 x(t), c1 = 1 - (1 -
a) / (lambda_f dt), c0 = 1 - a - c1. Holding x and beta by ZOH instead would leave an O(dt) bias
in Y; this leaves O(dt^2) (the within-frame curvature of x), see tests/test_dfmrac_library.py.

The core (the implicit solve for W(t) and the tau/dt ring buffer) is the project's
`controllers.dfmrac.DerivativeFreeWeights`; this module only supplies S(t) and C(t).
"""

from __future__ import annotations

import numpy as np

from controllers.dfmrac import DerivativeFreeWeights
from controllers.kalman_modification import StepInput

MODIFICATIONS = ("original", "sigma", "e", "alr", "optimal", "q", "k", "cmrac")


class FirstOrderFilter:
    """lambda_f / (s + lambda_f) at rest at t = 0, discretised exactly at step dt for an input
    held over each frame (`hold_step`, ZOH) or linear between samples (`linear_step`, FOH)."""

    def __init__(self, lambda_f: float, dt: float, shape: tuple[int, ...]) -> None:
        a = float(np.exp(-lambda_f * dt))
        self.a, self.b = a, 1.0 - a                             # ZOH: y+ = a y + (1 - a) v
        self.c1 = 1.0 - (1.0 - a) / (lambda_f * dt)             # FOH: y+ = a y + c0 v + c1 v+
        self.c0 = self.b - self.c1
        self.y = np.zeros(shape)

    def hold_step(self, v_held: np.ndarray) -> np.ndarray:
        self.y = self.a * self.y + self.b * v_held
        return self.y

    def linear_step(self, v_old: np.ndarray, v_new: np.ndarray) -> np.ndarray:
        self.y = self.a * self.y + self.c0 * v_old + self.c1 * v_new
        return self.y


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
    and Q terms and the plant's A for CMRAC (given by `bind`, which AugmentingAdaptiveLaw
    calls). lambda_f (rad/s) is the CMRAC filter bandwidth; CMRAC needs z.x and z.u_prev;
    `min_norm` lets CMRAC take a B without full column rank (see `bind`).
    After a CMRAC step, `predictor_error` (e_Y), `filtered_uncertainty` (Y) and
    `filtered_basis` (beta_f) hold that frame's values."""

    def __init__(self, omega1: float, kappa2: float, tau: float, modification: str = "original",
                 kappa_m: float = 0.0, t_d: float = 0.1, lambda_f: float = 10.0,
                 min_norm: bool = False) -> None:
        if modification not in MODIFICATIONS:
            raise ValueError(f"unknown DF-MRAC modification {modification!r}; known: "
                             + ", ".join(MODIFICATIONS))
        if modification != "original" and not kappa_m > 0.0:
            raise ValueError(f"modification {modification!r} needs kappa_m > 0 (eq 111)")
        self.omega1, self.kappa2, self.tau = omega1, kappa2, tau
        self.modification, self.kappa_m, self.t_d = modification, kappa_m, t_d
        if modification == "cmrac" and not (lambda_f > 0.0 and np.isfinite(lambda_f)):
            raise ValueError(f"CMRAC needs a filter bandwidth lambda_f > 0, got {lambda_f}")
        self.lambda_f = float(lambda_f)
        self.min_norm = min_norm
        self._core: DerivativeFreeWeights | None = None
        self._PB = self._B = self._A_m = self._A = self._B_pinv = None
        self.predictor_error = self.filtered_uncertainty = self.filtered_basis = None

    def bind(self, P: np.ndarray, B: np.ndarray, A_m: np.ndarray, A: np.ndarray | None = None,
             B_r: np.ndarray | None = None) -> None:
        self._PB, self._B, self._A_m, self._A = P @ B, B, A_m, A
        if self.modification != "cmrac":
            return
        if A is None:
            raise ValueError("CMRAC needs the plant matrix A (bind(..., A=A))")
        if B_r is not None and np.any(B_r):
            raise ValueError("CMRAC: a plant command input B_r (eq 147) is not modelled in Y")
        if np.linalg.matrix_rank(B) < B.shape[1]:
            if not self.min_norm:
                raise ValueError(f"CMRAC needs B of full column rank, B has shape {B.shape} "
                                 f"and rank {np.linalg.matrix_rank(B)}")
            # min_norm (a rank-deficient B, e.g. ganged surfaces with equal columns): only
            # B W^T beta_f is observable; Y is its minimum-norm preimage (SVD pseudo-inverse)
            # and e_Y drives the unobservable part of W_hat, which does not act on the
            # plant, to zero.
            self._B_pinv = np.linalg.pinv(B)
            return
        self._B_pinv = np.linalg.solve(B.T @ B, B.T)           # B^+ = (B^T B)^-1 B^T, (m, n)

    def reset(self) -> None:
        self._core = None
        self.predictor_error = self.filtered_uncertainty = self.filtered_basis = None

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
        if self.modification == "cmrac":
            if self._B_pinv is None:
                raise ValueError("CMRAC needs bind(P, B, A_m, A=A) before the first step")
            n_x = self._B.shape[0]
            self._x_f = FirstOrderFilter(self.lambda_f, dt, (n_x,))
            self._beta_f = FirstOrderFilter(self.lambda_f, dt, (s,))
            self._u_f = FirstOrderFilter(self.lambda_f, dt, (m,))
            self._last = None                                  # (x, beta) of the last frame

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
        elif mod == "cmrac":
            damping, coupling = self._cmrac_terms(z)
        W_new = core.update(z.beta, z.e_pb, damping, coupling).copy()          # (76), (111)
        if mod == "k":
            self._w_win.push(W_new)
        elif mod == "cmrac":
            self.predictor_error = W_new.T @ self.filtered_basis - self.filtered_uncertainty
        return W_new

    def _cmrac_terms(self, z: StepInput):
        """CMRAC (Ref. 50): S = beta_f beta_f^T, kappa_m C Gamma with C = -beta_f Y^T."""
        if z.x is None or z.u_prev is None:
            raise ValueError("CMRAC needs the plant state x and the last control u_prev in "
                             "StepInput")
        x, beta = np.asarray(z.x, dtype=float), np.asarray(z.beta, dtype=float)
        if self._last is not None:                             # filters at rest at t = 0
            x_old, beta_old = self._last
            self._x_f.linear_step(x_old, x)                    # FOH, exact
            self._beta_f.linear_step(beta_old, beta)           # Table 1 beta_f, FOH, exact
            self._u_f.hold_step(np.asarray(z.u_prev, dtype=float))   # ZOH, exact
        self._last = (x.copy(), beta.copy())
        x_f, beta_f, u_f = self._x_f.y, self._beta_f.y.copy(), self._u_f.y
        xdot_f = self.lambda_f * (x - x_f)                     # H[x_dot], no differentiation
        Y = self._B_pinv @ (xdot_f - self._A @ x_f) - u_f      # = W^T beta_f, (m,)
        self.filtered_basis, self.filtered_uncertainty = beta_f, Y
        coupling = -np.outer(beta_f, Y) * self._core.coupling_scale()
        return np.outer(beta_f, beta_f), coupling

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
