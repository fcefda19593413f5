"""Generic DF-MRAC (eq 76) and MRAC (eq 7) cores: Remark 4.3, eq 77, exact implicit solves,
and the first-order roll example of Section 4.6.1."""

from __future__ import annotations

import first_order_roll as fo  # tests/ is on sys.path (pytest prepend import mode)
import numpy as np
import pytest

from controllers.delay import DelayLine, delay_frames
from controllers.dfmrac import DerivativeFreeGain, DerivativeFreeWeights, memory_gain
from controllers.errors import GainConditionError
from controllers.mrac import GradientWeights


def _random_frames(n=400, s=4, m=3, seed=3):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, s)), rng.normal(size=(n, m))


def test_eq76_with_unit_memory_is_the_euler_form_eq95():
    """Remark 4.3: Omega_1 = I, kappa_2 = gamma tau_s, tau = tau_s gives eq 95 (Euler of eq 7)."""
    dt, gamma = 0.005, 7.0
    betas, epbs = _random_frames()
    df = DerivativeFreeWeights(4, 3, 1.0, gamma * dt, dt, dt, constant_ideal_weights=True)
    mr = GradientWeights(4, 3, gamma, dt)
    w95 = np.zeros((4, 3))
    worst_df = worst_mr = 0.0
    for beta, epb in zip(betas, epbs, strict=True):
        w95 = gamma * dt * np.outer(beta, epb) + w95                      # eq 95, written out
        worst_df = max(worst_df, np.max(np.abs(df.update(beta, epb) - w95)))
        worst_mr = max(worst_mr, np.max(np.abs(mr.update(beta, epb) - w95)))
    print(f"max |eq76(Omega=I) - eq95| = {worst_df:.3g}, max |eq7 Euler - eq95| = {worst_mr:.3g}")
    assert worst_df < 1e-12 and worst_mr < 1e-12
    assert np.max(np.abs(w95)) > 1.0  # the weights did move


def test_sigma_modified_euler_is_eq96():
    """Remark 4.3, eq 96: sigma-modified Euler = eq 76 with Omega_1 = 1/(1+sigma gamma dt)."""
    dt, gamma, sigma = 0.01, 5.0, 0.3
    c = 1.0 + sigma * gamma * dt
    betas, epbs = _random_frames()
    mr = GradientWeights(4, 3, gamma, dt, sigma=sigma)
    df = DerivativeFreeWeights(4, 3, 1.0 / c, gamma * dt / c, dt, dt)
    err = max(np.max(np.abs(mr.update(b, e) - df.update(b, e))) for b, e in zip(betas, epbs,
                                                                                   strict=True))
    assert err < 1e-12, err


@pytest.mark.parametrize("omega", [1.0, 1.5, -1.0, np.diag([0.5, 1.0, 0.2, 0.1])])
def test_eq77_violations_are_refused_with_one_line(omega):
    with pytest.raises(GainConditionError, match="eq 77") as exc:
        DerivativeFreeWeights(4, 2, omega, 1.0, 0.01, 0.005)
    assert "\n" not in str(exc.value)


def test_other_bad_gains_are_refused():
    with pytest.raises(GainConditionError, match="Gamma_kappa2"):
        DerivativeFreeWeights(4, 2, 0.1, [1.0, -1.0], 0.01, 0.005)
    with pytest.raises(GainConditionError, match="whole number"):
        DerivativeFreeWeights(4, 2, 0.1, 1.0, 0.0123, 0.005)
    with pytest.raises(GainConditionError, match="Xi"):
        DerivativeFreeGain(3, 3, 1.2, 0.05, 0.5, 0.005, "Xi_21")
    with pytest.raises(GainConditionError, match="k_grad"):
        GradientWeights(4, 2, 1.0, 0.005, k_grad=-1.0)
    assert memory_gain(0.1, 3) == 0.1


def test_implicit_solution_satisfies_the_modified_law_dense_and_diagonal():
    """W + kappa_m S W Gamma = Omega W(t-tau) + (beta e^T P B - kappa_m C) Gamma, exactly."""
    rng = np.random.default_rng(5)
    s, m = 5, 3
    gam = np.array([10.0, 1.0, 50.0])
    diag = DerivativeFreeWeights(s, m, 0.4, gam, 0.01, 0.005, kappa_m=5.0)
    dense = DerivativeFreeWeights(s, m, 0.4, gam, 0.01, 0.005, kappa_m=5.0)
    worst = 0.0
    w_prev: list[np.ndarray] = []
    for _ in range(50):
        beta, epb = rng.normal(size=s), rng.normal(size=m)
        d = rng.uniform(0.0, 0.3, size=s)
        coupling = rng.normal(size=(s, m))
        w_del = w_prev[-1] if len(w_prev) >= 2 else np.zeros((s, m))  # tau = 2 frames
        w = diag.update(beta, epb, d, coupling * diag.coupling_scale()).copy()
        w2 = dense.update(beta, epb, np.diag(d), coupling * dense.coupling_scale())
        resid = w - (0.4 * w_del + (np.outer(beta, epb) - 5.0 * (np.diag(d) @ w + coupling)) * gam)
        w_prev.insert(0, w)
        del w_prev[2:]
        worst = max(worst, np.max(np.abs(resid)), np.max(np.abs(w - w2)))
    assert worst < 1e-9, worst


