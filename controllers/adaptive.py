"""The AirSTAR adaptive laws on top of the baseline (Section 4.7):

* DF-MRAC (+ ALR), eqs 151-155: channels = trim + G u_n - u_ad with
  u_ad = W^T beta(x) + G K_1e^T x + G K_2e^T r                                       (152)
  W(t) = Omega_1 W(t-tau) + [beta e^T P B - kappa_m (beta_x beta_x^T W(t) + beta_x K_1e G^T)]
         Gamma_kappa2                                                                 (153)
  K_1e(t) = Xi_11 K_1e(t - tau_1e) + kappa_12 x e^T P B G                             (154)
  K_2e(t) = Xi_21 K_2e(t - tau_2e) + kappa_22 r e^T P B G                             (155)
* standard MRAC, eq 7 with the sigma, e and ALR modifications (eqs 10, 33): u_ad = W^T beta(x).

Dimensions (consistent choice, the seed's eqs 154-155 write e^T P B): K_1e is (9 x 3) and K_2e
(3 x 3) because G K^T x must be an M-vector, so their regressor row is e^T P B G (3,) - the
gradient of e^T P B Lambda G K~^T x with Lambda = I. B is the channel input matrix (9 x M).
The basis is beta(x) = [1, tanh(x_i/2) for the 6 plant states] (s = 7).
Units: the adaptive element works in the seed's GTM units (`Design.adaptive_frame`): x_bar with
u v w in ft/s, e_bar likewise, B_bar and G_bar per degree of channel, P from eq 8 in those
units; u_ad is computed in degrees and converted to radians at the output.
"""

from __future__ import annotations

import math

import numpy as np

from controllers import kernels
from controllers.baseline import BaselineLaw, LinearTerms
from controllers.basis import SeparableBasis
from controllers.design import Design, DFMRACParams, MRACParams
from controllers.dfmrac import DerivativeFreeGain, DerivativeFreeWeights
from controllers.mrac import GradientWeights


def airstar_basis(n_states: int = 9) -> SeparableBasis:
    """beta(x) = [1, (1 - e^-x_i)/(1 + e^-x_i), i = u v w p q r] (Section 4.7)."""
    return SeparableBasis(n_states, tuple(range(6)), kind="sigmoid", bias=True)


def frobenius(a: np.ndarray) -> float:
    """||a||_F: `float(np.linalg.norm(a))` bit for bit (its sqrt(x . x) over the raveled
    array), without its per-call checks (signals are read every frame)."""
    x = a.ravel(order="K")
    return math.sqrt(float(x.dot(x)))


class _AdaptiveLaw(BaselineLaw):
    """What DF-MRAC and MRAC share: the AirSTAR basis, the adaptive element's coordinates
    (seed units, see controllers.design) and P B_bar.

    Linear terms of a frame (`LinearTerms`, one product): `regressor` = [r, x_bar] (3 + n,)
    with x_bar its view [3:], and e_pb = e_bar^T P B_bar (M,); subclasses add theirs.
    """

    def __init__(self, design: Design) -> None:
        super().__init__(design)
        n = design.a.shape[0]
        self.basis = airstar_basis(n)
        self._dx, self._b_bar, self._g = design.adaptive_frame()
        self._to_rad = 1.0 / design.adaptive_channel_scale
        self._pb = design.p @ self._b_bar                # P B_bar (n, M)
        # z -> e_bar^T P B_bar, e_bar = D_x e
        self._e_pb_map = self.servo.error_map @ (self._dx[:, None] * self._pb)
        self.u_ad = np.zeros(len(design.channels))
        self._u_ad_names = tuple(f"u_ad_{name}" for name in design.channels)

    def _adaptive_maps(self) -> list[tuple[str, np.ndarray]]:
        """z -> [r, x_bar] (x_bar = D_x x) and e_bar^T P B_bar."""
        sv = self.servo
        return [("regressor", np.hstack([sv.cmd_map, sv.x_map * self._dx[None, :]])),
                ("e_pb", self._e_pb_map)]

    def _linear_terms(self, blocks: list[tuple[str, np.ndarray]]) -> None:
        self.terms = LinearTerms(self.servo, self._adaptive_maps() + blocks)
        self.regressor = self.terms.regressor
        self.x_bar = self.regressor[self.servo.cmd.size:]

    def _basis_spec(self) -> dict:
        """The basis's part of a `_kernel_spec` (the AirSTAR basis: sigmoid, with bias)."""
        b = self.basis
        return {"s": b.size, "basis_offset": b.offset, "basis_idx": b._idx.astype(np.int64),
                "xbar_off": kernels.offset(self.x_bar, self.terms.values), "beta": b._beta,
                "deriv": b._deriv}

    def reset(self) -> None:
        super().reset()
        self.weights.reset()
        self.u_ad.fill(0.0)

    @property
    def e_bar(self) -> np.ndarray:
        """The reference-model error of this frame in seed units, D_x e (n,) (a new array)."""
        return self._dx * self.terms.error

    def _u_ad_rad(self) -> np.ndarray:
        return self.u_ad

    def signals(self) -> dict[str, float]:
        """Reference-model error, |W| (Frobenius) and u_ad per channel (rad)."""
        out = super().signals()
        out["w_norm"] = frobenius(self.weights.weights)
        out.update(zip(self._u_ad_names, self._u_ad_rad().tolist(), strict=True))
        return out


