"""The oscillation flag: a run whose rate error does not decay is flagged with its measure
(`harness.flight.metrics.oscillation`), in the summary and the report, whatever the card's
criteria say; a decaying response, an input in the tail and a turbulence-like error floor
are not. The flown card test_cards/oscillation/roll_limit_cycle.yaml oscillates."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from synthetic import synthetic_history

from harness.cards.criteria import Criterion
from harness.cards.metric_names import is_known_metric
from harness.core.paths import REPO_ROOT
from harness.flight.metrics import oscillation, run_metrics

DEG = np.pi / 180
CARD = REPO_ROOT / "test_cards" / "oscillation" / "roll_limit_cycle.yaml"


def _roll(envelope, freq_hz=1.0, cmd=None, noise_deg_s=0.0):
    """A 14 s history: p error = envelope(t) sin(2 pi f t) (deg/s) from 3 s, + noise."""
    h = synthetic_history(duration_s=14.0)
    t = h["t"].to_numpy()
    rng = np.random.default_rng(1)
    err = np.where(t >= 3.0, envelope(t) * np.sin(2 * np.pi * freq_hz * t), 0.0)
    err = err + noise_deg_s * rng.standard_normal(t.size)
    h["p"] = err * DEG
    if cmd is not None:
        h["p_cmd"] = cmd(t) * DEG
        h["p"] = h["p"] + h["p_cmd"]
    return h


def test_a_sustained_oscillation_is_flagged_with_its_tail_rms():
    m = run_metrics(_roll(lambda t: 8.0), fault_onsets_s=(2.0,))
    assert m["tail_rms_ratio"]["p"] == pytest.approx(np.sqrt(14 / 11), rel=0.02)  # 0-3 s: 0
    assert m["tail_crossings"]["p"] >= 5  # 1 Hz for 3 s: 6 sign changes
    flagged = oscillation(m)
    assert set(flagged) == {"p"} and flagged["p"] == pytest.approx(8.0 / np.sqrt(2), rel=0.05)


def test_a_decaying_response_is_not_flagged():
    m = run_metrics(_roll(lambda t: 20.0 * np.exp(-(t - 3.0) / 1.5)), fault_onsets_s=(2.0,))
    assert m["tail_rms_ratio"]["p"] < 0.1 and oscillation(m) == {}


def test_an_input_in_the_tail_is_not_measured():
    m = run_metrics(_roll(lambda t: 8.0, cmd=lambda t: np.where(t > 12.0, 10.0, 0.0)),
                    fault_onsets_s=(2.0,))
    assert m["tail_rms_ratio"]["p"] is None and oscillation(m) == {}


def test_an_error_floor_like_turbulence_is_not_flagged():
    """Noise at the level it had before anything happened: the tail is no worse than the
    quiet start (tail_quiet_ratio ~1), however steady it is."""
    m = run_metrics(_roll(lambda t: 0.0, noise_deg_s=4.0), fault_onsets_s=(2.0,))
    assert m["tail_rms_ratio"]["p"] == pytest.approx(1.0, abs=0.15)
    assert m["tail_quiet_ratio"]["p"] == pytest.approx(1.0, abs=0.2)
    assert oscillation(m) == {}


def test_criteria_can_read_the_measure():
    assert is_known_metric(("tail_rms_ratio", "p"), 1)
    assert is_known_metric(("tail_quiet_ratio", "q"), 0)
    assert is_known_metric(("tail_crossings", "r"), 0)
    crit = Criterion.parse("baseline.tail_rms_ratio.p < 0.5")
    m = run_metrics(_roll(lambda t: 8.0), fault_onsets_s=(2.0,))
    assert not crit.evaluate({"baseline": m}).passed


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    results = tmp_path_factory.mktemp("osc") / "results"
    done = subprocess.run([sys.executable, "-m", "harness", "run", str(CARD), "--results",
                           str(results), "--no-progress", "--no-telemetry"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout, results


def test_the_constructed_card_oscillates_and_is_flagged_though_it_passes(flown):
    out, results = flown
    row = next(line for line in out.splitlines() if line.startswith("| oscillation-roll"))
    assert "baseline p 5.7" in row and "PASS 1/1" in row
    html = (results / "report.html").read_text()
    assert "<p class='flag'><b>oscillation</b>: baseline p 5.72 deg/s (tail/run 1.06)" in html
    md = (results / "oscillation-roll-limit-cycle" / "card.md").read_text()
    assert "**Oscillation**: baseline p" in md
    assert (results / "oscillation-roll-limit-cycle" / "plot.png").is_file()
