"""The committed T2 runtime table matches its generator and NASA's source file."""

import importlib
import os
from pathlib import Path

import pytest

from harness import t2_data
from harness.paths import REPO_ROOT, shared_data_dir
from harness.surfaces import SEGMENTS
from harness.t2_data_gen import render


def _source() -> Path | None:
    for folder in (shared_data_dir(), Path(os.environ.get("GTM_T2_DATA", "/nonexistent")),
                   REPO_ROOT.parent.parent / "shared" / "data" / "gtm_t2"):
        if (folder / "t2_params.toml").exists():
            return folder / "t2_params.toml"
    return None


def test_generated_module_is_up_to_date():
    src = _source()
    if src is None:
        pytest.skip("NASA source data (t2_params.toml) not available")
    assert render(src) == (REPO_ROOT / "harness" / "t2_data.py").read_text()


def test_table_contents():
    assert set(t2_data.SURFACE_LIMITS_RAD) == set(SEGMENTS)
    assert [c["case"] for c in t2_data.DAMAGE_CASES] == [1, 2, 3, 4, 5, 6]
    assert t2_data.DAMAGE_CASES[1]["name"] == "Vertical Tail Off"
    assert t2_data.SENSOR_NOISE_STD["p"] > 0 and t2_data.SENSOR_FRAME_RATE_HZ == 200.0


def test_segment_and_sensor_order_match_the_sim_when_present():
    try:
        sim = importlib.import_module("harness.sim")
    except ImportError:
        pytest.skip("harness.sim not merged yet")
    from harness.disturbances import SENSOR_FIELDS
    assert tuple(sim.SEGMENTS) == SEGMENTS
    assert tuple(sim.SENSOR_FIELDS) == SENSOR_FIELDS