def test_delay_line_returns_the_value_pushed_d_frames_ago():
    line = DelayLine(delay_frames(0.5, 0.005), (2,))
    assert line.frames == 100
    out = []
    for k in range(250):
        out.append(line.delayed()[0])
        line.push(np.array([k + 1.0, 0.0]))
    assert out[:100] == [0.0] * 100 and out[100] == 1.0 and out[249] == 150.0


def test_first_order_roll_dfmrac_beats_baseline_and_mrac_needs_much_more_gain():
    """Section 4.6.1: square-wave ideal weight (amplitude 1, period 5 s)."""
    res = {}
    for label, kind, kw in [("nominal", "none", {}), ("mrac_1e2", "mrac", {"gamma": 1e2}),
                            ("mrac_1e3", "mrac", {"gamma": 1e3}),
                            ("mrac_1e4", "mrac", {"gamma": 1e4}), ("dfmrac", "dfmrac", {})]:
        t, x, xm, _, w = fo.simulate(kind, **kw)
        res[label] = (fo.rms(x - xm), fo.rms((w - fo.ideal_weight(t))[t > 1.0]))
    print({k: f"rms e {v[0]:.4g}, rms weight error {v[1]:.3g}" for k, v in res.items()})
    df = res["dfmrac"][0]
    assert df < 0.05 * res["nominal"][0]          # seen: 0.0069 vs 0.423
    assert res["mrac_1e2"][0] > 5.0 * df          # seen: 0.090, 13x DF-MRAC
    assert res["mrac_1e3"][0] > 2.0 * df          # seen: 0.028, 4x DF-MRAC
    assert res["mrac_1e4"][0] > df                # seen: 0.0086: even 100x the seed's gain
    assert res["dfmrac"][1] < 0.5 * res["mrac_1e4"][1]  # DF-MRAC follows w(t), MRAC does not


def test_stacked_gains_equal_the_separate_gains_of_eqs_154_155():
    """[K_2e; K_1e] with one delay line (shared tau_e) is the two gains side by side."""
    dt, tau = 0.005, 0.02
    k2 = DerivativeFreeGain(3, 3, 0.1, 0.05, tau, dt, "Xi_21")
    k1 = DerivativeFreeGain(9, 3, 0.3, 0.02, tau, dt, "Xi_11")
    both = DerivativeFreeGain.stacked([(3, 0.1, 0.05, "Xi_21"), (9, 0.3, 0.02, "Xi_11")], 3,
                                      tau, dt)
    rng = np.random.default_rng(3)
    for _ in range(20):
        r, x, e = rng.normal(size=3), rng.normal(size=9), rng.normal(size=3)
        stacked = both.update(np.concatenate([r, x]), e)
        assert np.allclose(stacked, np.vstack([k2.update(r, e), k1.update(x, e)]),
                           rtol=1e-14, atol=0.0)
    with pytest.raises(GainConditionError, match="Xi_11"):
        DerivativeFreeGain.stacked([(3, 0.1, 0.05, "Xi_21"), (9, 1.5, 0.02, "Xi_11")], 3, tau, dt)


def test_dfmrac_with_different_gain_delays_keeps_each_delay(trim_800ft_alpha3, sim):
    """tau_2e != tau_1e: each gain is its own core; K_2e matches a standalone eq 155 core."""
    from controllers.law import make_law
    from harness.flight.design import design_from_trim

    design = design_from_trim(trim_800ft_alpha3, sim)
    law = make_law("dfmrac_alr", design, tau2e_s=0.25)
    ref = DerivativeFreeGain(3, 3, law.params.xi21, law.params.kappa22, 0.25, design.dt_s)
    y = np.zeros(len(design.sensor_fields))
    idx = [design.sensor_fields.index(f) for f in ("u", "v", "w", "p", "q", "r")]
    rng = np.random.default_rng(0)
    for _ in range(120):
        y[idx] = design.trim_plant + rng.normal(scale=0.05, size=6)
        cmd = rng.normal(scale=0.1, size=3)
        law.update(0.0, y, cmd)
        e_pbg = law.e_bar @ design.p @ law._b_bar @ law._g        # e^T P B G of the frame
        assert np.allclose(law.k2e, ref.update(cmd, e_pbg), rtol=1e-12, atol=1e-15)
