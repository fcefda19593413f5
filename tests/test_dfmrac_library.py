"""Chapter IV additions: Table 1 modifications on the DF-MRAC core, input-uncertainty gains,
and the design aids (eqs 97, 104, 107-109)."""

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import minimize_scalar

from controllers.basis import SeparableBasis
from controllers.dfmrac import DerivativeFreeWeights
from controllers.dfmrac_modifications import MODIFICATIONS, DFMRACUpdate
from controllers.kalman_modification import (
    AugmentingAdaptiveLaw,
    InputGainUpdate,
    StateFeedbackDesign,
    StepInput,
)
from harness.research.examples.runner import run_case
from harness.research.numerics.dfmrac_bounds import bound_and_rate, figure_curves, optimal_eta
from harness.research.numerics.plants import roll_matrices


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
                     beta_x=np.array([[1.0]]), u_e=0.0, e_vec=np.array([x]), x=np.array([x]),
                     u_prev=np.array([-0.5 * x]))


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
        rule.bind(np.array([[0.5]]), np.array([[1.0]]), np.array([[-2.0]]), A=np.array([[-1.0]]))
        out = []
        for _ in range(2):                                 # second pass after reset()
            rule.reset()
            W = np.zeros((1, 1))
            for k in range(300):
                W = rule.step(W, _z(np.sin(0.05 * k)), 1e-3)
                out.append(W[0, 0])
        return np.array(out)
    a, b = fly(), fly()
    assert np.array_equal(a, b) and np.all(np.isfinite(a))
    assert np.array_equal(a[:300], a[300:])               # reset() restarts identically


def test_unknown_modification_is_rejected():
    with pytest.raises(ValueError, match="unknown DF-MRAC modification"):
        DFMRACUpdate(0.5, 200.0, 0.01, "l1", 0.1)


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


# --- CMRAC (Table 1 row "CMRAC [50]") ----------------------------------------------------------

def _fly_cmrac(A, B, W, basis, dt, t_end=3.0, lambda_f=10.0):
    """Open loop: x_dot = A x + B (u + W^T beta(x)), beta linear in x (beta = [1, S x]), u held
    over each frame, integrated exactly (expm). The rule adapts on an arbitrary e^T P B signal;
    returns max |e_Y - (W_hat^T beta_f - W^T beta_f)| and max |W^T beta_f|."""
    n = A.shape[0]
    lin = np.array([basis(np.eye(n)[i]) - basis(np.zeros(n)) for i in range(n)]).T  # (s, n)
    A_cl = A + B @ W.T @ lin
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = A_cl, B
    E = expm(M * dt)
    Phi, G = E[:n, :n], E[:n, n]
    rule = DFMRACUpdate(0.5, 20.0, 0.01, "cmrac", 0.1, lambda_f=lambda_f)
    rule.bind(np.eye(n), B, A, A=A)
    x, u_prev, W_hat = np.zeros(n), np.zeros(1), np.zeros_like(W)
    err = scale = 0.0
    for k in range(int(round(t_end / dt))):
        t = k * dt
        z = StepInput(beta=basis(x), e_pb=np.array([np.sin(3.0 * t)]), e_norm=0.0,
                      beta_x=np.zeros((len(W), n)), u_e=0.0, e_vec=np.zeros(n), x=x.copy(),
                      u_prev=u_prev)
        W_hat = rule.step(W_hat, z, dt)
        bf = rule.filtered_basis
        err = max(err, float(np.abs(rule.predictor_error - (W_hat.T @ bf - W.T @ bf)).max()))
        scale = max(scale, float(np.abs(W.T @ bf).max()))
        u = np.sin(2.0 * t) + 0.5 * np.sign(np.sin(1.3 * t))
        x = Phi @ x + G * (u + W[0, 0] * basis(np.zeros(n))[0])
        u_prev = np.array([u])
    return err, scale


