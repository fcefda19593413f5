"""CI regression: fly the six AirSTAR cards over the link; check their criteria and golden.

Each card encodes findings of the seed's flight tests (Section 4.8) as pass criteria. The
cards are flown as `harness run test_cards/airstar` flies them: in parallel processes, over
UDP lockstep to real ground subprocesses, with AirSTAR's inherent latencies, the baseline of
`controllers.design.LQRWeights` and DF-MRAC + ALR's flight gain set. Criteria the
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

_ROLL = ("the flight gain set's learning rates are 0.0186 x the seed's, as large as the seed's "
         "own delay-margin claim allows (flown 0.180 s against the baseline's 0.185 s); at "
         "4x them the roll ratios are 0.81 / 0.94 / 0.79 (cases 4 / 5 / 6) and the flown "
         "margin 0.14 s, 0.76 of the baseline's; the seed's factor of 2 in roll appears only "
         "near the seed's own learning rates (case 6 from 29.7 x, case 4 at 53.82 x, case 5 "
         "never: 0.76), where the flown margin is 0.06-0.035 s and case 3 departs (README "
         "Results, harness study)")
# (card id, criterion index) -> why the emulation does not reproduce it (measured values in
# the README's results table).
NOT_REPRODUCED: dict[tuple[str, int], str] = {
    ("airstar-case-4", 0): _ROLL + " (ratio 0.94)",
    ("airstar-case-5", 0): _ROLL + " (ratio 0.98)",
    ("airstar-case-6", 0): "pitch error ratio 0.99, not <= 0.5 (at 4x: 0.98; at the seed's "
                           "learning rates 0.86); " + _ROLL,
    ("airstar-case-6", 1): _ROLL + " (ratio 0.93)",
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
