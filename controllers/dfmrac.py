"""Derivative-free MRAC weight updates: the generic eq 76 (with eq 78, the modifications of
eq 111 / Table 1 and the matrix gain of eq 153), and the delayed-gain laws eqs 125-126 / 154-155.

These cores know nothing about aircraft: they act on any system (A, B, basis) through the
quantities the seed's laws use: beta(x(t)) (s,), the row e^T(t) P B (m,) and the diagonal of the
modification matrix S(t). The AirSTAR law that wires them together is `controllers.adaptive`.
"""

from __future__ import annotations

import numpy as np

from controllers.delay import DelayLine, delay_frames
from controllers.errors import GainConditionError


def memory_gain(omega: float | np.ndarray, size: int, name: str = "Omega_1",
                allow_identity: bool = False) -> float | np.ndarray:
    """Check 0 <= Omega^T Omega < I (eqs 77 and 127) and return Omega as a float (if c I) or (s,s).

    `allow_identity` admits Omega^T Omega = I, the constant-ideal-weight case of Theorem 4.2
    (and Remark 4.3, where eq 76 with Omega = I is the Euler form eq 95 of eq 7).
    """
    om = np.asarray(omega, dtype=float)
    if om.ndim == 0:  # c I: the eigenvalues of (c I)^T (c I) are c^2
        c = float(om)
        top = c * c
        if not (top <= 1.0 + 1e-12 if allow_identity else top < 1.0):
            raise GainConditionError(
                f"{name} violates eq 77: 0 <= {name}^T {name} < I, but its largest eigenvalue "
                f"is {top:.6g} (>= 1)")
        return c
    if om.shape != (size, size):
        raise GainConditionError(f"{name} has shape {om.shape}, expected ({size}, {size})")
    top = float(np.max(np.linalg.eigvalsh(om.T @ om)))
    limit_ok = top <= 1.0 + 1e-12 if allow_identity else top < 1.0
    if not limit_ok:
        raise GainConditionError(
            f"{name} violates eq 77: 0 <= {name}^T {name} < I, but its largest eigenvalue is "
            f"{top:.6g} (>= 1)")
    if np.allclose(om, om[0, 0] * np.eye(size), rtol=0.0, atol=0.0):
        return float(om[0, 0])
    return om


def diagonal_gain(gain: float | np.ndarray, size: int, name: str) -> np.ndarray:
    """A positive diagonal gain (scalar kappa_2 of eq 78 or Gamma_kappa2 > 0 of eq 153) as (m,)."""
    g = np.asarray(gain, dtype=float)
    if g.ndim == 2:
        if g.shape != (size, size) or np.count_nonzero(g - np.diag(np.diag(g))):
            raise GainConditionError(f"{name} must be a diagonal ({size} x {size}) matrix")
        g = np.diag(g).copy()
    elif g.ndim == 0:
        g = np.full(size, float(g))
    if g.shape != (size,):
        raise GainConditionError(f"{name} has {g.size} entries, expected {size}")
    if not np.all(g > 0.0) or not np.all(np.isfinite(g)):
        raise GainConditionError(f"{name} must be > 0 (eq 78 / eq 153), got {g.tolist()}")
    return g


class DerivativeFreeWeights:
    """W(t) = Omega_1 W(t - tau) + [beta e^T P B - kappa_m (S(t) W(t) + C(t))] Gamma.

    * eq 76 with eq 78: kappa_m = 0, Gamma = kappa_2 I.
    * eq 111 / Table 1 modifications: S = I (sigma), ||e|| I (e), beta_x beta_x^T (ALR).
    * eq 153 (AirSTAR): Gamma = Gamma_kappa2 diagonal, C = beta_x K_1e G^T.
    W(t) appears on both sides; `update` solves the linear equation exactly every frame:
    W_ij (1 + kappa_m S_ii Gamma_j) = [Omega_1 W(t - tau) + (beta e^T P B - kappa_m C) Gamma]_ij
    when S is diagonal (all bases in `controllers.basis`), else column by column with a dense
    solve. W(t - tau) comes from a ring buffer of round(tau/dt) frames (weights 0 for t < 0).

    Shapes: W (s, m); beta (s,); e^T P B (m,); S diag (s,) or scalar or (s, s); C (s, m).
    """

    def __init__(self, size: int, channels: int, omega1: float | np.ndarray,
                 gain: float | np.ndarray, tau_s: float, dt_s: float, kappa_m: float = 0.0,
                 constant_ideal_weights: bool = False) -> None:
        self.size, self.channels = int(size), int(channels)
        self.omega1 = memory_gain(omega1, self.size, "Omega_1", constant_ideal_weights)
        self.gain = diagonal_gain(gain, self.channels, "Gamma_kappa2")
        if not (kappa_m >= 0.0 and np.isfinite(kappa_m)):
            raise GainConditionError(f"kappa_m = {kappa_m} must be >= 0 (eq 111)")
        self.kappa_m = float(kappa_m)
        self._km_gain = self.kappa_m * self.gain  # (m,)
        self.frames = delay_frames(tau_s, dt_s, "tau")
        self.tau_s = self.frames * dt_s
        self._history = DelayLine(self.frames, (self.size, self.channels), self.omega1)
        self.weights = np.zeros((self.size, self.channels))  # W(t) of the last update
        self._rhs = np.zeros((self.size, self.channels))
        self._denom = np.zeros((self.size, self.channels))
        self._e_pb_gain = np.zeros((1, self.channels))       # e^T P B Gamma as a row
        self._gain_row = self.gain[None, :]
        self._km_gain_row = self._km_gain[None, :]
        self._one = np.ones(())

    def reset(self) -> None:
        self._history.reset()
        self.weights.fill(0.0)

    def memory_term(self) -> np.ndarray:
        """Omega_1 W(t - tau) for the coming update (view; valid until `update`). The ring
        buffer stores Omega_1 W rather than W, which saves a product per frame."""
        return self._history.delayed()

    def update(self, beta: np.ndarray, e_pb: np.ndarray, damping: np.ndarray | None = None,
               coupling_gamma: np.ndarray | None = None) -> np.ndarray:
        """Advance one frame and return W(t) (s, m) (internal array; copy to keep).

        damping: the diagonal of S(t) (s,) (or a dense (s, s) S(t)); None for no modification.
        coupling_gamma: kappa_m C(t) Gamma (s, m), already scaled (see `coupling_scale`).
        """
        rhs = self._rhs
        np.multiply(e_pb, self._gain_row, out=self._e_pb_gain)
        np.dot(beta[:, None], self._e_pb_gain, out=rhs)        # beta e^T P B Gamma
        if coupling_gamma is not None:
            rhs -= coupling_gamma                              # - kappa_m C Gamma
        rhs += self._history.delayed()                         # Omega_1 W(t - tau)
        w = self.weights
        if damping is None or self.kappa_m == 0.0:
            w[...] = rhs
        elif damping.ndim == 1:                                # S(t) diagonal: exact, elementwise
            denom = self._denom
            np.dot(damping[:, None], self._km_gain_row, out=denom)
            denom += self._one
            np.divide(rhs, denom, out=w)
        else:                                                  # dense S(t): (I + kappa_m g_j S) w_j
            eye = np.eye(self.size)
            for j in range(self.channels):
                w[:, j] = np.linalg.solve(eye + self._km_gain[j] * damping, rhs[:, j])
        self._history.push(w)
        return w

    def coupling_scale(self) -> np.ndarray:
        """kappa_m Gamma (m,): multiply C(t) column-wise by this to get `coupling_gamma`."""
        return self._km_gain.copy()