def test_cmrac_predictor_is_exact_when_the_samples_are_exact():
    """A = 0, beta = [1]: x is exactly linear between samples, so the FOH/ZOH filters are exact
    and Y = B^+ (lambda_f (x - x_f) - A x_f) - u_f equals W^T beta_f to rounding, from t = 0
    (plant and filters start at rest) — no derivative of x is taken."""
    A, B = np.zeros((2, 2)), np.array([[1.0], [0.5]])
    err, scale = _fly_cmrac(A, B, np.array([[0.7]]), lambda x: np.array([1.0]), 1e-3)
    assert scale > 0.5 and err < 1e-11                          # 6e-14 measured


def test_cmrac_predictor_error_on_a_linear_plant_is_second_order_in_dt():
    """n = 2, beta = [1, x1, x2], constant W: e_Y = W_hat^T beta_f - W^T beta_f holds up to the
    within-frame curvature of x, O(dt^2): measured 1.6e-5, 3.9e-6, 9.8e-7 at dt = 2, 1, 0.5 ms
    against |W^T beta_f| ~ 0.5."""
    A, B = np.array([[0.0, 1.0], [-2.0, -1.0]]), np.array([[0.0], [1.5]])
    W = np.array([[0.5], [-1.0], [0.3]])
    basis = lambda x: np.array([1.0, x[0], x[1]])  # noqa: E731
    errs = [_fly_cmrac(A, B, W, basis, dt)[0] for dt in (2e-3, 1e-3)]
    _, scale = _fly_cmrac(A, B, W, basis, 1e-3)
    assert errs[1] < 1e-5 * scale
    assert 3.5 < errs[0] / errs[1] < 4.5                       # second order


def test_cmrac_drives_w_hat_to_the_true_weight_with_the_composite_term_only():
    """Sign check (eqs 5-6: u = u_n - u_ad, u_ad = W_hat^T beta): with e^T P B = 0 the only
    term left is -phi_2_hat beta_f e_Y^T, and W_hat converges to W (phi_1 = 1 - 1e-6, tau = dt:
    nearly an integrator; a low gain, so that it averages over the excitation)."""
    A, B = np.array([[-1.0]]), np.array([[2.0]])
    W = np.array([[0.8], [-0.4]])
    basis = lambda x: np.array([1.0, x[0]])  # noqa: E731
    dt = 1e-3
    E = expm(np.array([[A[0, 0] + 2.0 * W[1, 0], 2.0], [0.0, 0.0]]) * dt)
    rule = DFMRACUpdate(0.999999, 1.0, dt, "cmrac", 0.002, lambda_f=20.0)
    rule.bind(np.eye(1), B, A, A=A)
    x, u_prev, W_hat = np.zeros(1), np.zeros(1), np.zeros((2, 1))
    for k in range(int(30.0 / dt)):
        z = StepInput(beta=basis(x), e_pb=np.zeros(1), e_norm=0.0, beta_x=np.zeros((2, 1)),
                      u_e=0.0, e_vec=np.zeros(1), x=x.copy(), u_prev=u_prev)
        W_hat = rule.step(W_hat, z, dt)
        u = np.sign(np.sin(2.0 * k * dt)) + 0.3 * np.sin(7.0 * k * dt)
        x = E[0, 0] * x + E[0, 1] * (u + W[0, 0])
        u_prev = np.array([u])
    np.testing.assert_allclose(W_hat, W, atol=0.05)


def test_cmrac_rejects_what_it_cannot_model():
    rule = DFMRACUpdate(0.5, 200.0, 0.01, "cmrac", 0.1)
    with pytest.raises(ValueError, match="plant matrix A"):
        rule.bind(np.eye(1), np.ones((1, 1)), -np.eye(1))
    with pytest.raises(ValueError, match="full column rank"):
        rule.bind(np.eye(2), np.ones((2, 2)), -np.eye(2), A=-np.eye(2))
    with pytest.raises(ValueError, match="B_r"):
        rule.bind(np.eye(2), np.ones((2, 1)), -np.eye(2), A=-np.eye(2), B_r=np.ones((2, 1)))
    with pytest.raises(ValueError, match="lambda_f"):
        DFMRACUpdate(0.5, 200.0, 0.01, "cmrac", 0.1, lambda_f=0.0)


