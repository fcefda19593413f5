"""Seeded random streams, T2 sensor errors, Dryden turbulence statistics."""

import math

import numpy as np
import pytest

from harness.aircraft import fast_paths, t2_data
from harness.aircraft.disturbances import (
    SENSOR_FIELDS,
    DrydenTurbulence,
    GustRotation,
    SensorErrors,
    body_to_ned,
    dryden_scales,
    gust_ned_fps,
    gust_properties,
    jsbsim_turbulence_properties,
    random_stream,
)


def test_streams_reproducible_and_independent():
    a = random_stream(5, "turbulence").standard_normal(5)
    assert np.array_equal(a, random_stream(5, "turbulence").standard_normal(5))
    assert not np.array_equal(a, random_stream(5, "sensor_noise").standard_normal(5))
    assert not np.array_equal(a, random_stream(6, "turbulence").standard_normal(5))


def test_sensor_errors_match_nasa_table():
    se = SensorErrors(random_stream(1, "sensor_noise"))
    truth = np.arange(len(SENSOR_FIELDS), dtype=float)
    meas = np.array([se.apply(truth) for _ in range(20000)])
    err = meas - truth
    ip, iu, it = SENSOR_FIELDS.index("p"), SENSOR_FIELDS.index("u"), SENSOR_FIELDS.index("t")
    assert np.std(err[:, ip]) == pytest.approx(np.deg2rad(0.535), rel=0.03)
    assert np.mean(err[:, ip]) == pytest.approx(t2_data.SENSOR_BIAS["p"], abs=4e-4)
    assert np.all(err[:, iu] == 0) and np.all(err[:, it] == 0)
    off = SensorErrors(random_stream(1, "x"), noise_scale=0.0, bias_scale=0.0)
    assert np.array_equal(off.apply(truth), truth)


def test_dryden_variance_matches_mil_spec():
    dt, v, h = 0.01, 50.0, 800 * 0.3048
    turb = DrydenTurbulence(random_stream(3, "turbulence"), dt, v, h, 2.0875, w20_kt=15.0)
    y = np.array([turb.step() for _ in range(150_000)])
    _, sigmas = dryden_scales(h, 15.0)
    assert np.std(y[:, 0]) == pytest.approx(sigmas[0], rel=0.12)
    assert np.std(y[:, 2]) == pytest.approx(sigmas[2], rel=0.12)
    again = DrydenTurbulence(random_stream(3, "turbulence"), dt, v, h, 2.0875, w20_kt=15.0)
    assert np.array_equal(np.array([again.step() for _ in range(100)]), y[:100])


def test_dryden_sequence_and_sensor_noise_are_the_frames_draws_at_once():
    """A flight plan draws the gusts and the sensor noise of every frame up front: bit for
    bit what stepping frame by frame gives."""
    dt, v, h = 0.005, 50.0, 244.0
    a = DrydenTurbulence(random_stream(3, "turbulence"), dt, v, h, 2.0875, w20_kt=30.0)
    b = DrydenTurbulence(random_stream(3, "turbulence"), dt, v, h, 2.0875, w20_kt=30.0)
    each = np.array([a.step() for _ in range(500)])
    assert each.tobytes() == b.sequence(500).tobytes()
    assert np.array_equal(a.step(), b.step())  # and the state goes on from there
    se = SensorErrors(random_stream(1, "sensor_noise"), noise_scale=2.0, bias_scale=0.5)
    at_once = SensorErrors(random_stream(1, "sensor_noise"), noise_scale=2.0, bias_scale=0.5)
    rows = np.array([se.apply(np.zeros(17)) for _ in range(50)])
    assert rows.tobytes() == (np.zeros(17) + at_once.bias + at_once.noise(50)).tobytes()


def test_dryden_block_diagonals_are_scipys() -> None:
    """The filters' block-diagonal A, B and C are built with numpy: the values (and bytes)
    `scipy.linalg.block_diag` gives, so the cached discretization and the gusts are its."""
    from scipy.linalg import block_diag

    from harness.aircraft.disturbances import _block_diag

    rng = np.random.default_rng(2)
    for shapes in ([(1, 1), (2, 2), (2, 2), (1, 1)], [(1, 1), (2, 1), (2, 1), (1, 1)],
                   [(1, 1), (1, 2), (1, 2), (1, 1)], [(3, 2)]):
        blocks = [rng.normal(size=s) * 1e3 for s in shapes]
        blocks[0][0, 0] = -0.0
        assert _block_diag(blocks).tobytes() == block_diag(*blocks).tobytes()
        assert _block_diag(blocks).shape == block_diag(*blocks).shape