class DerivativeFreeGain:
    """K(t) = Xi K(t - tau_e) + kappa z(t) e^T(t) P B G  (eqs 125-126, 140-143, 154-155).

    z is the regressor (x(t) for K_1e, r(t) for K_2e), shape (q,); the row e^T P B G has the
    width of the effective control (3 for the AirSTAR law). Xi is checked against eq 127.
    Several gains with the same tau_e can be stacked into one (rows concatenated): then kappa
    is one value per row and Xi block diagonal (see `stacked`). `out`: a (rows, cols) array to
    keep K(t) in (e.g. a block of a law's stacked gains).
    """

    def __init__(self, rows: int, cols: int, xi: float | np.ndarray,
                 kappa: float | np.ndarray, tau_s: float, dt_s: float, name: str = "Xi",
                 out: np.ndarray | None = None) -> None:
        self.xi = memory_gain(xi, rows, name)
        kappa_rows = np.broadcast_to(np.asarray(kappa, dtype=float), (rows,))
        if not (np.all(kappa_rows > 0.0) and np.all(np.isfinite(kappa_rows))):
            raise GainConditionError(f"kappa for {name} must be > 0 (eq 142/143), got {kappa}")
        self.kappa = float(kappa_rows[0]) if np.all(kappa_rows == kappa_rows[0]) else kappa_rows
        self.frames = delay_frames(tau_s, dt_s, f"tau for {name}")
        self._history = DelayLine(self.frames, (rows, cols), self.xi)
        if out is not None and out.shape != (rows, cols):
            raise ValueError(f"out has shape {out.shape}, expected ({rows}, {cols})")
        self.gains = np.zeros((rows, cols)) if out is None else out
        self._kz = np.zeros((rows, 1))                         # kappa z as a column
        # 0-d or (rows,) as a column: multiplies without a float conversion
        self._kappa_col = np.asarray(self.kappa)[..., None]

    @classmethod
    def stacked(cls, blocks: list[tuple[int, float | np.ndarray, float, str]], cols: int,
                tau_s: float, dt_s: float, out: np.ndarray | None = None) -> DerivativeFreeGain:
        """One gain for blocks [(rows, Xi, kappa, name), ...] that share tau_e: K = [K_1; K_2;
        ...] with the regressor [z_1, z_2, ...]; each Xi is checked on its own (eq 127)."""
        xis = [np.asarray(memory_gain(xi, rows, name)) for rows, xi, _, name in blocks]
        if all(x.ndim == 0 for x in xis) and len({float(x) for x in xis}) == 1:
            xi: float | np.ndarray = float(xis[0])
        else:
            import scipy.linalg  # here: only a law whose blocks' memory gains differ

            xi = scipy.linalg.block_diag(*[x * np.eye(rows) if x.ndim == 0 else x
                                           for x, (rows, *_) in zip(xis, blocks, strict=True)])
        kappa = np.concatenate([np.full(rows, float(k)) for rows, _, k, _ in blocks])
        names = "/".join(name for *_, name in blocks)
        return cls(int(sum(rows for rows, *_ in blocks)), cols, xi, kappa, tau_s, dt_s, names,
                   out)

    def reset(self) -> None:
        self._history.reset()
        self.gains.fill(0.0)

    def update(self, z: np.ndarray, e_pbg: np.ndarray) -> np.ndarray:
        """Advance one frame and return K(t) (rows, cols) (internal array)."""
        k = self.gains
        np.multiply(z[:, None], self._kappa_col, out=self._kz)
        np.dot(self._kz, e_pbg[None, :], out=k)                # kappa z e^T P B G
        k += self._history.delayed()                           # Xi K(t - tau_e), stored scaled
        self._history.push(k)
        return k
