"""Chapter IV additions: Table 1 modifications on the DF-MRAC core, input-uncertainty gains,
and the design aids (eqs 97, 104, 107-109)."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from controllers.basis import SeparableBasis
from controllers.dfmrac import DerivativeFreeWeights
from controllers.dfmrac_bounds import bound_and_rate, figure_curves, optimal_eta
from controllers.dfmrac_modifications import MODIFICATIONS, DFMRACUpdate
from controllers.kalman_modification import (
    AugmentingAdaptiveLaw,
    InputGainUpdate,
    StateFeedbackDesign,
    StepInput,
)
from controllers.plants import roll_matrices


@pytest.mark.parametrize("k1,k2", [(0.01, 1.0), (0.03, 7.0), (0.2, 5.0), (0.3, 10.0)])
def test_eta_star_maximises_the_convergence_rate(k1, k2):
    eta = optimal_eta(k1, k2)
    assert 1.0 < eta < 1.0 / k1
    res = minimize_scalar(lambda e: -bound_and_rate(k1, k2, e, 0.01).convergence_rate,
                          bounds=(1 + 1e-9, 1 / k1 - 1e-9), method="bounded",
                          options={"xatol": 1e-10})
    assert res.x == pytest.approx(eta, rel=1e-5)


def test_bound_formulae_eqs_92_93_97():
    p = bound_and_rate(0.1, 4.0, 3.0, tau=0.5, delta_star=2.0)
    psi1 = 2.0 / np.sqrt(4.0 * (1 - 0.3))
    psi2 = psi1 * np.sqrt(4.0 * 3.0 / 2.0)
    rho = 1 / 12.0
    assert p.psi1 == pytest.approx(psi1) and p.psi2 == pytest.approx(psi2)
    assert p.ultimate_bound == pytest.approx(np.sqrt(2.0 * psi1**2 + rho * 0.5 * psi2**2))
    with pytest.raises(ValueError, match="eta"):
        bound_and_rate(0.1, 4.0, 11.0, tau=0.5)


def test_figure_curves_shapes():
    c = figure_curves((0.01, 0.1), 0.01, np.linspace(1, 10, 5))
    assert set(c) == {0.01, 0.1} and all(len(v) == 5 for v in c.values())


def _z(x):
    return StepInput(beta=np.array([x]), e_pb=np.array([0.3 * x]), e_norm=abs(x),
                     beta_x=np.array([[1.0]]), u_e=0.0, e_vec=np.array([x]))


def test_original_rule_is_the_dfmrac_core():
    rule = DFMRACUpdate(0.5, 200.0, 0.01)
    rule.bind(np.array([[0.5]]), np.array([[1.0]]), np.array([[-2.0]]))
    core = DerivativeFreeWeights(1, 1, 0.5, 200.0, 0.01, 1e-3)
    W = np.zeros((1, 1))
    for k in range(50):
        z = _z(np.sin(0.1 * k))
        W = rule.step(W, z, 1e-3)
        ref = core.update(z.beta, z.e_pb).copy()
        np.testing.assert_array_equal(W, ref)


def test_sigma_modification_solves_eq_111_implicitly():
    rule = DFMRACUpdate(0.5, 200.0, 0.01, "sigma", 0.1)
    rule.bind(np.array([[0.5]]), np.array([[1.0]]), np.array([[-2.0]]))
    z = _z(0.4)
    W = rule.step(np.zeros((1, 1)), z, 1e-3)
    # first frame: W = kappa_2 [beta e^T P B - kappa_m W]  ->  W = k2 b ePB / (1 + k2 km)
    assert W[0, 0] == pytest.approx(200.0 * 0.4 * 0.12 / (1 + 200.0 * 0.1))


@pytest.mark.parametrize("mod", MODIFICATIONS)
def test_every_modification_is_deterministic(mod):
    def fly():
        rule = DFMRACUpdate(0.5, 200.0, 0.01, mod, 0.1 if mod != "original" else 0.0)
        rule.bind(np.array([[0.5]]), np.array([[1.0]]), np.array([[-2.0]]))
        W = np.zeros((1, 1))
        out = []
        for k in range(300):
            W = rule.step(W, _z(np.sin(0.05 * k)), 1e-3)
            out.append(W[0, 0])
        return np.array(out)
    a, b = fly(), fly()
    assert np.array_equal(a, b) and np.all(np.isfinite(a))


def test_unknown_modification_is_rejected():
    with pytest.raises(ValueError, match="unknown DF-MRAC modification"):
        DFMRACUpdate(0.5, 200.0, 0.01, "cmrac", 0.1)


def test_input_gains_enter_u_ad_eq_121():
    A, B = roll_matrices()
    basis = SeparableBasis(1, (0,), kind="linear", bias=False)
    gains = InputGainUpdate(0.5, 0.5, 200.0, 200.0, 0.01, 0.01)
    d = StateFeedbackDesign(A=A, B=B, K1=np.array([[1.0]]), K2=np.array([[2.0]]),
                            Q_m=np.array([[2.0]]), basis=basis, dt=1e-3, x_m0=np.zeros(1),
                            input_gains=gains)
    law = AugmentingAdaptiveLaw(d, DFMRACUpdate(0.5, 200.0, 0.01))
    x, r = np.array([0.2]), np.array([1.0])
    u = law.update(0.0, x, r)
    ePB = 0.2 * 0.5                                       # e = x (x_m = 0), P = 0.5, B = 1
    W = 200.0 * 0.2 * ePB                                 # (76) first frame
    K1e, K2e = 200.0 * 0.2 * ePB, 200.0 * 1.0 * ePB       # (128), (129) first frame
    u_n = -1.0 * 0.2 + 2.0 * 1.0
    assert u[0] == pytest.approx(u_n - (W * 0.2 + K1e * 0.2 + K2e * 1.0))
