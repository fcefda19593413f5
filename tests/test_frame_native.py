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
from harness.aircraft.sim import FRAME_DT, SEGMENTS, SENSOR_FIELDS, SensorFrame, T2Sim, model_params
from harness.cards.limits import LimitCheck, nonfinite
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


def _bare_sim(values: list[float], mass: float, psi: float | None, log: list) -> T2Sim:
    """A T2Sim without JSBSim: its property callables read `values` (17 sensor properties)
    and `mass`, and write (name, value) into `log`, so that its Python definitions
    (`_set_inputs`, `frame`, `surface_position_list`) run on chosen values."""
    sim = T2Sim.__new__(T2Sim)
    sim._sensor_getters = tuple((lambda i=i: values[i]) for i in range(len(values)))
    sim._mass = lambda: mass
    sim._psi = psi
    sim._cmd_setters = tuple((lambda v, s=s: log.append((s, v))) for s in SEGMENTS)
    sim._thr_setters = tuple((lambda v, i=i: log.append((f"throttle {i}", v))) for i in (0, 1))
    sim._pos_getters = tuple((lambda i=i: values[i] * 0.5) for i in range(len(SEGMENTS)))
    return sim


def _both(monkeypatch, fn):
    """fn() with the C fast path, then with the Python definition (fast_paths.frame off)."""
    fast = fn()
    with monkeypatch.context() as m:
        m.setattr(fast_paths, "frame", None)
        slow = fn()
    return fast, slow


EXTREMES = [0.0, -0.0, 5e-324, -1e-300, 1e300, -1e308, math.pi, -math.pi, 2 * math.pi,
            3 * math.pi, -7 * math.pi, 1e17, math.inf, -math.inf, math.nan]


@needs_native
def test_sensor_frame_is_the_python_frame_bit_for_bit(monkeypatch) -> None:
    """`T2Sim.frame`: the 17 properties and the mass in SI, psi unwrapped from the last one
    (None, finite, non-finite; a -0.0 heading that stays where it is, ties of the rounding);
    every field's bits and the kept psi the same, on random and extreme values."""
    rng = np.random.default_rng(21)
    cases = []
    for _ in range(3000):
        values = rng.normal(0.0, rng.choice([1e-3, 1.0, 1e3, 1e8]), 17)
        values[12] = rng.uniform(-20.0, 20.0)
        prev = rng.choice([None, float(rng.uniform(-20.0, 20.0))])
        cases.append((values.tolist(), float(rng.uniform(1.0, 100.0)), prev))
    for x in EXTREMES:
        for prev in (None, 0.0, -0.0, 0.5, -x, x, math.pi, math.nan):
            values = [x] * 17
            cases.append((values, 3.0, prev))
            cases.append(([*values[:12], -0.0, *values[13:]], x if x else 2.0, prev))
    cases += [([0.0] * 12 + [psi] + [1.0] * 4, 1.0, prev)  # ties of round(): half to even
              for psi, prev in [(0.0, math.pi), (0.0, 3 * math.pi), (0.0, -math.pi),
                                (-0.0, 0.1), (-0.0, -0.1), (1e-20, 0.0)]]
    for values, mass, prev in cases:
        sim_c, sim_py = _bare_sim(values, mass, prev, []), _bare_sim(values, mass, prev, [])
        fast, slow = _both(monkeypatch, lambda c=sim_c, py=sim_py: (
            c if fast_paths.frame else py).frame())
        assert type(fast) is SensorFrame and type(slow) is SensorFrame
        assert np.array(fast).tobytes() == np.array(slow).tobytes(), (values, mass, prev)
        assert np.array([sim_c._psi]).tobytes() == np.array([sim_py._psi]).tobytes()


@needs_native
def test_sensor_frame_declines_and_propagates_as_python_would(monkeypatch) -> None:
    values = [float(i) for i in range(17)]
    for mass in (0.0, -0.0):  # Python's division raises: the C path declines, Python raises
        with pytest.raises(ZeroDivisionError):
            _bare_sim(values, mass, None, []).frame()
    getters = tuple((lambda i=i: values[i]) for i in range(17))
    assert native.sensor_frame(getters, lambda: 1, None, SensorFrame, 0.3048, 2 * math.pi) is None
    assert native.sensor_frame(getters[:-1], lambda: 1.0, None, SensorFrame, 0.3048,
                               2 * math.pi) is None
    assert native.sensor_frame(list(getters), lambda: 1.0, None, SensorFrame, 0.3048,
                               2 * math.pi) is None
    assert native.sensor_frame(getters, lambda: 1.0, 1, SensorFrame, 0.3048, 2 * math.pi) is None
    assert native.sensor_frame(getters, lambda: 1.0, None, dict, 0.3048, 2 * math.pi) is None

    def broken() -> float:
        raise RuntimeError("JSBSim property gone")

    with pytest.raises(RuntimeError, match="property gone"):
        native.sensor_frame((*getters[:-1], broken), lambda: 1.0, None, SensorFrame, 0.3048,
                            2 * math.pi)


