"""The AirSTAR laws (baseline, DF-MRAC+ALR, DF-MRAC, MRAC): contract, determinism, the exact
solution of eq 153, and refusal of bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from controllers.channel_sets import AIRSTAR_CHANNELS
from controllers.design import PLANT_STATES, Design
from controllers.errors import AllocationError, ControllerInputError, DesignMismatchError
from controllers.law import LAW_NAMES, ControlLaw, make_law
from harness.core.errors import HarnessError
from harness.flight.design import design_from_trim


@pytest.fixture(scope="module")
def design(trim_800ft_alpha3, sim) -> Design:
    """The AirSTAR design from the T2 linearization at 800 ft, alpha 3 deg."""
    return design_from_trim(trim_800ft_alpha3, sim)


def _inputs(design: Design, frames: int = 600, seed: int = 1):
    rng = np.random.default_rng(seed)
    ys = np.zeros((frames, len(design.sensor_fields)))
    idx = [design.sensor_fields.index(f) for f in PLANT_STATES]
    walk = np.cumsum(rng.normal(scale=0.02, size=(frames, 6)), axis=0)
    ys[:, idx] = design.trim_plant + walk * np.array([5.0, 2.0, 2.0, 1.0, 1.0, 1.0])
    ys[:, 0] = np.arange(frames) * design.dt_s
    cmds = np.zeros((frames, 3))
    cmds[100:200, 0], cmds[300:400, 1] = 0.2, -0.1
    return ys, cmds


def _fly(law: ControlLaw, ys, cmds) -> np.ndarray:
    return np.array([law.update(y[0], y, c) for y, c in zip(ys, cmds, strict=True)])


@pytest.mark.parametrize("name", LAW_NAMES + ("adaptive",))
def test_every_law_is_deterministic_and_restarts_identically(design, name):
    ys, cmds = _inputs(design)
    law = make_law(name, design)
    assert isinstance(law, ControlLaw)
    first = _fly(law, ys, cmds)
    law.reset()
    again = _fly(law, ys, cmds)
    fresh = _fly(make_law(name, design), ys, cmds)
    assert first.shape == (len(ys), len(design.channels)) and np.all(np.isfinite(first))
    assert np.array_equal(first, again) and np.array_equal(first, fresh)
    if name != "baseline":  # the adaptive element did act
        base = _fly(make_law("baseline", design), ys, cmds)
        assert np.max(np.abs(first - base)) > 1e-4


def test_at_trim_every_law_commands_the_trim_deflections(design):
    y = np.zeros(len(design.sensor_fields))
    y[[design.sensor_fields.index(f) for f in PLANT_STATES]] = design.trim_plant
    for name in LAW_NAMES:
        out = make_law(name, design).update(0.0, y, np.zeros(3))
        assert np.allclose(out, design.trim_channels, atol=1e-12), name


def test_eq153_is_solved_exactly_every_frame(design):
    """W(t) = Omega_1 W(t-tau) + [beta e^T P B - kappa_m(beta_x beta_x^T W + beta_x K1e G^T)] Gamma
    holds to 1e-9 (relative to the size of the terms) on every frame of a run."""
    ys, cmds = _inputs(design, frames=500)
    law = make_law("dfmrac_alr", design)
    p = law.params
    _, b_bar, g_bar = design.adaptive_frame()
    pb = design.p @ b_bar
    gam = design.gamma_kappa2()
    frames = law.weights.frames
    history = []
    worst = 0.0
    for y, c in zip(ys, cmds, strict=True):
        law.update(y[0], y, c)
        w = law.weights.weights.copy()
        x_bar, e_bar = law.x_bar, law.e_bar
        beta = law.basis.evaluate(x_bar).copy()
        bx = law.basis.jacobian(x_bar)
        w_del = history[-frames] if len(history) >= frames else np.zeros_like(w)
        k1e = law.k1e
        bracket = np.outer(beta, e_bar @ pb) - p.kappa_m * (bx @ bx.T @ w + bx @ k1e @ g_bar.T)
        rhs = p.omega1 * w_del + bracket @ np.diag(gam)
        scale = max(1.0, np.max(np.abs(rhs)))
        worst = max(worst, np.max(np.abs(w - rhs)) / scale)
        history.append(w)
    print(f"max relative residual of eq 153 over {len(ys)} frames: {worst:.3g}; "
          f"max |W| = {np.max(np.abs(history)):.3g}")
    assert worst < 1e-9
    assert np.max(np.abs(history)) > 1e-3


def test_design_round_trips_through_json_bit_for_bit(design):
    text = design.to_json()
    back = Design.from_json(text)
    for name in ("k1", "allocation", "a_m", "b_m", "p", "mixing", "trim_channels"):
        assert np.array_equal(getattr(back, name), getattr(design, name)), name
    ys, cmds = _inputs(design, frames=200)
    assert np.array_equal(_fly(make_law("dfmrac_alr", back), ys, cmds),
                          _fly(make_law("dfmrac_alr", design), ys, cmds))


def test_a_design_for_another_aircraft_is_refused(design):
    data = json.loads(design.to_json())
    data["aircraft"] = "f16"
    with pytest.raises(DesignMismatchError, match="'f16', not 'gtm_t2'") as exc:
        Design.from_dict(data)
    assert "\n" not in str(exc.value)
    with pytest.raises(DesignMismatchError, match="schema"):
        Design.from_dict({"hello": 1})


def test_singular_or_non_redundant_allocation_is_refused(trim_800ft_alpha3, sim):
    with pytest.raises(HarnessError, match="control allocation is singular") as exc:
        design_from_trim(trim_800ft_alpha3, sim,
                         ganging={c: (0.0, 1.0, 0.0) for c in AIRSTAR_CHANNELS})
    assert "\n" not in str(exc.value)
    with pytest.raises(HarnessError, match="losing channel 'elevator' leaves fewer than 3"):
        design_from_trim(
            trim_800ft_alpha3, sim,
            channels={"elevator": ("elevator_lo", "elevator_li", "elevator_ri", "elevator_ro"),
                      "ailerons": ("aileron_l", "aileron_r"), "rudder": ("rudder_u", "rudder_l")},
            ganging={"elevator": (0.0, 1.0, 0.0), "ailerons": (1.0, 0.0, 0.0),
                     "rudder": (0.0, 0.0, 1.0)})  # 3 channels: no redundancy at all
    with pytest.raises(AllocationError):  # the same refusal, from controllers directly
        from controllers.design import control_allocation

        control_allocation(np.ones((3, 6)), np.ones((6, 3)))


def test_gains_outside_the_seeds_conditions_are_refused(design):
    with pytest.raises(ControllerInputError, match="eq 77"):
        make_law("dfmrac_alr", design, omega1=1.0)
    with pytest.raises(ControllerInputError, match="Xi_11"):
        make_law("dfmrac_alr", design, xi11=-1.5)
    with pytest.raises(ControllerInputError, match="unknown control law 'pid'.*baseline"):
        make_law("pid", design)
    with pytest.raises(ControllerInputError, match="bad parameters"):
        make_law("mrac", design, omega1=0.2)


def test_alr_damps_the_state_dependent_weights_but_not_the_bias_row(design):
    """Eq 153's ALR term kappa_m beta_x beta_x^T W acts on the sigmoid rows of W (beta_x has
    no row for the constant element), so it shrinks those and leaves the bias row alone
    (same open-loop inputs to both laws)."""
    ys, cmds = _inputs(design, frames=300)
    alr, plain = make_law("dfmrac_alr", design), make_law("dfmrac", design)
    _fly(alr, ys, cmds)
    _fly(plain, ys, cmds)
    w_alr, w_plain = alr.weights.weights, plain.weights.weights
    ratio = np.linalg.norm(w_alr[1:]) / np.linalg.norm(w_plain[1:])
    print(f"|W sigmoid rows| with ALR / without = {ratio:.3f}; bias rows "
          f"{np.linalg.norm(w_alr[0]):.4g} vs {np.linalg.norm(w_plain[0]):.4g}")
    assert ratio < 0.9                                  # seen: 0.82
    assert np.allclose(w_alr[0], w_plain[0], rtol=1e-12, atol=0.0)
