"""The AirSTAR design on the T2 linearization: baseline tracking and margins, and the adaptive
laws under a sudden matched change of M_alpha and L_p (closed loops simulated in numpy)."""

from __future__ import annotations

import numpy as np
import pytest
import linear_loop as ll
import synthetic_t2

from controllers.design import Design
from controllers.law import make_law

DEG = np.pi / 180.0


@pytest.fixture(scope="module")
def t2() -> Design:
    return synthetic_t2.design()


def test_reference_model_has_unit_dc_gain_from_rate_commands(t2):
    dc = -np.linalg.solve(t2.a_m, t2.b_m)[3:6, :]
    print("DC gain [p q r] / [p_cmd q_cmd r_cmd]:\n", dc)
    assert np.max(np.abs(dc - np.eye(3))) < 1e-9
    assert np.max(t2.reference_poles.real) < 0.0


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_baseline_tracks_rate_steps_with_zero_steady_state_error(t2, axis):
    """10 deg/s step in one axis, 60 s at 200 Hz on the linear design plant."""
    n = int(60.0 / t2.dt_s)
    cmd = np.zeros((n, 3))
    cmd[:, axis] = 10.0 * DEG
    res = ll.run(t2, make_law("baseline", t2), cmd)
    rates = res["x"][:, 3:6]
    err = rates[-1] - cmd[-1]
    t = res["t"]
    reach = t[np.argmax(np.abs(rates[:, axis]) > 0.9 * 10.0 * DEG)]
    print(f"axis {'pqr'[axis]}: final error {np.degrees(err)} deg/s, 90% at {reach:.2f} s, "
          f"peak {np.degrees(rates[:, axis].max()):.2f} deg/s")
    assert np.max(np.abs(err)) < 1e-3 * 10.0 * DEG
    # and it follows the reference model it defines (Assumption 2.2) to sampling accuracy
    assert np.max(np.abs(rates - res["x_ref"][:, 3:6])) < 2e-3 * 10.0 * DEG


def test_baseline_loops_at_the_plant_input_meet_6_db_and_45_deg(t2):
    for m in t2.margins + t2.axis_margins:
        print(f"{m.loop:15s} GM {m.gain_margin_db} dB  PM {m.phase_margin_deg} deg  "
              f"wc {m.crossover_rad_s} rad/s  delay margin {m.delay_margin_s} s")
        assert m.gain_margin_db is None or m.gain_margin_db >= 6.0, m
        assert m.phase_margin_deg is None or m.phase_margin_deg >= 45.0, m
    assert any(m.phase_margin_deg is not None for m in t2.axis_margins)