@needs_native
def test_set_each_makes_the_python_calls_and_declines_the_rest(monkeypatch) -> None:
    """`T2Sim._set_inputs`: the same setters called in order with the same floats; a list,
    a float32, a strided or a short command goes through the Python code (and a wrong length
    still raises its ValueError); a setter's exception propagates."""
    rng = np.random.default_rng(5)
    commands = [rng.normal(0.0, 0.3, 16), np.array(EXTREMES + [1.0]), np.zeros(16) * -1.0,
                np.linspace(-1, 1, 32)[::2], rng.normal(size=16).astype(np.float32),
                list(rng.normal(size=16)), rng.normal(size=16).tolist() + [0.0]]
    for command in commands:
        for throttle in (0.5, 1, np.array([0.25, 0.75])):
            logs = []

            def run(command=command, throttle=throttle, logs=logs):
                log = []
                logs.append(log)
                try:
                    _bare_sim([0.0] * 17, 1.0, None, log)._set_inputs(command, throttle)
                except ValueError as exc:
                    log.append(("ValueError", str(exc)))

            _both(monkeypatch, run)
            fast, slow = ([(n, type(v), v if isinstance(v, str) else
                            np.array([v], dtype=float).tobytes()) for n, v in log]
                          for log in logs)
            assert fast == slow
    setters = tuple(lambda v: None for _ in range(3))
    for bad in (np.zeros(4), np.zeros((3, 1)), np.zeros(3, dtype=np.float32), [0.0] * 3,
                np.zeros(6)[::2]):
        assert native.set_each(setters, bad) is False
    assert native.set_each(list(setters), np.zeros(3)) is False
    assert native.set_each(setters, np.zeros(3)) is True

    def broken(v: float) -> None:
        raise RuntimeError("read-only property")

    with pytest.raises(RuntimeError, match="read-only"):
        native.set_each((broken,), np.zeros(1))


@needs_native
def test_call_each_is_the_list_of_the_calls() -> None:
    sim = _bare_sim([float(i) for i in range(17)], 1.0, None, [])
    assert native.call_each(sim._pos_getters) == [get() for get in sim._pos_getters]
    assert native.call_each(()) == []
    with pytest.raises(TypeError):
        native.call_each([lambda: 1.0])
    with pytest.raises(ZeroDivisionError):
        native.call_each((lambda: 1.0, lambda: 1 / 0))


@needs_native
def test_all_finite_answers_as_nonfinite_does(monkeypatch) -> None:
    """`harness.cards.limits.nonfinite` on vectors with NaN, +-inf, overflowing squares and
    none: the same answer with the C check and without it; other arguments decline."""
    rng = np.random.default_rng(8)
    names = [f"x{i}" for i in range(17)]
    vectors = [rng.normal(size=17) for _ in range(200)] + [np.full(17, 1e300), np.zeros(17)]
    for bad in (math.nan, math.inf, -math.inf):
        for i in (0, 8, 16):
            v = rng.normal(size=17)
            v[i] = bad
            vectors.append(v)
    for v in vectors:
        with np.errstate(over="ignore", invalid="ignore"):  # the squares of 1e300
            fast, slow = _both(monkeypatch, lambda v=v: nonfinite(v, names))
        assert fast == slow
    for bad in (np.zeros((2, 2)), np.zeros(4, dtype=np.float32), np.zeros(8)[::2], [0.0]):
        assert native.all_finite(bad) is False
    assert native.all_finite(np.zeros(0)) is True


@needs_native
def test_within_limits_is_limit_check_answering_none(monkeypatch) -> None:
    """`LimitCheck.__call__`'s expressions: on frames drawn around every bound (on it, just
    past it, NaN, +-inf, -0.0) the C check says within exactly when the Python check returns
    None."""
    check = LimitCheck(load_card(CARDS / "airstar" / "case1.yaml").limits)
    bank, a_lo, a_hi, n_lo, n_hi, h_lo, h_hi, p_max, q_max, r_max = check._bounds
    deg, ft, g0 = math.pi / 180.0, 0.3048, 9.80665
    near = {10: [bank * deg, -bank * deg], 4: [a_lo * deg, a_hi * deg],
            15: [-n_lo * g0, -n_hi * g0], 16: [h_lo * ft, h_hi * ft], 1: [p_max * deg],
            2: [-q_max * deg], 3: [r_max * deg]}
    base = [0.0] * 17
    base[4], base[15], base[16] = 0.05, -g0, 0.5 * (h_lo + h_hi) * ft
    frames = [SensorFrame(*base)]
    for i, edges in near.items():
        for edge in edges:
            for x in (edge, np.nextafter(edge, math.inf), np.nextafter(edge, -math.inf),
                      math.nan, math.inf, -math.inf, -0.0):
                f = list(base)
                f[i] = float(x)
                frames.append(SensorFrame(*f))
    within = 0
    for frame in frames:
        inside = native.within_limits(frame, check.native_bounds)
        assert inside == (check(frame) is None), frame
        within += inside
    assert 0 < within < len(frames)
    assert native.within_limits(tuple(base[:-1]), check.native_bounds) is False
    assert native.within_limits(SensorFrame(*base[:-1], 1), check.native_bounds) is False
    assert native.within_limits(SensorFrame(*base), check.native_bounds[:-1]) is False
