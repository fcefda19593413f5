"""The model-based margins of `harness identify` (issue 35): the pure delay of an input path
from its excited lines, the T2 model with identified moment derivatives in place of its own
(against JSBSim re-linearized under the card's aero changes) and the margins around it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controllers.identification import IdentificationInputError
from controllers.identification.equation_error import RowEstimate
from controllers.identification.oms import design_oms
from controllers.identification.time_delay import first_order_lag, path_delays

REPO = Path(__file__).resolve().parents[1]


def _delayed(u: np.ndarray, dt: float, delay_s: np.ndarray, lag_hz: float) -> np.ndarray:
    """u (frames, n) through lag and delay, exactly at every line of the periodic record."""
    w = 2.0 * np.pi * np.fft.rfftfreq(u.shape[0], dt)
    path = first_order_lag(w, lag_hz)[:, None] * np.exp(-1j * w[:, None] * delay_s[None, :])
    return np.fft.irfft(np.fft.rfft(u, axis=0) * path, n=u.shape[0], axis=0)


def test_path_delays_recovers_a_delay_behind_a_known_lag() -> None:
    design = design_oms(10.0, 0.005, [1.0, 0.5, 0.8], band_hz=(0.2, 3.0), windows=3)
    u = design.signals[:design.windows * design.window_frames]
    delay = np.array([0.015, 0.1153, 0.0021])           # not whole frames
    y = _delayed(u, design.dt_s, delay, 5.0)
    got = path_delays(u, y, design.dt_s, design.window_frames, design.harmonics, 5.0)
    assert np.allclose(got, delay, rtol=0, atol=1e-12)
    # the lag left in reads as extra delay: the known part must be taken out
    assert np.all(path_delays(u, y, design.dt_s, design.window_frames, design.harmonics)
                  > delay + 1e-3)


@pytest.mark.parametrize("change, words", [
    (lambda u, y: (u[:, :2], y), "one column per channel"),
    (lambda u, y: (u * np.where(np.arange(u.shape[1]) == 1, 0.0, 1.0), y), "no power"),
    (lambda u, y: (u, np.where(np.arange(y.shape[0])[:, None] == 7, np.nan, y)), "non-finite"),
])
def test_path_delays_refuses_bad_records_in_one_line(change, words) -> None:
    design = design_oms(4.0, 0.01, [1.0, 1.0, 1.0], band_hz=(0.5, 4.0), windows=2)
    u = design.signals[:2 * design.window_frames]
    with pytest.raises(IdentificationInputError, match=words) as info:
        path_delays(*change(u, u.copy()), design.dt_s, design.window_frames, design.harmonics)
    assert "\n" not in str(info.value)


@pytest.fixture(scope="module")
def t2():
    from harness.aircraft.sim import T2Sim
    from harness.aircraft.trim import trim
    from harness.flight.identified_model import model_prior

    sim = T2Sim()
    tp = trim(800, alpha_deg=3.0, sim=sim)
    return sim, tp, model_prior(tp, sim)


def test_the_models_own_derivatives_give_the_prior_back(t2) -> None:
    from harness.flight.identified_model import identified_model

    _, _, prior = t2
    same = identified_model(prior, prior.coefficients)
    assert np.array_equal(same.A, prior.model.A) and np.array_equal(same.B, prior.model.B)
    assert set(prior.coefficients) == {"C_m_alpha", "C_m_q", "C_m_delta_e", "C_l_beta", "C_l_p",
                                       "C_l_r", "C_l_delta_a", "C_l_delta_r"}


@pytest.mark.parametrize("fault", ["cl_p", "cm_alpha"])
def test_moved_derivatives_match_jsbsim_relinearized_under_the_aero_change(t2, fault) -> None:
    """The chain rule of the identified model against JSBSim's own re-linearization with the
    card's aero-method change set (case 4's C_l_p +0.2 and C_m_alpha -50 %)."""
    from harness.aircraft.linearize import cm_alpha
    from harness.flight.faulted_loop import linearized_under
    from harness.flight.faults import FaultState
    from harness.flight.identified_model import identified_model

    sim, tp, prior = t2
    own = prior.coefficients
    if fault == "cl_p":
        state, moved = FaultState(t=0.0, cl_p_increment=0.2), {"C_l_p": own["C_l_p"] + 0.2}
    else:
        state = FaultState(t=0.0, cm_alpha_fraction=-0.5)
        moved = {"C_m_alpha": own["C_m_alpha"] - 0.5 * cm_alpha(tp, sim)}
    ref = linearized_under(tp, sim, state)
    got = identified_model(prior, moved)
    change = ref.A - prior.model.A
    assert np.abs(change).max() > 0.5                    # the fault moves the model
    assert np.abs(got.A - ref.A).max() <= 1e-6 * np.abs(change).max()
    assert np.abs(got.B - ref.B).max() <= 1e-9 * np.abs(ref.B).max()


def _rows_at(values: dict[str, float], se: float = 1e-6) -> dict[str, RowEstimate]:
    """Equation-error rows holding `values` with a small diagonal covariance."""
    from harness.flight.identification import COEFFICIENTS, PITCH_ROW, ROLL_ROW

    rows = {}
    for key, names in (("m", PITCH_ROW), ("l", ROLL_ROW)):
        est = np.array([values[COEFFICIENTS[n]] for n in names])
        cov = np.diag((se * np.abs(est)) ** 2)
        rows[key] = RowEstimate(key, names, est, np.sqrt(np.diag(cov)), cov, 0.0, 1.0,
                                np.array([1.0]))
    return rows


def test_the_model_of_the_faulted_truth_has_the_faulted_linear_margin(t2) -> None:
    """Case 4's aero changes and a 30 ms input latency: the identified model built from the
    true derivatives under them and the latency has the margins of the re-linearized loop."""
    from harness.aircraft.linearize import cm_alpha
    from harness.flight.design import design_from_trim
    from harness.flight.faulted_loop import faulted_plant
    from harness.flight.faults import FaultState
    from harness.flight.identification import linear_prediction
    from harness.flight.identified_model import model_margins

    sim, tp, prior = t2
    design = design_from_trim(tp, sim)
    latency = 0.03
    state = FaultState(t=0.0, cl_p_increment=0.2, cm_alpha_fraction=-0.5,
                       latency_s=np.full(16, latency))
    nominal = cm_alpha(tp, sim)
    truth = dict(prior.coefficients, C_l_p=prior.coefficients["C_l_p"] + 0.2,
                 C_m_alpha=prior.coefficients["C_m_alpha"] - 0.5 * nominal)
    channels = ("roll", "pitch", "yaw")
    w = np.array([1.0, 5.0])
    lin = linear_prediction(design, "baseline", channels, w, faulted_plant(design, tp, sim, state))
    got = model_margins(design, "baseline", channels, w, prior, _rows_at(truth),
                        np.full(3, latency), draws=5)
    assert got.prediction.common_delay_margin_s == pytest.approx(lin.common_delay_margin_s,
                                                                 rel=1e-4)
    assert got.prediction.disk_alpha == pytest.approx(lin.disk_alpha, rel=1e-3)
    assert np.allclose(got.prediction.return_ratio, lin.return_ratio, rtol=1e-5, atol=1e-8)
    assert 0.0 < got.common_delay_margin_std_s < 1e-3   # the tiny covariance: a tiny spread
    assert model_margins(design, "pid", channels, w, prior, _rows_at(truth)) is None


def test_the_truth_under_a_cards_faults_leaves_the_sim_undamaged(t2) -> None:
    """The prior is built after the truth on one sim (`harness identify`): the truth's fault
    state must not stay set on it."""
    from harness.cards.loading import load_card
    from harness.flight.identification_truth import true_derivatives

    sim, tp, prior = t2
    card = load_card(REPO / "test_cards" / "identification" / "oms_case4.yaml")
    faulted = true_derivatives(tp, sim, card, 10.0)
    assert faulted["C_l_p"] == pytest.approx(prior.coefficients["C_l_p"] + 0.2, rel=1e-6)
    after = true_derivatives(tp, sim)   # JSBSim's state history moves the last digits only
    assert after == pytest.approx(prior.coefficients, rel=1e-9)


@pytest.mark.parametrize("moved, words", [
    ({"C_n_r": -0.1}, "no moment derivative 'C_n_r'"),
    ({"C_l_p": float("nan")}, "C_l_p = nan: not finite"),
    ({"C_m_q": float("inf")}, "C_m_q = inf: not finite"),
])
def test_bad_coefficients_are_one_line(t2, moved, words) -> None:
    from harness.flight.identified_model import identified_model

    with pytest.raises(ValueError, match=words) as info:
        identified_model(t2[2], moved)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("latency", [np.array([0.0, np.nan, 0.0]), np.zeros(2)])
def test_bad_latencies_are_one_line(t2, latency) -> None:
    from harness.flight.design import design_from_trim
    from harness.flight.identified_model import model_margins

    sim, tp, prior = t2
    with pytest.raises(ValueError, match="one finite value per excitation channel"):
        model_margins(design_from_trim(tp, sim), "baseline", ("roll", "pitch", "yaw"),
                      np.array([1.0]), prior, _rows_at(prior.coefficients), latency)


def test_the_seed_study_reads_the_loop_and_the_model_of_each_run(tmp_path, capsys) -> None:
    """`python -m harness.research.identification_seeds` (the guide's seed table) on one seed
    and calm air: the numbers `harness identify` gives for the same runs."""
    import json

    from harness.cli import main as harness_main
    from harness.research.identification_seeds import main

    assert main([str(tmp_path), "--seeds", "3501", "--draws", "4", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    seed, calm = data["measured_iv"]["runs"]
    assert (seed["seed"], calm["seed"]) == (3501, None)
    run = tmp_path / "oms-seed-3501" / "baseline"
    assert harness_main(["identify", str(run), "--json", "--no-plots", "--draws", "4"]) == 0
    cdm = json.loads(capsys.readouterr().out)["common_delay_margin_s"]
    assert (seed["loop_s"], seed["model_s"]) == (cdm["identified"], cdm["model"])
    assert data["measured_iv"]["summary"]["model"]["seeds"] == 1
    # the loop depends on neither the rates nor the estimator; the model on both
    ols, air = data["measured_ols"]["runs"][0], data["air_relative_ols"]["runs"][0]
    assert air["loop_s"] == ols["loop_s"] == seed["loop_s"]
    assert len({air["model_s"], ols["model_s"], seed["model_s"]}) == 3
    # (the prior's central differences move in their last digits with JSBSim's state history)
    assert data["rows"]["both"] == pytest.approx([ols["model_s"]], rel=1e-9)
    assert not (tmp_path / "oms-calm" / "dfmrac").exists()   # the baseline alone
