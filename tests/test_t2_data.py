"""The T2 data of cards, faults and metrics: NASA's values converted to SI."""

import math

import pytest

from harness.aircraft import t2_data
from harness.aircraft.sim import SEGMENTS
from harness.cards.faults import DAMAGE_CASE_NAMES


def test_sensor_errors_in_si():
    # t2_params.toml [sensors.noise_std]: p 0.5350 deg/s, nz 0.0068 g, baro 2.36 ft
    assert t2_data.SENSOR_NOISE_STD["p"] == pytest.approx(math.radians(0.535))
    assert t2_data.SENSOR_NOISE_STD["az"] == pytest.approx(0.0068 * 9.80665)
    assert t2_data.SENSOR_NOISE_STD["h"] == pytest.approx(2.36 * 0.3048)
    assert t2_data.SENSOR_BIAS["r"] == pytest.approx(math.radians(-0.0286))
    assert t2_data.SENSOR_BIAS["alpha"] == 0.0  # no bias given
    assert {"u", "v", "w", "t"}.isdisjoint(t2_data.SENSOR_NOISE_STD)
    assert t2_data.SENSOR_FRAME_RATE_HZ == 200.0


def test_surface_limits_and_damage_names():
    assert list(t2_data.SURFACE_LIMITS_RAD) == list(SEGMENTS)
    assert t2_data.SURFACE_LIMITS_RAD["elevator_lo"] == pytest.approx(
        (math.radians(-30), math.radians(20)))
    assert t2_data.SURFACE_LIMITS_RAD["spoiler_ob_r"] == pytest.approx((0.0, math.radians(45)))
    assert t2_data.SURFACE_RATE_LIMIT_RAD_S == pytest.approx(math.radians(300))
    assert DAMAGE_CASE_NAMES[2] == "Vertical Tail Off"
    assert DAMAGE_CASE_NAMES[4] == "Left Wingtip(25%) Off"
