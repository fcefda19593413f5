"""Frequency-domain equation error on a known pitch/roll model flown by python-control."""

from __future__ import annotations

from functools import cache

import control
import numpy as np
import pytest

from controllers.identification import IdentificationInputError
from controllers.identification.equation_error import estimate_rows
from controllers.identification.oms import design_oms
from tests.identification_systems import analysed, simulate

# short period (alpha, q) and roll (p): per-second dimensional derivatives
Z_A, Z_DE, M_A, M_Q, M_DE, L_P, L_DA = -1.2, -0.1, -8.0, -2.5, -12.0, -6.0, 20.0
A = np.array([[Z_A, 1.0, 0.0], [M_A, M_Q, 0.0], [0.0, 0.0, L_P]])
B = np.array([[Z_DE, 0.0], [M_DE, 0.0], [0.0, L_DA]])
STATES, INPUTS = ("alpha", "q", "p"), ("de", "da")
ROWS = {"alpha": ("alpha", "q", "de"), "q": ("alpha", "q", "de"), "p": ("p", "da")}
TRUTH = {"alpha": (Z_A, 1.0, Z_DE), "q": (M_A, M_Q, M_DE), "p": (L_P, L_DA)}
DT = 0.01


@cache
def flight():
    """States and their derivatives (outputs C = [I; A], D = [0; B]) under a 2-channel OMS."""
    design = design_oms(10.0, DT, [0.02, 0.02], band_hz=(0.2, 3.0), windows=3)
    system = control.ss(A, B, np.vstack((np.eye(3), A)), np.vstack((np.zeros((3, 2)), B)))
    return design, simulate(system, design)


def estimate(y=None, measured=True, hold="foh", rows=ROWS):
    design, clean = flight()
    y = clean if y is None else y
    return estimate_rows(analysed(y[:, :3], design), analysed(design.signals, design), DT,
                         design.window_frames, np.concatenate(design.harmonics), rows, STATES,
                         INPUTS, derivatives=analysed(y[:, 3:], design) if measured else None,
                         input_hold=hold)


def max_relative_error(est):
    return max(np.max(np.abs(est[k].estimates / np.array(TRUTH[k]) - 1)) for k in ROWS)


def test_exact_without_noise_from_measured_derivatives():
    est = estimate()
    assert max_relative_error(est) < 1e-10
    assert est["q"].names == ("alpha", "q", "de") and est["q"].fit > 1 - 1e-12
    assert np.all(est["p"].standard_errors < 1e-10)


def test_j_omega_derivative_with_the_input_hold():
    """dx/dt from j w X: the inputs' first-order hold (forced_response's) must be modelled;
    without it the (w dt)^2 sampling bias is a few 0.1 % at w dt <= 0.19."""
    assert max_relative_error(estimate(measured=False, hold="foh")) < 1e-4
    assert max_relative_error(estimate(measured=False, hold="none")) > 5e-4
    assert max_relative_error(estimate(measured=False, hold="zoh")) > 5e-4


@pytest.mark.parametrize("measured", [True, False])
def test_noisy_estimates_within_their_standard_errors(measured):
    """Seeded measurement noise on states and derivatives: each estimate within 2 standard
    errors in about 95 % of the records, and the standardized errors spread about 1."""
    design, clean = flight()
    z = []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        noise = np.hstack((5e-4 * rng.standard_normal((clean.shape[0], 3)),
                           5e-3 * rng.standard_normal((clean.shape[0], 3))))
        est = estimate(clean + noise, measured=measured)
        z.append(np.concatenate([(est[k].estimates - TRUTH[k]) / est[k].standard_errors
                                 for k in ROWS]))
    z = np.array(z)
    assert 0.88 <= np.mean(np.abs(z) < 2.0) <= 1.0, np.mean(np.abs(z) < 2.0)
    assert 0.7 < np.sqrt(np.mean(z ** 2)) < 1.3
    assert np.all(np.abs(z[0]) < 3.0)                      # the first record alone


