"""The C fast paths of a card flight's aircraft side (`harness.aircraft._frame`) are
bit-identical copies of their Python definitions (`CardAircraft._sense` with
`SensorPath.apply`; the gust rotation's direction cosines), and decline where they could not
be."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from harness.aircraft import fast_paths
from harness.aircraft.disturbances import _direction_cosines
from harness.aircraft.sensor_path import SensorPath
from harness.aircraft.sim import FRAME_DT, SENSOR_FIELDS, SensorFrame, model_params
from harness.cards.loading import load_card
from harness.core.paths import REPO_ROOT
from harness.flight.condition import controller_design, prepare_condition
from harness.flight.runner import fly_once, history_table

CARDS = REPO_ROOT / "test_cards"
LAT = model_params()["loop_latencies"]
N = len(SENSOR_FIELDS)
native = fast_paths.frame
needs_native = pytest.mark.skipif(native is None,
                                  reason=f"C fast path not in use: {fast_paths.FRAME_ERROR}")


def test_native_extension_is_built():
    """CI builds the extension (`pip install -e .`); a silently failed build fails here."""
    if os.environ.get("HARNESS_ALLOW_PURE_PYTHON") == "1" or (
            os.environ.get("HARNESS_PURE_PYTHON") == "1"):
        pytest.skip("HARNESS_ALLOW_PURE_PYTHON=1: the Python-only aircraft side is accepted")
    assert native is not None, f"C fast path missing: {fast_paths.FRAME_ERROR}"


def test_harness_pure_python_turns_all_three_fast_paths_off() -> None:
    """docs/guide/install.md: `HARNESS_PURE_PYTHON=1` turns the three C fast paths off for a
    run (the aircraft side's, the codec's and the shipped laws')."""
    probe = ("from harness.aircraft import fast_paths; from harness.link import codec; "
             "from controllers import kernels; "
             "print(fast_paths.frame is None, codec.NATIVE, kernels.KERNELS is None, "
             "fast_paths.FRAME_ERROR)")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         env={**os.environ, "HARNESS_PURE_PYTHON": "1"}, check=True).stdout
    assert out.split()[:3] == ["True", "False", "True"] and "HARNESS_PURE_PYTHON=1" in out


def _python_sense(frame, j, bias, noise, path):
    """CardAircraft._sense's definition (after the first frame)."""
    y = np.array(frame, dtype=float)
    y += bias
    y += noise[j]
    return path.apply(y) if path is not None else y


LATENCY_VARIANTS = [LAT, {**LAT, "ins_extra_delay_s": 0.0}, {**LAT, "sensor_bus_delay_s": 0.0},
                    {**LAT, "ins_rate_hz": 200.0, "ins_extra_delay_s": 0.0,
                     "sensor_bus_delay_s": 0.0}, None]


@needs_native
@pytest.mark.parametrize("latencies", LATENCY_VARIANTS,
                         ids=["airstar", "no-ins-delay", "no-bus", "no-delays", "no-path"])
def test_sense_is_the_python_code_bit_for_bit(latencies) -> None:
    rng = np.random.default_rng(7)
    frames = 400
    scale = 10.0 ** rng.uniform(-12, 6, N)
    bias = rng.standard_normal(N) * scale * 1e-2
    noise = rng.standard_normal((frames, N)) * scale * 1e-2
    paths = [SensorPath(SENSOR_FIELDS, latencies, FRAME_DT) if latencies else None
             for _ in range(2)]
    y0 = rng.standard_normal(N) * scale
    for p in paths:
        if p is not None:
            p.reset(y0)
    rows = np.full((frames, N), np.nan)
    state = (None, None) if paths[1] is None else (paths[1].workspace, paths[1].counters)
    for j in range(1, frames):
        values = rng.standard_normal(N) * scale
        values[rng.random(N) < 0.05] = rng.choice([0.0, -0.0, 1e300, -5e-324])
        frame = SensorFrame(*map(float, values))
        expected = _python_sense(frame, j, bias, noise, paths[0])
        assert native.sense(frame, j, bias, noise, rows, *state) is True
        assert rows[j].tobytes() == expected.tobytes(), j
    if paths[0] is not None:
        assert paths[0].workspace.tobytes() == paths[1].workspace.tobytes()
        assert np.array_equal(paths[0].counters, paths[1].counters)


