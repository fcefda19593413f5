"""CI regression: fly the six AirSTAR cards over the link; check their criteria and golden.

Each card encodes findings of the seed's flight tests (Section 4.8) as pass criteria. The
cards are flown as `harness run test_cards/airstar` flies them: in parallel processes, over
UDP lockstep to real ground subprocesses, with the seed's DF-MRAC + ALR gains. Criteria the
emulation does not reproduce are strict xfails carrying the measured numbers and the reason
found (a criterion that starts to hold turns the run red, so the table below stays honest).
The metrics are also compared with the committed golden (tests/golden/airstar.json, changed
only by `harness golden-update`).
"""

from __future__ import annotations

import pytest

from harness import report
from harness.cards import card_files, load_card
from harness.paths import REPO_ROOT
from harness.runner import run_cards

CARDS = [load_card(p) for p in card_files([REPO_ROOT / "test_cards" / "airstar"])]
GOLDEN = REPO_ROOT / "tests" / "golden" / "airstar.json"

_LATENCY = ("at the seed's gains the adaptive pitch loop (error gain ~12 rad/s, set by "
            "P_qq ~ Q_m,q / (2 x short-period decay)) keeps ~0.095 s of linear delay margin, "
            "~0.05 s with the T2's servos, so it departs in pitch at the 0.05 s stage; the "
            "baseline (0.123 s linear) departs at the 0.1 s stage in turbulence")
_ROLL = ("adaptive roll-rate error is below the baseline's but not halved; with the seed's "
         "Gamma (aileron 1 vs elevator and rudder 10) DF-MRAC's roll error gain about trim is "
         "3.4 rad/s against 11.6 in pitch (controllers.analysis)")
# (card id, criterion index) -> why the emulation does not reproduce it (measured values in
# the README's results table).
NOT_REPRODUCED: dict[tuple[str, int], str] = {
    ("airstar-case-3", 0): _LATENCY,
    ("airstar-case-3", 1): _LATENCY,
    ("airstar-case-4", 0): _ROLL + " (ratio 0.81)",
    ("airstar-case-5", 0): _ROLL + " (ratio 1.00)",
    ("airstar-case-6", 0): "pitch error ratio 0.78, not <= 0.5",
    ("airstar-case-6", 1): _ROLL + " (ratio 0.60)",
}


def _criteria_params() -> list:
    params = []
    for card in CARDS:
        for i, crit in enumerate(card.pass_criteria):
            why = NOT_REPRODUCED.get((card.id, i))
            marks = [pytest.mark.xfail(strict=True, reason=why)] if why else []
            params.append(pytest.param(card.id, i, id=f"{card.id}:{crit.expr}", marks=marks))
    return params


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict:
    flown = run_cards([c.path for c in CARDS], tmp_path_factory.mktemp("airstar"), "udp")
    return {r.card_id: r for r in flown}


def test_every_card_flies_both_controllers(results: dict) -> None:
    assert sorted(results) == sorted(c.id for c in CARDS)
    for r in results.values():
        assert set(r.runs) == {"baseline", "adaptive"}


@pytest.mark.parametrize(("card_id", "index"), _criteria_params())
def test_seed_finding(results: dict, card_id: str, index: int) -> None:
    crit = results[card_id].criteria[index]
    assert crit["passed"], f"{crit['expr']}: {crit['detail']} ({crit['why']})"


def test_metrics_match_the_golden(results: dict) -> None:
    flown = report.results_to_json([results[c.id] for c in CARDS])
    golden = report.load_results_json(GOLDEN)
    bad = [c for c in report.check_against_golden(flown, golden) if c.failures]
    assert not bad, "; ".join(f"{c.classname}/{c.name}: {c.failures[:3]}" for c in bad)
