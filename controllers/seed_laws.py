"""The seed's other adaptive laws on the AirSTAR design model, flyable by name on any card.

Each law is the baseline LQR-PI plus an adaptive element u_ad = W^T beta(x_bar) in the seed's
units (the frame, basis, P and B_bar of `controllers.adaptive`, Section 4.7), with the weight
update of one of the seed's laws, integrated once per frame by the rule classes the
reproductions use (`controllers.kalman_modification`, `controllers.dfmrac_modifications`):

    channels = trim + G u_n - u_ad,  u_n = K2 r - K1 x                            (2), (5)
    MRAC + sigma / e / ALR       W_dot = gamma [beta e^T P B - S W],
                                 S = sigma I (36), sigma_e |e| I (10), k beta_x beta_x^T (33)  (7)
    KF e-modification            eqs 27-29;  KF-ALR  eq 34;  KF_e-AC  eqs 66-67
    DF-MRAC, Table 1             W(t) = Omega_1 W(t - tau) + kappa_2 [beta e^T P B
                                          - kappa_m (S W + C)]                    (76), (111)
                                 S = 0 (original), I (sigma), |e| I (e), beta_x beta_x^T (ALR),
                                 dt I + window (K), beta_f beta_f^T (CMRAC, Ref. 50)

Not on the T2: Table 1's "optimal" and "Q" rows are defined for one input (m = 1) and the
T2 design has six channels; the u_e-modification (eqs 37-39) needs an actuator model the
design does not carry. The AirSTAR DF-MRAC with K_1e, K_2e (eqs 151-155) is `dfmrac_alr`.

Parameters (the seed gives none for these laws on the GTM; ours, stated and overridable by
a card's `gains`): gamma = 10 and the modification gain 5 as the shipped `mrac` (MRACParams;
sigma = 0.01 like its sigma_e); the DF-MRAC rows use the design's Omega_1, tau and per-channel
Gamma_kappa2 with kappa_m = 5 (DFMRACParams, the seed's eq 153 values); the KF laws keep the
seed's Section 2.4 / 3.6 values of q, r, s0 (`controllers.kalman_modification`) with
gamma = 10.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from controllers.adaptive import MRACLaw, _AdaptiveLaw
from controllers.design import Design
from controllers.dfmrac_modifications import DFMRACUpdate
from controllers.errors import ControllerInputError
from controllers.kalman_modification import KFALR, KFAdaptiveGain, KFeModification, StepInput

MRAC_MODIFICATION_GAIN = 5.0   # = MRACParams.k_grad = DFMRACParams.kappa_m
MRAC_SIGMA = 0.01              # = MRACParams.e_sigma
GAMMA = 10.0                   # = MRACParams.gamma


class _Weights:
    """The adaptive weights W (s, m) of a rule law (the rule returns the new W each frame)."""

    def __init__(self, size: int, channels: int) -> None:
        self.weights = np.zeros((size, channels))

    def reset(self) -> None:
        self.weights = np.zeros_like(self.weights)


class RuleLaw(_AdaptiveLaw):
    """Baseline + W^T beta(x_bar) with a seed weight-update rule (`step(W, z, dt) -> W`).

    Each frame the rule sees (`StepInput`, seed units): beta (s,), e_bar^T P B_bar (M,),
    |e_bar|, beta_x (s, n), e_bar and x_bar (n,), and the control of the last frame as the
    channel increment in degrees (CMRAC's filters); u_e = 0 (no actuator model).
    """

    def __init__(self, design: Design, rule, name: str) -> None:
        super().__init__(design)
        self.name = name
        self.rule = rule
        self.weights = _Weights(self.basis.size, len(design.channels))
        self._linear_terms([("e_bar", self.servo.error_map * self._dx[None, :]),
                            ("nominal", self.nominal_map())])
        self._c = design.adaptive_channel_scale
        self._u_prev = np.zeros(len(design.channels))     # channel increment, deg
        if hasattr(rule, "bind"):
            d = self._dx
            a_bar = d[:, None] * design.a / d[None, :]     # x_bar_dot = A_bar x_bar + ...
            # B_r (the integrators' command input, eq 147) is left out of CMRAC's Y: it acts
            # only on the integrator rows, where B_bar is zero, so B_bar^+ B_r = 0 exactly.
            rule.bind(design.p, self._b_bar, d[:, None] * design.a_m / d[None, :], A=a_bar)

    def reset(self) -> None:
        super().reset()
        self.rule.reset()
        self._u_prev = np.zeros_like(self._u_prev)

    def update(self, t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        self.servo.measure(y, cmd)
        terms = self.terms
        terms.evaluate()
        x_bar = self.x_bar.copy()
        beta_x = self.basis.jacobian(x_bar)                  # evaluates beta(x_bar) too
        beta = self.basis.evaluate(x_bar).copy()
        e_bar = terms.e_bar.copy()
        z = StepInput(beta=beta, e_pb=terms.e_pb.copy(), e_norm=float(np.linalg.norm(e_bar)),
                      beta_x=beta_x, u_e=0.0, e_vec=e_bar, x=x_bar, u_prev=self._u_prev)
        w = self.rule.step(self.weights.weights, z, self.design.dt_s)
        self.weights.weights = w
        np.dot(beta, w, out=self.u_ad)                       # u_ad = W^T beta (deg)  (6)
        self.u_ad *= self._to_rad
        out = terms.nominal - self.u_ad                      # u = u_n - u_ad        (5)
        out += self._trim
        self._u_prev = self._c * (out - self._trim)          # held over the next frame
        self.servo.advance(terms.next_state)
        return out


def _params(name: str, defaults: dict, params: dict) -> dict:
    unknown = sorted(set(params) - set(defaults))
    if unknown:
        raise ControllerInputError(f"law {name!r} has no gain(s) {', '.join(unknown)} "
                                   f"(its gains: {', '.join(defaults)})")
    return {**defaults, **params}


def _mrac(name: str, design: Design, sigma: float, e_sigma: float, k_grad: float,
          params: dict) -> MRACLaw:
    p = _params(name, {"gamma": GAMMA, "sigma": sigma, "e_sigma": e_sigma, "k_grad": k_grad},
                params)
    law = MRACLaw(design, replace(design.mrac, **p))
    law.name = name
    return law


def mrac_sigma(design: Design, **params: float) -> MRACLaw:
    """MRAC with the sigma-modification, eqs 7 and 36."""
    return _mrac("mrac_sigma", design, MRAC_SIGMA, 0.0, 0.0, params)


def mrac_e(design: Design, **params: float) -> MRACLaw:
    """MRAC with the e-modification, eqs 7 and 10."""
    return _mrac("mrac_e", design, 0.0, MRAC_SIGMA, 0.0, params)


def mrac_alr(design: Design, **params: float) -> MRACLaw:
    """MRAC with adaptive loop recovery, eqs 7 and 33."""
    return _mrac("mrac_alr", design, 0.0, 0.0, MRAC_MODIFICATION_GAIN, params)


def kf_emod(design: Design, **params: float) -> RuleLaw:
    """KF alternative to the e-modification, eqs 27-29."""
    p = _params("kf_emod", {"gamma": GAMMA, "sigma_kf": MRAC_SIGMA, "q": 1.0, "r": 1e-3,
                            "s0": 1.0}, params)
    return RuleLaw(design, KFeModification(**p), "kf_emod")


def kf_alr(design: Design, **params: float) -> RuleLaw:
    """KF alternative to adaptive loop recovery, eq 34."""
    p = _params("kf_alr", {"gamma": GAMMA, "k_kf": MRAC_MODIFICATION_GAIN, "sigma": 0.0,
                           "q": 1.0, "r": 1e-3, "s0": 1.0}, params)
    return RuleLaw(design, KFALR(**p), "kf_alr")


def kf_ac(design: Design, **params: float) -> RuleLaw:
    """KF_e-AC, the Kalman-filter adaptive gain with e-modification, eqs 66-67."""
    p = _params("kf_ac", {"sigma": MRAC_SIGMA, "q": 1.0, "r": 0.01, "s0": 1.0}, params)
    return RuleLaw(design, KFAdaptiveGain(**p, e_mod=True), "kf_ac")


def _dfmrac_table1(modification: str, name: str, design: Design, params: dict) -> RuleLaw:
    d = design.dfmrac
    defaults = {"omega1": d.omega1, "tau_s": d.tau_s, "kappa_m": d.kappa_m, "t_d": 0.1,
                "lambda_f": 10.0}
    p = _params(name, defaults, params)
    km = p["kappa_m"] if modification != "original" else 0.0
    rule = DFMRACUpdate(p["omega1"], design.gamma_kappa2(), p["tau_s"], modification, km,
                        t_d=p["t_d"], lambda_f=p["lambda_f"], min_norm=True)   # (76), (111)
    return RuleLaw(design, rule, name)


def dfmrac_t1_original(design: Design, **params: float) -> RuleLaw:
    """DF-MRAC, eq 76 with eq 78 (Table 1 'original', no modification)."""
    return _dfmrac_table1("original", "dfmrac_t1_original", design, params)


def dfmrac_t1_sigma(design: Design, **params: float) -> RuleLaw:
    """DF-MRAC, eq 111 with S = I (Table 1 sigma, Remark 4.11)."""
    return _dfmrac_table1("sigma", "dfmrac_t1_sigma", design, params)


def dfmrac_t1_e(design: Design, **params: float) -> RuleLaw:
    """DF-MRAC, eq 111 with S = |e| I (Table 1 e)."""
    return _dfmrac_table1("e", "dfmrac_t1_e", design, params)


def dfmrac_t1_alr(design: Design, **params: float) -> RuleLaw:
    """DF-MRAC, eq 111 with S = beta_x beta_x^T (Table 1 ALR, Remark 4.11)."""
    return _dfmrac_table1("alr", "dfmrac_t1_alr", design, params)


def dfmrac_t1_k(design: Design, **params: float) -> RuleLaw:
    """DF-MRAC, eq 111 with Table 1's K-modification (S = dt I, C = window of W)."""
    return _dfmrac_table1("k", "dfmrac_t1_k", design, params)


def cmrac(design: Design, **params: float) -> RuleLaw:
    """DF-MRAC, eq 111 with Table 1's CMRAC row (Ref. 50): S = beta_f beta_f^T, C = -beta_f Y^T.
    The T2's B_bar (9 x 6) is numerically of full rank but close to rank 4 (singular values
    down to 7e-8 since the elevators roll as in NASA's model): B^+ = (B^T B)^-1 B^T then
    inverts them (README, "The seed's laws on the T2"); should B_bar lose rank (ganged pairs),
    Y uses the minimum-norm pseudo-inverse (`DFMRACUpdate` with min_norm)."""
    return _dfmrac_table1("cmrac", "cmrac", design, params)


#: The seed's laws on the T2, by name (registered as entry points in pyproject.toml).
SEED_LAWS = {f.__name__: f for f in (
    mrac_sigma, mrac_e, mrac_alr, kf_emod, kf_alr, kf_ac, dfmrac_t1_original, dfmrac_t1_sigma,
    dfmrac_t1_e, dfmrac_t1_alr, dfmrac_t1_k, cmrac)}
_MRAC_GAINS = ("gamma", "sigma", "e_sigma", "k_grad")
_DF_GAINS = ("omega1", "tau_s", "kappa_m", "t_d", "lambda_f")
for _f in (mrac_sigma, mrac_e, mrac_alr):
    _f.param_names = _MRAC_GAINS
for _f in (dfmrac_t1_original, dfmrac_t1_sigma, dfmrac_t1_e, dfmrac_t1_alr, dfmrac_t1_k, cmrac):
    _f.param_names = _DF_GAINS
kf_emod.param_names = ("gamma", "sigma_kf", "q", "r", "s0")
kf_alr.param_names = ("gamma", "k_kf", "sigma", "q", "r", "s0")
kf_ac.param_names = ("sigma", "q", "r", "s0")
