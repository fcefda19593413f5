"""Loop margins against loops whose margins are known in closed form."""

from __future__ import annotations

import control
import numpy as np
import pytest

from controllers.margins import (
    DEFAULT_FREQUENCIES,
    common_delay_margin,
    disk_margin,
    disk_margin_of,
    loop_margins,
    margins_from_response,
    refined_structured_alpha,
)

W = DEFAULT_FREQUENCIES


def test_integrator_loop():
    m = margins_from_response("1/s", W, 1.0 / (1j * W))
    assert m.gain_margin_db is None and abs(m.phase_margin_deg - 90.0) < 1e-6
    assert abs(m.crossover_rad_s - 1.0) < 1e-6 and abs(m.delay_margin_s - np.pi / 2) < 1e-6
    disk = disk_margin_of(lambda w: (1.0 / (1j * w))[:, None, None])
    assert disk.gain_margin_db is None and abs(disk.phase_margin_deg - 90.0) < 1e-6
    assert abs(common_delay_margin((1.0 / (1j * W))[:, None, None], W) - np.pi / 2) < 1e-6


def test_third_order_loop_gain_margin():
    """L = 4 / (s (s+1) (0.1 s+1)): phase crossover at sqrt(10) rad/s, |L| = 4/(sqrt(10)
    sqrt(11) sqrt(1.1)) there."""
    s = 1j * W
    m = margins_from_response("L", W, 4.0 / (s * (s + 1.0) * (0.1 * s + 1.0)))
    expected = -20.0 * np.log10(4.0 / (np.sqrt(10.0) * np.sqrt(11.0) * np.sqrt(1.1)))
    assert abs(m.gain_margin_up_db - expected) < 1e-3, (m, expected)
    assert 17.0 < m.phase_margin_deg < 18.5


def test_state_space_loop_matches_transfer_function():
    """x' = -x + u, u = -k x: L = k/(s+1); for k = 2, |L| = 1 at sqrt(3), PM = 180 - 60 deg."""
    m = loop_margins(np.array([[-1.0]]), np.array([[1.0]]), np.array([[2.0]]), ["x"])[0]
    assert abs(m.crossover_rad_s - np.sqrt(3.0)) < 1e-4
    assert abs(m.phase_margin_deg - 120.0) < 1e-3
    assert abs(m.delay_margin_s - np.radians(120.0) / np.sqrt(3.0)) < 1e-4


def _ss_margins(sys):
    """python-control's single-loop margins: (GM dB or None, PM deg or None, wc)."""
    gm, pm, _, _, wpc, _ = control.stability_margins(sys)
    return (None if not np.isfinite(gm) else 20.0 * np.log10(gm),
            None if not np.isfinite(pm) else pm, wpc)


@pytest.mark.parametrize("gain", [0.5, 4.0, 10.0])
def test_single_loop_margins_equal_python_control(gain):
    """L = k / (s (s+1) (0.1 s+1)) as a state-space loop u = -F x, against
    control.stability_margins and control.disk_margins (k = 10: 0.8 dB from instability,
    a sharp minimum of the disk margin between coarse frequencies)."""
    tf = control.tf([gain], [0.1, 1.1, 1.0, 0.0])
    sys = control.ss(tf)
    a, b, c = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)
    m = loop_margins(a, b, c, ["L"])[0]
    gm_db, pm, _ = _ss_margins(sys)
    assert m.gain_margin_db == pytest.approx(abs(gm_db), abs=1e-3)
    assert m.phase_margin_deg == pytest.approx(abs(pm), abs=1e-2)
    disk = disk_margin(a, b, c)
    dm, dgm, dpm = control.disk_margins(sys, np.unique(
        refined_structured_alpha(lambda w: c[None] @ np.linalg.solve(
            (1j * w)[:, None, None] * np.eye(3)[None] - a[None],
            np.broadcast_to(b.astype(complex), (len(w), 3, 1))))[0]))
    assert disk.alpha == pytest.approx(dm, rel=1e-9)
    assert disk.phase_margin_deg == pytest.approx(dpm, rel=1e-9)
    assert (disk.gain_margin_db is None) == (not np.isfinite(dgm))
    if disk.gain_margin_db is not None:
        assert disk.gain_margin_db == pytest.approx(dgm, rel=1e-9)
    # one input: the structured and the unstructured margins are the same number
    assert disk.unstructured_alpha == pytest.approx(disk.alpha, rel=1e-3)


def test_structured_margin_of_coupled_inputs_exceeds_the_unstructured_bound():
    """python-control's MIMO docstring example (P = spinning body, here lightly damped so
    that its poles are off the frequency grid; K = [[1,-2],[0,1]]): independent input
    perturbations are tolerated beyond the full-block (sigma_max) bound."""
    p = control.ss([[-0.1, 10], [-10, -0.1]], np.eye(2), [[1, 10], [-10, 1]], 0)
    k = control.ss([], [], [], [[1, -2], [0, 1]])
    sys = p * k
    a, b, c, d = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))
    assert not d.any()
    disk = disk_margin(a, b, c)
    ws, _ = refined_structured_alpha(lambda w: c[None] @ np.linalg.solve(
        (1j * w)[:, None, None] * np.eye(2)[None] - a[None],
        np.broadcast_to(b.astype(complex), (len(w), 2, 2))))
    dm, dgm, dpm = control.disk_margins(sys, np.unique(ws))
    assert disk.alpha == pytest.approx(dm, rel=1e-9) and disk.phase_margin_deg == \
        pytest.approx(dpm, rel=1e-9)
    assert disk.unstructured_alpha < disk.alpha
