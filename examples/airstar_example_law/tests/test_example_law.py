"""The template law's own tests: the contract, and equality with the harness's baseline."""

from __future__ import annotations

import numpy as np
import pytest
from airstar_example_law import make_law


@pytest.fixture(scope="module")
def design():
    from harness.aircraft.sim import T2Sim
    from harness.aircraft.trim import trim
    from harness.flight.design import design_from_trim

    sim = T2Sim()
    return design_from_trim(trim(800.0, alpha_deg=3.0, sim=sim), sim)


def _frames(design, n=400, seed=1):
    rng = np.random.default_rng(seed)
    y0 = np.zeros(len(design.sensor_fields))
    for f, v in zip(("u", "v", "w", "p", "q", "r"), design.trim_plant, strict=True):
        y0[design.sensor_fields.index(f)] = v
    ys = y0 + 0.02 * rng.standard_normal((n, len(y0)))
    cmds = 0.1 * rng.standard_normal((n, 3))
    return ys, cmds


def _fly(law, ys, cmds, dt):
    frames = enumerate(zip(ys, cmds, strict=True))
    return np.array([law.update(k * dt, y, c) for k, (y, c) in frames])


def test_output_is_one_finite_deflection_per_channel(design):
    ys, cmds = _frames(design, 10)
    out = _fly(make_law(design), ys, cmds, design.dt_s)
    assert out.shape == (10, len(design.channels)) and np.isfinite(out).all()


def test_reset_restarts_exactly(design):
    ys, cmds = _frames(design)
    law = make_law(design, roll_damping=0.2)
    first = _fly(law, ys, cmds, design.dt_s)
    law.reset()
    assert np.array_equal(_fly(law, ys, cmds, design.dt_s), first)


def test_without_the_damper_it_is_the_harness_baseline(design):
    from controllers.law import make_law as shipped

    ys, cmds = _frames(design)
    ours = _fly(make_law(design), ys, cmds, design.dt_s)
    theirs = _fly(shipped("baseline", design), ys, cmds, design.dt_s)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12)


def test_the_damper_opposes_roll_rate_error(design):
    ys, cmds = _frames(design, 1)
    cmds[:] = 0.0
    i = design.sensor_fields.index("p")
    ys[0, i] = design.trim_plant[3] + 0.1  # rolling right, no command
    base = _fly(make_law(design), ys, cmds, design.dt_s)[0]
    damped = _fly(make_law(design, roll_damping=0.5), ys, cmds, design.dt_s)[0]
    g_roll = np.asarray(design.allocation)[:, 0]
    np.testing.assert_allclose(damped - base, g_roll * 0.5 * (-0.1), atol=1e-15)


def test_bad_damping_is_refused(design):
    with pytest.raises(ValueError, match="roll_damping"):
        make_law(design, roll_damping=float("nan"))
