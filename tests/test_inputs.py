"""Programmed test inputs: shapes, timing, integrals, sweeps, vectorization."""

import numpy as np
import pytest
from pydantic import TypeAdapter, ValidationError

from harness.cards.inputs import TestInput, rate_command

DT = 1 / 200
DEG = np.pi / 180
ADAPTER = TypeAdapter(TestInput)


def make(**kw):
    return ADAPTER.validate_python(kw)


def test_doublet_shape_and_zero_integral():
    d = make(kind="doublet", start_s=1.0, width_s=0.5, amplitude_deg_s=10.0)
    t = np.arange(0, 3, DT)
    y = d.evaluate(t)
    assert d.end_s == pytest.approx(2.0)
    assert np.all(y[(t >= 1.0) & (t < 1.5)] == pytest.approx(10 * DEG))
    assert np.all(y[(t >= 1.5) & (t < 2.0)] == pytest.approx(-10 * DEG))
    assert np.all(y[(t < 1.0) | (t >= 2.0)] == 0.0)
    assert abs(np.sum(y) * DT) < 1e-12  # integrates to zero: returns to the start attitude


def test_3211_timing_and_levels():
    w, a = 0.3, 6.0
    s = make(kind="3-2-1-1", start_s=2.0, width_s=w, amplitude_deg_s=a)
    assert s.end_s == pytest.approx(2.0 + 7 * w)
    # Sample mid-way through each unit interval: + + + - - + -
    mids = 2.0 + w * (np.arange(7) + 0.5)
    assert np.allclose(s.evaluate(mids) / DEG, a * np.array([1, 1, 1, -1, -1, 1, -1]))
    # Switches at 3w, 5w, 6w after the start
    t = np.arange(0, 5, 0.001)
    y = s.evaluate(t)
    switches = t[1:][np.diff(np.sign(y)) != 0]
    assert np.allclose(switches, [2.0, 2.0 + 3 * w, 2.0 + 5 * w, 2.0 + 6 * w, 2.0 + 7 * w],
                       atol=1.5e-3)
    # Integral = A w (3 - 2 + 1 - 1)
    assert np.sum(y) * 0.001 == pytest.approx(a * DEG * w, rel=1e-2)


def test_pulse_and_sine():
    p = make(kind="pulse", start_s=1.0, width_s=0.25, amplitude_deg_s=-4.0)
    assert p.evaluate(1.1) == pytest.approx(-4 * DEG)
    assert p.evaluate(1.25) == 0.0 and p.evaluate(0.99) == 0.0
    s = make(kind="sine", start_s=2.0, duration_s=4.0, frequency_hz=0.5, amplitude_deg_s=5.0)
    assert s.evaluate(2.0) == pytest.approx(0.0)
    assert s.evaluate(2.5) == pytest.approx(5 * DEG)  # quarter period
    assert s.evaluate(6.5) == 0.0


@pytest.mark.parametrize("sweep", ["linear", "log"])
def test_chirp_sweeps_from_f0_to_f1(sweep):
    c = make(kind="chirp", start_s=1.0, duration_s=20.0, f0_hz=0.2, f1_hz=2.0,
             amplitude_deg_s=3.0, sweep=sweep)
    t = np.arange(0, 22, 0.0005)
    y = c.evaluate(t)
    assert np.max(np.abs(y)) == pytest.approx(3 * DEG, rel=1e-3)
    # Local frequency from zero-crossing spacing matches the instantaneous frequency.
    crossings = t[1:][(np.sign(y[1:]) != np.sign(y[:-1])) & (t[1:] > 1.0) & (t[1:] < 21.0)]
    half_periods = np.diff(crossings)
    mids = 0.5 * (crossings[1:] + crossings[:-1])
    f_est = 1 / (2 * half_periods)
    assert np.allclose(f_est, c.frequency_hz(mids), rtol=0.03)
    assert c.frequency_hz(1.0) == pytest.approx(0.2)
    assert c.frequency_hz(21.0) == pytest.approx(2.0)
    if sweep == "log":
        assert c.frequency_hz(11.0) == pytest.approx(np.sqrt(0.2 * 2.0))
    else:
        assert c.frequency_hz(11.0) == pytest.approx(1.1)


def test_multisine_is_sum_of_components_with_schroeder_phases():
    m = make(kind="multisine", start_s=0.0, duration_s=10.0, frequencies_hz=[0.5, 1.0, 1.5],
             amplitudes_deg_s=[1.0, 2.0, 3.0])
    t = np.linspace(0, 9.9, 500)
    phases = -np.pi * np.arange(1, 4) * np.arange(0, 3) / 3
    expect = sum(a * DEG * np.sin(2 * np.pi * f * t + ph)
                 for a, f, ph in zip([1, 2, 3], [0.5, 1.0, 1.5], phases, strict=True))
    assert np.allclose(m.evaluate(t), expect)
    with pytest.raises(ValidationError, match="amplitudes_deg_s has 2 entries"):
        make(kind="multisine", start_s=0.0, duration_s=1.0, frequencies_hz=[1, 2, 3],
             amplitudes_deg_s=[1, 2])


def test_trace_from_csv(tmp_path):
    (tmp_path / "tr.csv").write_text("t_s,rate_deg_s\n0,0\n1,10\n2,0\n")
    ctx = {"base_dir": tmp_path}
    lin = ADAPTER.validate_python({"kind": "trace", "start_s": 5.0, "file": "tr.csv"},
                                  context=ctx)
    hold = ADAPTER.validate_python({"kind": "trace", "start_s": 5.0, "file": "tr.csv",
                                    "interpolation": "hold"}, context=ctx)
    assert lin.end_s == 7.0
    assert lin.evaluate(5.5) == pytest.approx(5 * DEG)
    assert hold.evaluate(5.5) == 0.0 and hold.evaluate(6.5) == pytest.approx(10 * DEG)
    assert lin.evaluate(4.0) == 0.0 and lin.evaluate(7.5) == 0.0
    with pytest.raises(ValidationError, match="cannot read trace file"):
        ADAPTER.validate_python({"kind": "trace", "start_s": 0.0, "file": "no.csv"}, context=ctx)


def test_vectorized_shapes_and_axis_sum():
    d = make(kind="doublet", start_s=0.0, width_s=1.0, amplitude_deg_s=2.0)
    t = np.arange(12).reshape(3, 4) * 0.25
    assert d.evaluate(t).shape == (3, 4)
    assert np.ndim(d.evaluate(0.5)) == 0
    p = make(kind="pulse", start_s=0.0, width_s=1.0, amplitude_deg_s=1.0)
    cmd = rate_command({"p": [p, p], "q": [d]}, t)
    assert cmd.shape == (3, 4, 3)
    assert cmd[0, 1, 0] == pytest.approx(2 * DEG) and np.all(cmd[..., 2] == 0)