@pytest.mark.parametrize("rows, kwargs, words", [
    ({"r": ("p",)}, {}, "not one of the states"),
    ({"q": ("alpha", "alpha")}, {}, "distinct"),
    ({"q": ("alpha", "beta")}, {}, "distinct"),
    ({"q": ("alpha",)}, {"hold": "spline"}, "input hold"),
])
def test_hostile_rows_rejected_in_one_line(rows, kwargs, words):
    with pytest.raises(IdentificationInputError) as err:
        estimate(rows=rows, measured=False, **kwargs)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_collinear_regressors_and_short_records_rejected():
    design, y = flight()
    states = analysed(y[:, :3], design)
    states = np.column_stack((states[:, 0], 2.0 * states[:, 0], states[:, 2]))
    with pytest.raises(IdentificationInputError, match="collinear"):
        estimate_rows(states, analysed(design.signals, design), DT, design.window_frames,
                      np.concatenate(design.harmonics), {"q": ("alpha", "q")}, STATES, INPUTS)
    with pytest.raises(IdentificationInputError, match="shorter than one"):
        estimate_rows(states[:50], design.signals[:50], DT, design.window_frames,
                      np.concatenate(design.harmonics), ROWS, STATES, INPUTS)


def test_instruments_equal_to_the_regressors_give_least_squares():
    """W = X: the instrumental-variable normal equations are least squares' (plumbing of
    `estimate_rows(..., instruments=)`), and a regressor without instrument is one line."""
    from controllers.identification.frequency_response import fourier_at

    design, clean = flight()
    x, u = analysed(clean[:, :3], design), analysed(design.signals, design)
    ks = np.sort(np.concatenate(design.harmonics))
    bins = ks * (x.shape[0] // design.window_frames)
    columns = dict(zip(STATES + INPUTS, fourier_at(np.hstack((x, u)), DT, bins, x.shape[0]).T,
                       strict=True))
    got = estimate_rows(x, u, DT, design.window_frames, ks, ROWS, STATES, INPUTS,
                        derivatives=analysed(clean[:, 3:], design), instruments=columns)
    ols = estimate()
    for k in ROWS:
        assert np.allclose(got[k].estimates, ols[k].estimates, rtol=1e-12, atol=0)
    with pytest.raises(IdentificationInputError, match="no instrument for") as info:
        estimate_rows(x, u, DT, design.window_frames, ks, ROWS, STATES, INPUTS,
                      derivatives=analysed(clean[:, 3:], design),
                      instruments={k: v for k, v in columns.items() if k != "de"})
    assert "\n" not in str(info.value)


def test_instrumental_variables_undo_the_errors_in_variables_bias():
    """z = theta . X_air with the regressors measured as X_air + nu (a gust the measurement sees
    and the aero model does not): least squares is biased toward zero by many standard
    errors; instruments that share the excitation and not nu are not."""
    from controllers.identification.equation_error import instrumental_row, least_squares_row

    rng = np.random.default_rng(35)
    k, theta = 4000, np.array([-0.36, 0.08])
    def complex_noise(*shape):
        return rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
    excitation = complex_noise(k, 2)                            # the OMS's part at each line
    x_air = excitation @ np.array([[1.0, 0.3], [0.2, 1.0]]) + 0.3 * complex_noise(k, 2)
    z = x_air @ theta
    w = np.arange(1, k + 1, dtype=float)
    exact = instrumental_row(z, x_air, excitation, ("p_hat", "delta_a"), "l", w)
    assert np.allclose(exact.estimates, theta, rtol=1e-12, atol=0)
    x_measured = x_air + 0.8 * complex_noise(k, 2)              # errors in the regressors
    ols = least_squares_row(z, x_measured, ("p_hat", "delta_a"), "l", w)
    iv = instrumental_row(z, x_measured, excitation, ("p_hat", "delta_a"), "l", w)
    assert np.all(np.abs(ols.estimates - theta) > 10 * ols.standard_errors)
    assert np.all(np.abs(iv.estimates - theta) < 3 * iv.standard_errors)
    with pytest.raises(IdentificationInputError, match="non-finite instruments"):
        instrumental_row(z, x_measured, np.full((k, 2), np.nan), ("a", "b"), "l", w)
    with pytest.raises(IdentificationInputError, match="do not determine"):
        instrumental_row(z, x_measured, np.column_stack([excitation[:, 0]] * 2), ("a", "b"),
                         "l", w)