def test_dryden_low_altitude_scales():
    lengths, sigmas = dryden_scales(1000 * 0.3048, 30.0)  # isotropic at 1000 ft
    assert np.allclose(lengths, 1000 * 0.3048)
    assert np.allclose(sigmas, 3.0 * 1852 / 3600)


def test_body_to_ned_and_gust_properties():
    v = np.array([1.0, 2.0, 3.0])
    assert np.allclose(body_to_ned(v, 0.0, 0.0, 0.0), v)
    assert np.allclose(body_to_ned([1.0, 0, 0], 0.0, 0.0, np.pi / 2), [0, 1, 0])  # heading east
    assert np.allclose(body_to_ned([1.0, 0, 0], 0.0, np.pi / 2, 0.0), [0, 0, -1])  # nose up
    assert np.allclose(body_to_ned([0, 1.0, 0], np.pi / 2, 0.0, 0.0), [0, 0, 1])  # right wing down
    props = gust_properties(np.array([0.3048, 0.0, 0.0, 9.9]), 0.0, 0.0, 0.0)
    assert props["atmosphere/gust-north-fps"] == pytest.approx(1.0)


def test_body_to_ned_takes_its_cosines_as_numpy_does() -> None:
    """The rotation's direction cosines come from `math` in Python floats (cheaper per frame
    than numpy's scalars): bit for bit what the same expressions on numpy's scalars give,
    so the gusts, and every history flown with them, are unchanged."""
    def numpy_scalars(v, phi, theta, psi):
        cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
        cp, sp = np.cos(psi), np.sin(psi)
        c_bn = np.array([[ct * cp, ct * sp, -st],
                         [sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct],
                         [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct]])
        return c_bn.T @ v

    rng = np.random.default_rng(5)
    for _ in range(2000):
        v = rng.normal(size=3) * 10.0
        phi, theta, psi = (float(a) for a in rng.uniform(-7.0, 7.0, 3))
        assert body_to_ned(v, phi, theta, psi).tobytes() == numpy_scalars(
            v, np.float64(phi), np.float64(theta), np.float64(psi)).tobytes()
    with np.errstate(invalid="ignore"):  # an infinite angle is NaN there too, not an error
        for bad in (math.inf, -math.inf, math.nan):
            assert np.array_equal(body_to_ned(v, 0.1, bad, 0.2),
                                  numpy_scalars(v, 0.1, np.float64(bad), 0.2), equal_nan=True)


@pytest.mark.parametrize("native", [True, False], ids=["C", "python"])
def test_gust_rotation_of_a_flight_is_gust_ned_fps_bit_for_bit(native, monkeypatch) -> None:
    """The card flight's rotation (one kept buffer for the cosines) writes exactly what
    `gust_ned_fps` gives, for every frame of a flight, non-finite angles included, with the C
    fast path and without it."""
    rng = np.random.default_rng(11)
    gusts = np.ascontiguousarray(rng.normal(size=(3000, 4))[:, :3] * 5.0)
    if not native:
        monkeypatch.setattr(fast_paths, "frame", None)
    written = [0.0, 0.0, 0.0]
    rotate = GustRotation(tuple(lambda v, i=i: written.__setitem__(i, v) for i in range(3)))
    angles = rng.uniform(-7.0, 7.0, (3000, 3))
    angles[::500] = [math.inf, math.nan, -math.inf]
    with np.errstate(invalid="ignore"):
        for g, (phi, theta, psi) in zip(gusts, angles.tolist(), strict=True):
            rotate(g, phi, theta, psi)
            got = np.array(written)
            want = np.array(gust_ned_fps(g, phi, theta, psi))
            assert got.tobytes() == want.tobytes() or (
                np.isnan(got).all() and np.isnan(want).all())


def test_jsbsim_turbulence_seeded_in_the_t2(trim_800ft_alpha3):
    from harness.aircraft.sim import T2Sim

    props = jsbsim_turbulence_properties(random_stream(9, "turbulence"), 15.0, 3)
    assert props == jsbsim_turbulence_properties(random_stream(9, "turbulence"), 15.0, 3)
    assert props["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] == pytest.approx(
        25.317, rel=1e-4)
    tp = trim_800ft_alpha3
    runs = []
    for _ in range(2):  # JSBSim's realisation repeats only in a fresh FDM (measured)
        sim = T2Sim()
        sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
        for name, value in props.items():
            sim[name] = value
        runs.append([sim.step(tp.surfaces_rad, tp.throttle).p for _ in range(200)])
    assert runs[0] == runs[1] and np.std(runs[0]) > 1e-3