class DFMRACLaw(_AdaptiveLaw):
    """Baseline + derivative-free adaptive element with ALR modification (eqs 151-155).

    With kappa_m = 0 it is plain DF-MRAC (no ALR). W(t) of the implicit eq 153 is solved
    exactly every frame (beta_x beta_x^T is diagonal for this basis, see DerivativeFreeWeights).
    K_2e and K_1e are kept stacked, [K_2e; K_1e] (3 + n, 3), the order of the regressor
    [r, x_bar], so that eq 152's gain terms are one product with it.
    """

    def __init__(self, design: Design, params: DFMRACParams | None = None,
                 name: str = "dfmrac_alr") -> None:
        super().__init__(design)
        self.name = name
        self.params = params or design.dfmrac
        p = self.params
        dt, m = design.dt_s, len(design.channels)
        n = design.a.shape[0]
        r = self.servo.cmd.size
        s = self.basis.size
        gamma = np.asarray(p.gamma_kappa2 or design.gamma_kappa2(), dtype=float)
        self.weights = DerivativeFreeWeights(s, m, p.omega1, gamma, p.tau_s, dt, p.kappa_m)
        self._gains = np.zeros((r + n, 3))                                   # [K_2e; K_1e]
        self.k2e, self.k1e = self._gains[:r], self._gains[r:]
        blocks = [(r, p.xi21, p.kappa22, "Xi_21", p.tau2e_s, self.k2e, slice(0, r)),
                  (n, p.xi11, p.kappa12, "Xi_11", p.tau1e_s, self.k1e, slice(r, None))]
        if p.tau1e_s == p.tau2e_s:  # one delay line for both, K(t) kept in _gains
            laws = [(DerivativeFreeGain.stacked([b[:4] for b in blocks], 3, p.tau1e_s, dt,
                                                out=self._gains), slice(None))]
        else:
            laws = [(DerivativeFreeGain(rows, 3, xi, kappa, tau, dt, name, out=out), sel)
                    for rows, xi, kappa, name, tau, out, sel in blocks]
        # e^T P B G (3,) and u_n = K2 r - K1 x (3,) join the linear terms       (eqs 2, 154)
        self._linear_terms([
            ("e_pbg", self._e_pb_map @ self._g),
            ("u_n", self.servo.cmd_map @ design.k2.T - self.servo.x_map @ design.k1.T)])
        # (eqs 154-155 core, its regressor rows)
        self._gain_laws = [(law, self.regressor[rows]) for law, rows in laws]
        self._bx_k1e = np.zeros((s, 3))
        self._coupling = np.zeros((s, m))
        # beta_x K_1e G^T kappa_m Gamma = (beta_x K_1e) @ (G^T scaled per channel)
        self._gt_kg = self._g.T * self.weights.coupling_scale()[None, :]
        self._k_terms = np.zeros(3)                               # K_2e^T r + K_1e^T x_bar
        # channels (rad) = trim + G_bar v / c - u_ad / c = [G, -I/c, trim] . [v, u_ad, 1]
        self._out_terms = np.zeros(3 + m + 1)                                # [v, u_ad, 1]
        self._out_terms[-1] = 1.0
        self._v = self._out_terms[:3]
        self.u_ad = self._out_terms[3:3 + m]                                 # W^T beta (deg)
        self._output = np.hstack([design.allocation, -self._to_rad * np.eye(m),
                                  self._trim[:, None]])
        self._alr = self.weights.kappa_m > 0.0
        self._kernel = kernels.law_frame(self._kernel_spec()) if type(self) is DFMRACLaw \
            else None

    def _kernel_spec(self) -> dict | None:
        """The arrays of this law's frame for `controllers.kernels`; None where its
        configuration has no C frame (a matrix Omega_1 or Xi, another basis)."""
        wt, terms, vals = self.weights, self.terms, self.terms.values
        if self.basis.kind != "sigmoid":
            return None
        laws = []
        for law, z in self._gain_laws:
            line = law._history
            if line._matrix:
                return None
            kappa = np.array(law.kappa, dtype=float).reshape(-1)
            laws.append({"row0": kernels.offset(z, vals), "rows": z.size, "frames": line.frames,
                         "per_row_kappa": int(kappa.size > 1), "kappa": kappa,
                         "xi": float(line._scale), "kz": law._kz, "gains": law.gains,
                         "history": line._buf, "line": line})
        if wt._history._matrix:
            return None
        return {**self._servo_spec(), **self._basis_spec(), "kind": 1,
                "e_pb_off": terms.offsets["e_pb"], "e_pbg_off": terms.offsets["e_pbg"],
                "u_n_off": terms.offsets["u_n"], "reg_off": terms.offsets["regressor"],
                "n_reg": self.regressor.size,
                "alr": int(self._alr), "gain_laws": laws, "gains": self._gains,
                "gt_kg": np.ascontiguousarray(self._gt_kg), "gain": wt.gain,
                "km_gain": wt._km_gain, "kappa_m": wt.kappa_m, "omega1": float(wt.omega1),
                "output": self._output, "bx_k1e": self._bx_k1e, "coupling": self._coupling,
                "rhs": wt._rhs, "denom": wt._denom, "e_pb_gain": wt._e_pb_gain,
                "weights": wt.weights, "w_history": wt._history._buf,
                "w_frames": wt.frames, "w_line": wt._history, "k_terms": self._k_terms,
                "out_terms": self._out_terms}

    def reset(self) -> None:
        super().reset()
        for law, _ in self._gain_laws:
            law.reset()

    def _u_ad_rad(self) -> np.ndarray:
        return self.u_ad * self._to_rad  # W^T beta is kept in degrees

    def signals(self) -> dict[str, float]:
        """Reference-model error, |W|, |K_1e|, |K_2e| (Frobenius) and u_ad per channel (rad)."""
        out = super().signals()
        out["k1e_norm"] = frobenius(self.k1e)
        out["k2e_norm"] = frobenius(self.k2e)
        return out

    def python_update(self, t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        """`update` in numpy, the definition of its C frame."""
        self.servo.measure(y, cmd)
        terms = self.terms
        terms.evaluate()
        e_pb, e_pbg = terms.e_pb, terms.e_pbg                # e_bar^T P B_bar (M,), e^T P B G (3,)
        beta = self.basis.evaluate(self.x_bar)
        for law, z in self._gain_laws:                       # eqs 155 (K_2e), 154 (K_1e)
            law.update(z, e_pbg)
        if self._alr:
            d = self.basis.derivative()
            self.basis.jacobian_times(self.k1e, self._bx_k1e)  # beta_x K_1e
            np.dot(self._bx_k1e, self._gt_kg, out=self._coupling)
            w = self.weights.update(beta, e_pb, d * d, self._coupling)   # eq 153, exact
        else:
            w = self.weights.update(beta, e_pb)                          # eq 76 with eq 78
        # channels = trim + G u_n - u_ad, u_ad = W^T beta + G (K_1e^T x + K_2e^T r) (151, 152),
        # evaluated in degrees as  trim + G_bar [u_n - K_1e^T x - K_2e^T r] - W^T beta
        np.dot(self.regressor, self._gains, out=self._k_terms)
        np.subtract(terms.u_n, self._k_terms, out=self._v)   # u_n - K_1e^T x - K_2e^T r
        np.dot(beta, w, out=self.u_ad)                       # W^T beta (deg)
        out = self._output.dot(self._out_terms)
        self.servo.advance(terms.next_state)
        return out


class MRACLaw(_AdaptiveLaw):
    """Baseline + standard MRAC element, eq 7 (+ eqs 10, 33), integrated semi-implicitly."""

    name = "mrac"

    def __init__(self, design: Design, params: MRACParams | None = None) -> None:
        super().__init__(design)
        self.params = params or design.mrac
        p = self.params
        self.weights = GradientWeights(self.basis.size, len(design.channels), p.gamma,
                                       design.dt_s, p.sigma, p.e_sigma, p.k_grad)
        self._linear_terms([("e_bar", self.servo.error_map * self._dx[None, :]),
                            ("nominal", self.nominal_map())])
        self._kernel = kernels.law_frame(self._kernel_spec()) if type(self) is MRACLaw else None

    def _kernel_spec(self) -> dict | None:
        """The arrays of this law's frame for `controllers.kernels` (None: another basis)."""
        wt, offsets = self.weights, self.terms.offsets
        if self.basis.kind != "sigmoid":
            return None
        return {**self._servo_spec(), **self._basis_spec(), "kind": 2,
                "e_pb_off": offsets["e_pb"], "e_bar_off": offsets["e_bar"],
                "nominal_off": offsets["nominal"], "sigma": wt.sigma, "e_sigma": wt.e_sigma,
                "k_grad": wt.k_grad, "to_rad": self._to_rad, "dt_gamma": wt._dt_gamma,
                "weights": wt.weights, "step": wt._step, "u_ad": self.u_ad,
                "e_dtg": np.zeros(wt.channels)}

    def python_update(self, t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        """`update` in numpy, the definition of its C frame."""
        self.servo.measure(y, cmd)
        terms = self.terms
        terms.evaluate()
        eb = terms.e_bar
        beta = self.basis.evaluate(self.x_bar)
        d = self.basis.derivative()
        e_norm = float(np.sqrt(eb.dot(eb)))
        w = self.weights.update(beta, terms.e_pb, e_norm, d * d)   # eqs 7, 10, 33
        np.dot(beta, w, out=self.u_ad)
        self.u_ad *= self._to_rad
        out = terms.nominal - self.u_ad
        out += self._trim
        self.servo.advance(terms.next_state)
        return out
