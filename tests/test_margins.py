"""Loop margins against loops whose margins are known in closed form."""

from __future__ import annotations

import numpy as np

from controllers.margins import (
    DEFAULT_FREQUENCIES,
    common_delay_margin,
    disk_margin_from_loop_gain,
    loop_margins,
    margins_from_response,
)

W = DEFAULT_FREQUENCIES


def test_integrator_loop():
    m = margins_from_response("1/s", W, 1.0 / (1j * W))
    assert m.gain_margin_db is None and abs(m.phase_margin_deg - 90.0) < 1e-6
    assert abs(m.crossover_rad_s - 1.0) < 1e-6 and abs(m.delay_margin_s - np.pi / 2) < 1e-6
    disk = disk_margin_from_loop_gain((1.0 / (1j * W))[:, None, None], W)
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
