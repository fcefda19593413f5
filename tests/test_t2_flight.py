"""The T2 flies like NASA's GTM_DesignSim: trim, modes, doublet, fault increments, damage."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.aircraft.linearize import cm_alpha, linearize, modes
from harness.aircraft.sim import DAMAGE_CASES, FT, T2Sim
from harness.aircraft.trim import ELEVATOR, trim


def _mode(ms, name):
    return next(m for m in ms if m.name == name)


def test_trim_800ft_alpha3_matches_nasa(trim_800ft_alpha3) -> None:
    tp = trim_800ft_alpha3
    assert tp.airspeed_ft_s == pytest.approx(165.0, rel=0.03)
    assert abs(abs(tp.elevator_deg) - 2.0) <= 0.5
    assert tp.residual < 1e-8


@pytest.mark.parametrize(("alpha", "freq", "zeta"), [(2.0, 1.58, 0.44), (4.0, 1.23, 0.42)])
def test_short_period_matches_nasa(sim: T2Sim, alpha, freq, zeta) -> None:
    sp = _mode(modes(linearize(trim(800.0, alpha_deg=alpha, sim=sim), sim=sim)), "short period")
    assert sp.freq_hz == pytest.approx(freq, rel=0.05)
    assert sp.damping == pytest.approx(zeta, rel=0.05)


def test_phugoid_at_alpha4_matches_nasa(sim: T2Sim) -> None:
    ph = _mode(modes(linearize(trim(800.0, alpha_deg=4.0, sim=sim), sim=sim)), "phugoid")
    assert ph.freq_hz == pytest.approx(0.042, rel=0.15)


def test_lateral_directional_modes_are_plausible(sim: T2Sim, trim_800ft_alpha3) -> None:
    ms = modes(linearize(trim_800ft_alpha3, sim=sim))
    roll, dr, spiral = _mode(ms, "roll"), _mode(ms, "dutch roll"), _mode(ms, "spiral")
    assert 0.0 < roll.time_constant_s < 0.5  # fast, stable roll subsidence
    assert 0.5 < dr.freq_hz < 2.0 and 0.0 < dr.damping < 0.3  # lightly damped, near 1 Hz
    assert abs(spiral.time_constant_s) > 5.0  # slow spiral
    assert abs(spiral.eigenvalue.real) < abs(roll.eigenvalue.real) / 20


def test_elevator_doublet_pitch_rate_peaks(sim: T2Sim, trim_800ft_alpha3) -> None:
    """1 deg, 0.5 s doublet (trailing edge down first) from the alpha 3 deg trim."""
    tp = trim_800ft_alpha3
    sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    q = []
    for k in range(int(6.0 / sim.dt)):
        t = k * sim.dt
        s = tp.surfaces_rad.copy()
        s[list(ELEVATOR)] += math.radians(1.0) * ((1.0 <= t < 1.5) - (1.5 <= t < 2.0))
        q.append(sim.step(s, tp.throttle).q)
    q = np.degrees(q)
    assert np.abs(q[: int(1.0 / sim.dt) - 1]).max() < 1e-3  # the trim holds before the input
    assert q.min() == pytest.approx(-6.0, rel=0.15)
    assert q.max() == pytest.approx(10.0, rel=0.15)


def test_dcm_alpha_halves_pitch_stiffness(sim: T2Sim, trim_800ft_alpha3) -> None:
    tp = trim_800ft_alpha3
    nominal = linearize(tp, sim=sim)
    cma = cm_alpha(tp, sim=sim)
    assert cma < 0.0  # statically stable
    sim.set_aero_increments(dCm_alpha=-0.5 * cma, alpha_ref=math.radians(tp.alpha_deg))
    try:
        faulted = linearize(tp, sim=sim)
    finally:
        sim.set_aero_increments()
    iq, iw = nominal.states.index("q"), nominal.states.index("w")
    ratio = faulted.A[iq, iw] / nominal.A[iq, iw]
    assert ratio == pytest.approx(0.5, rel=0.05), f"M_alpha ratio {ratio:.4f}"


def test_dcl_p_changes_roll_damping_by_the_expected_amount(sim: T2Sim, trim_800ft_alpha3) -> None:
    tp = trim_800ft_alpha3
    nominal = linearize(tp, sim=sim)
    sim.set_aero_increments(dCl_p=0.2)
    try:
        faulted = linearize(tp, sim=sim)
    finally:
        sim.set_aero_increments()
    ip = nominal.states.index("p")
    dLp = faulted.A[ip, ip] - nominal.A[ip, ip]
    V = tp.airspeed_ft_s
    rho = sim["atmosphere/rho-slugs_ft3"]
    qbar, S, b = 0.5 * rho * V**2, 5.9018, 6.8488
    ixx, izz, ixz = 1.221, 5.587, 0.274
    ixx_eff = ixx - ixz**2 / izz  # pdot = (Izz L + Ixz N) / (Ixx Izz - Ixz^2)
    expected = qbar * S * b * (b / (2 * V)) * 0.2 / ixx_eff
    assert dLp == pytest.approx(expected, rel=0.05), f"dL_p {dLp:.4f}, expected {expected:.4f}"


@pytest.mark.parametrize("case", range(1, len(DAMAGE_CASES) + 1))
def test_every_damage_case_trims(sim: T2Sim, case: int) -> None:
    tp = trim(10000.0, alpha_deg=2.0, damage=case, sim=sim)
    sim.set_damage(0)
    assert tp.residual < 1e-8
    assert 150.0 < tp.airspeed_ft_s < 300.0


def test_sensor_frame_is_si(sim: T2Sim, trim_800ft_alpha3) -> None:
    tp = trim_800ft_alpha3
    f = sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    assert f.V == pytest.approx(tp.airspeed_ft_s * FT)
    assert f.h == pytest.approx(800.0 * FT)
    assert f.alpha == pytest.approx(math.radians(3.0))
    assert f.az == pytest.approx(-9.80665 * math.cos(f.theta), rel=0.01)  # 1 g, level
    assert len(f.as_array()) == 17


def test_effectiveness_and_stuck_surfaces(sim: T2Sim, trim_800ft_alpha3) -> None:
    """Zero effectiveness removes a segment's moment; a stuck segment ignores its command."""
    tp = trim_800ft_alpha3
    lm = linearize(tp, sim=sim)
    iq, j = lm.states.index("q"), lm.inputs.index("elevator_lo")
    sim.set_effectiveness("elevator_lo", 0.0)
    try:
        dead = linearize(tp, sim=sim)
    finally:
        sim.set_effectiveness("elevator_lo", 1.0)
    assert lm.B[iq, j] < 0.0 and abs(dead.B[iq, j]) < 1e-9 * abs(lm.B[iq, j])
    sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    sim.set_stuck("aileron_r", True, math.radians(5.0))
    try:
        cmd = tp.surfaces_rad.copy()
        cmd[5] = math.radians(-10.0)
        for _ in range(40):
            sim.step(cmd, tp.throttle)
        assert math.degrees(sim.surface_positions()[5]) == pytest.approx(5.0)
        assert sim.surface_positions()[4] == pytest.approx(tp.surfaces[4])  # the other follows
    finally:
        sim.set_stuck("aileron_r", False)


def test_actuator_delay_rate_limit_and_position_limit(sim: T2Sim, trim_800ft_alpha3) -> None:
    """10 ms delay (2 frames), 300 deg/s rate limit, NASA's -30..20 deg elevator limits."""
    tp = trim_800ft_alpha3
    sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    cmd = tp.surfaces_rad.copy()
    cmd[0] = math.radians(40.0)  # beyond the +20 deg limit
    pos = []
    for _ in range(60):
        sim.step(cmd, tp.throttle)
        pos.append(math.degrees(sim.surface_positions()[0]))
    trim_deg = tp.elevator_deg
    assert pos[0] == pytest.approx(trim_deg) and pos[1] == pytest.approx(trim_deg)  # 10 ms
    assert pos[2] == pytest.approx(trim_deg + 300.0 * sim.dt)  # moves on the third frame
    rates = np.diff(pos) / sim.dt
    assert rates.max() == pytest.approx(300.0, rel=1e-6)  # rate limited
    assert max(pos) == pytest.approx(20.0)  # position limited
