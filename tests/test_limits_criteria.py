"""Knock-it-off limits and the safe pass-criteria expressions."""

from types import SimpleNamespace

import numpy as np
import pytest

from harness.cards.criteria import Criterion, CriterionError
from harness.cards.limits import Limits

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


def test_the_per_frame_checker_judges_every_frame_as_check_does():
    """`LimitCheck` (the bounds read once) gives `Limits.check`'s answer: inside, outside,
    exactly on a bound and NaN, for every limit."""
    lim = Limits(bank_deg=30.0, alpha_deg={"min": -4.0, "max": 12.0})
    check = lim.checker()
    rng = np.random.default_rng(1)
    names = ("phi", "alpha", "az", "h", "p", "q", "r")
    on_bound = {"phi": 30 * DEG, "alpha": 12 * DEG, "az": -3.5 * 9.80665, "h": 200 * 0.3048,
                "p": -200 * DEG, "q": 100 * DEG, "r": -100 * DEG}
    frames = [frame(), *(frame(**{n: v}) for n, v in on_bound.items()),
              *(frame(**{n: np.nan}) for n in names)]
    for _ in range(2000):
        kw = {n: float(v) for n, v in zip(names, rng.normal(
            [0, 3 * DEG, -9.8, 244, 0, 0, 0], [0.4, 0.12, 12, 60, 2.5, 1.3, 1.3]), strict=True)}
        frames.append(frame(**kw))
    hits = 0
    for f in frames:
        expected, got = lim.check(f), check(f)
        assert (got is None) == (expected is None)
        if expected is not None:
            hits += 1
            assert (got.limit, got.value, got.bound) == (expected.limit, expected.value,
                                                         expected.bound) or np.isnan(got.value)
    assert 100 < hits < len(frames) - 100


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


@pytest.mark.parametrize("text,why", [
    ("adaptive.verdict < 1", "'<' needs a number, but 'adaptive.verdict' is a string"),
    ("adaptive.verdict == 1", "compares 'adaptive.verdict' (a string) with '1' (a number)"),
    ("adaptive.rms_error.p == 'fast'", "(a number) with \"'fast'\" (a string)"),
    ("abs(adaptive.verdict) < 2", "abs() needs a number"),
    ("adaptive.rms_error.p + adaptive.verdict > 1", "'+' needs a number"),
    ("-adaptive.verdict < 1", "unary minus needs a number"),
    ("min(adaptive.rms_error.p) < 1", "min() takes two or more arguments, got 1"),
    ("abs() < 1", "abs() takes one argument, got 0"),
    ("not adaptive.rms_error.p", "'not' needs a comparison"),
    ("adaptive.rms_error.p < 1 and 3", "'and' needs a comparison, but '3' is a number"),
    ("(adaptive.rms_error.p < 1) < 2", "'<' needs a number, but 'adaptive.rms_error.p < 1'"),
])
def test_criteria_are_type_checked_at_load_time(text, why):
    with pytest.raises(CriterionError) as exc:
        Criterion.parse(text)
    assert why in str(exc.value)


def test_a_criterion_that_cannot_be_evaluated_fails_with_its_reason():
    runs = {"baseline": {"verdict": "completed", "rms_error": {"p": 4.0}},
            "adaptive": {"verdict": "completed", "rms_error": {"p": "4.0"}}}  # not a number
    res = Criterion.parse("adaptive.rms_error.p <= 0.5 * baseline.rms_error.p").evaluate(runs)
    assert not res.passed and res.detail.startswith("cannot be evaluated:")
    zero = {"adaptive": {"verdict": "completed", "rms_error": {"p": 1.0, "q": 0.0}}}
    res = Criterion.parse("adaptive.rms_error.p / adaptive.rms_error.q < 1").evaluate(zero)
    assert not res.passed and res.detail == "division by zero"


def test_reports_are_written_when_a_criterion_cannot_be_evaluated(tmp_path):
    from harness.cards.loading import parse_card
    from harness.results.report_folder import write_reports
    from harness.results.result_set import card_result

    card = parse_card("""
id: unevaluable
title: t
objective: o
condition: {alt_ft: 800, alpha_deg: 3.0}
controllers: [{name: adaptive, law: dfmrac_alr}]
duration_s: 4
environment: {seed: 1}
pass_criteria:
  - {expr: "adaptive.rms_error.p / adaptive.rms_error.q < 1", why: "divides by zero"}
  - {expr: "adaptive.rms_error.r < 1", why: "a metric of the wrong type"}
""")
    runs = {"adaptive": {"verdict": "completed", "rms_error": {"p": 1.0, "q": 0.0, "r": [1.0]}}}
    result = card_result(card, runs)
    assert [c["passed"] for c in result.criteria] == [False, False]
    assert result.criteria[0]["detail"] == "division by zero"
    assert result.criteria[1]["detail"].startswith("cannot be evaluated:")
    write_reports([result], tmp_path)
    assert "FAIL 0/2" in (tmp_path / "summary.md").read_text()