# 12-20 s; the reproduction of Section 4.6.1 is in the slow suite with the other examples
@pytest.mark.slow
def test_cmrac_flies_the_section_4_6_1_roll_example():
    """`roll-square-wave` (Section 4.6.1, eq 145, square-wave ideal weight, 12 s, dt = 0.2 ms):
    DF-MRAC + CMRAC (kappa_m = 0.1, lambda_f = 10 rad/s, both chosen, not tuned) stays bounded.
    The seed makes no claim about it beyond stability. Measured: RMS e 0.02248 (max 0.0854)
    against plain DF-MRAC 0.006636 (max 0.0162), i.e. 3.4x worse here: w(t) switches every
    2.5 s, so Y = H[w(t) x] lags W^T beta_f by the filter and the composite term pulls W_hat
    toward that lagged value after each switch."""
    from harness.research.examples.registry import SCENARIOS

    sc = SCENARIOS["roll-square-wave"]
    case = sc.cases()[0]
    laws = dict(sc.laws)
    rms = {}
    for label in ("DF-MRAC", "DF-MRAC + cmrac-mod"):
        res = run_case(case, label, laws[label](), sc.duration, sc.dt)
        assert res.diverged_at is None and np.all(np.isfinite(res.u))
        rms[label] = res.metrics["rms_error"]
    nominal = run_case(case, "nominal", laws["nominal"](), sc.duration, sc.dt)
    assert rms["DF-MRAC + cmrac-mod"] < 0.2 * nominal.metrics["rms_error"]   # 0.022 vs 0.46
    assert rms["DF-MRAC"] == pytest.approx(0.006636, rel=1e-3)
    assert rms["DF-MRAC + cmrac-mod"] == pytest.approx(0.02248, rel=1e-3)


@pytest.mark.slow
def test_cmrac_on_the_roll_example_is_slowed_by_its_filter_lag():
    """The counter-experiment for the reason above (results page, roll-square-wave): with a faster
    filter, lambda_f = 100 rad/s instead of the chosen 10, CMRAC's error falls below plain
    DF-MRAC's (measured 0.00521 against 0.006636)."""
    from harness.research.examples import roll_examples as roll
    from harness.research.examples.registry import SCENARIOS

    sc = SCENARIOS["roll-square-wave"]
    law = roll._law(lambda: DFMRACUpdate(roll.OMEGA1, roll.KAPPA2, roll.TAU, "cmrac",
                                         roll.KAPPA_M, lambda_f=100.0),
                    lambda: roll._design(roll._linear_basis()))()
    res = run_case(sc.cases()[0], "cmrac", law, sc.duration, sc.dt)
    assert res.metrics["rms_error"] == pytest.approx(0.00521, rel=2e-3)


@pytest.mark.parametrize("allow_identity", [False, True])
def test_a_scalar_memory_gain_is_checked_as_its_matrix_c_i(allow_identity) -> None:
    """The scalar shortcut of eqs 77/127 (the eigenvalues of (c I)^T (c I) are c^2) accepts
    and refuses exactly what the eigenvalue check of c I does, at the limit too; a NaN, on
    which the eigenvalue solver fails, is refused as a gain that violates eq 77."""
    from controllers.dfmrac import memory_gain
    from controllers.errors import GainConditionError

    values = [0.0, -0.0, 0.5, -0.999, 1.0 - 1e-16, 1.0, -1.0, 1.0 + 1e-13, 1.2]
    for c in [*values, *np.random.default_rng(3).uniform(-1.1, 1.1, 200)]:
        outcome = []
        for omega in (c, c * np.eye(6)):
            try:
                outcome.append(memory_gain(omega, 6, allow_identity=allow_identity))
            except GainConditionError as exc:
                outcome.append(str(exc).split(" but ")[0])
        assert outcome[0] == outcome[1], c
    with pytest.raises(GainConditionError, match="violates eq 77"):
        memory_gain(np.nan, 6, allow_identity=allow_identity)
