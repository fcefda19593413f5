"""The flown time-delay margins of the AirSTAR test article (slow: two bisections on JSBSim).

`harness sweep test_cards/airstar/case1.yaml --delay-margin --json` as a test: with AirSTAR's
inherent latencies on (the card's default), the baseline keeps >= 0.12 s of added input delay
and DF-MRAC + ALR with the flight gain set >= 0.9 of the baseline's (seed 4.8.3).
"""

from __future__ import annotations

import json

import pytest

from harness.cli import main
from harness.core.paths import REPO_ROOT


@pytest.mark.slow
def test_flown_delay_margins_meet_the_requirements(capsys) -> None:
    card = REPO_ROOT / "test_cards" / "airstar" / "case1.yaml"
    assert main(["sweep", str(card), "--delay-margin", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    base, adaptive = res["baseline"]["delay_margin_s"], res["adaptive"]["delay_margin_s"]
    print(f"flown delay margins: baseline {base:.3f} s, DF-MRAC + ALR {adaptive:.3f} s")
    assert base >= 0.12
    assert adaptive >= 0.9 * base