@needs_native
def test_sense_declines_what_it_does_not_reproduce_and_changes_nothing() -> None:
    path = SensorPath(SENSOR_FIELDS, LAT, FRAME_DT)
    path.reset(np.ones(N))
    bias, noise, rows = np.zeros(N), np.zeros((4, N)), np.zeros((4, N))
    good = tuple(float(i) for i in range(N))
    state = (path.workspace, path.counters)
    ws, counters = path.workspace.copy(), path.counters.copy()
    bad_calls = [
        ((*good[:-1], float("nan")), 1, bias, noise, rows, *state),   # non-finite
        ((*good[:-1], float("inf")), 1, bias, noise, rows, *state),
        ((*good[:-1], 1), 1, bias, noise, rows, *state),               # an int
        (list(good), 1, bias, noise, rows, *state),                    # not a tuple
        (good[:-1], 1, bias, noise, rows, *state),                     # too short
        (good, 4, bias, noise, rows, *state),                          # row outside
        (good, -1, bias, noise, rows, *state),
        (good, 1, bias.astype(np.float32), noise, rows, *state),       # float32
        (good, 1, bias, noise, rows[:, ::2], *state),                  # not contiguous
        (good, 1, bias, noise, np.zeros((4, N))[::1].T.copy().T, *state),
        (good, 1, bias, noise, rows, path.workspace[:-1], path.counters),  # layout
        (good, 1, bias, noise, rows, path.workspace, path.counters.astype(np.int32)),
        (good, 1, bias, noise, rows, path.workspace, None),
    ]
    read_only = rows.copy()
    read_only.flags.writeable = False
    bad_calls.append((good, 1, bias, noise, read_only, *state))
    for args in bad_calls:
        assert native.sense(*args) is False
        assert path.workspace.tobytes() == ws.tobytes()
        assert np.array_equal(path.counters, counters)
    assert not rows.any()
    assert native.sense(good, 1, bias, noise, rows, *state) is True


@needs_native
def test_direction_cosines_are_the_python_products_bit_for_bit() -> None:
    rng = np.random.default_rng(13)
    out = np.empty(9)
    angles = np.concatenate([rng.uniform(-7.0, 7.0, (20000, 3)),
                             rng.uniform(-1e6, 1e6, (200, 3)),
                             [[0.0, -0.0, math.pi], [1e-300, -5e-324, 2.0 ** 60]]])
    for phi, theta, psi in angles.tolist():
        assert native.direction_cosines(out, phi, theta, psi) is True
        assert out.tobytes() == np.array(_direction_cosines(phi, theta, psi)).tobytes()


@needs_native
def test_direction_cosines_decline_non_finite_angles_and_other_arguments() -> None:
    out = np.full(9, 7.0)
    for args in [(out, math.inf, 0.0, 0.0), (out, 0.0, math.nan, 0.0), (out, 0.0, 0.0, 1),
                 (out, np.float64(0.1), 0.0, 0.0), (np.empty(8), 0.1, 0.2, 0.3),
                 (np.empty(9, dtype=np.float32), 0.1, 0.2, 0.3),
                 (np.empty(18)[::2], 0.1, 0.2, 0.3)]:
        assert native.direction_cosines(*args) is False
    assert np.all(out == 7.0)


def _history(monkeypatch, use_native: bool):
    card = load_card(CARDS / "airstar" / "case1.yaml")
    if not use_native:
        monkeypatch.setattr(fast_paths, "frame", None)
    cond = prepare_condition(card)
    spec = card.controllers[0]
    aircraft, flight = fly_once(card, cond, spec, controller_design(cond, spec), "in_process")
    monkeypatch.undo()
    return history_table(aircraft, flight, None)


@needs_native
def test_a_flown_card_records_the_same_history_with_and_without_it(monkeypatch) -> None:
    fast, slow = _history(monkeypatch, True), _history(monkeypatch, False)
    assert list(fast.columns) == list(slow.columns)
    for name in fast.columns:
        assert fast[name].to_numpy().tobytes() == slow[name].to_numpy().tobytes(), name
