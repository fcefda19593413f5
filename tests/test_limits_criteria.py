"""Knock-it-off limits and the safe pass-criteria expressions."""

from types import SimpleNamespace

import numpy as np
import pytest

from harness.criteria import Criterion, CriterionError
from harness.limits import Limits

DEG = np.pi / 180


def frame(**kw):
    base = dict(t=1.0, phi=0.0, alpha=3 * DEG, az=-9.80665, h=800 * 0.3048, p=0.0, q=0.0, r=0.0)
    base.update(kw)
    return SimpleNamespace(**base)


@pytest.mark.parametrize("kw,limit", [
    ({"phi": -61 * DEG}, "bank"),
    ({"alpha": 15 * DEG}, "alpha"),
    ({"az": -4 * 9.80665}, "load_factor"),
    ({"h": 150 * 0.3048}, "altitude"),
    ({"p": 201 * DEG}, "p_rate"),
    ({"q": -101 * DEG}, "q_rate"),
    ({"r": 101 * DEG}, "r_rate"),
])
def test_each_limit(kw, limit):
    lim = Limits()
    assert lim.check(frame()) is None
    koi = lim.check(frame(**kw))
    assert koi is not None and koi.limit == limit and koi.verdict == f"knock-it-off:{limit}"
    assert "knock-it-off" in str(koi) and "t=1.000 s" in str(koi)


def test_limit_hits_at_the_right_time():
    lim = Limits(bank_deg=30.0)
    dt = 0.005
    for k in range(2000):
        t = k * dt
        koi = lim.check(frame(t=t, phi=20 * DEG * t))  # 20 deg/s roll: 30 deg at 1.5 s
        if koi:
            break
    assert koi.limit == "bank" and koi.t == pytest.approx(1.505)


def test_criteria_evaluate():
    runs = {"baseline": {"verdict": "completed", "rms_error": {"p": 4.0, "q": 1.0}},
            "adaptive": {"verdict": "completed", "rms_error": {"p": 1.5, "q": None}}}
    ok = Criterion.parse("adaptive.rms_error.p <= 0.5 * baseline.rms_error.p")
    assert ok.evaluate(runs).passed
    assert not Criterion.parse("adaptive.rms_error.p < 0.3 * baseline.rms_error.p").evaluate(
        runs).passed
    missing = Criterion.parse("adaptive.rms_error.q <= baseline.rms_error.q").evaluate(runs)
    assert not missing.passed and "not available" in missing.detail
    assert Criterion.parse("adaptive.verdict == 'completed' and "
                           "0 < adaptive.rms_error.p < max(2, abs(-1))").evaluate(runs).passed
    aborted = {**runs, "adaptive": {**runs["adaptive"], "verdict": "knock-it-off:r_rate"}}
    res = ok.evaluate(aborted)
    assert not res.passed and "did not complete (knock-it-off:r_rate)" in res.detail
    assert Criterion.parse("adaptive.verdict != 'completed' or adaptive.rms_error.p < 2").evaluate(
        aborted).passed  # a criterion that reads the verdict decides for itself
    nan_runs = {"adaptive": {"rms_error": {"p": float("nan")}}}
    assert not Criterion.parse("adaptive.rms_error.p <= 1").evaluate(nan_runs).passed
    assert not Criterion.parse("adaptive.rms_error.p > 1").evaluate(nan_runs).passed


@pytest.mark.parametrize("text", [
    "__import__('os').system('ls')", "adaptive.rms_error.p", "a.b[0] < 1",
    "adaptive.__class__ < 1", "(lambda: 1)() < 2", "adaptive.x < open('f')", "a.b <",
    "adaptive.rms_error.p < 1 if True else 2", "[1][0] < 2",
])
def test_criteria_reject(text):
    with pytest.raises(CriterionError):
        Criterion.parse(text)
