"""`harness bench NAME`: every leg runs with one tiny sample and reports its value, its
baseline measured in the same process and their ratio (no timing is asserted)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from harness.bench.entry import LEGS, run_legs
from harness.core.paths import REPO_ROOT

MINIMAL = REPO_ROOT / "test_cards" / "examples" / "minimal.yaml"
EXPECTED = {"jsbsim": ["jsbsim"], "law": ["law"], "card": ["card"], "suite": ["suite"],
            "link": ["link in-process strict", "link UDP strict", "link UDP pipelined"],
            "campaign": ["campaign"], "realtime": ["realtime"]}


# the legs that fly whole commands (a suite twice, a Dask cluster) in the opt-in run (-m slow)
WHOLE_COMMANDS = ("suite", "campaign")


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow)
                                  if n in WHOLE_COMMANDS else n for n in LEGS])
def test_each_leg_reports_value_baseline_and_ratio(name):
    legs = run_legs((name,), 1, 0.2, campaign_runs=2, cards=(MINIMAL,))
    assert [leg.name for leg in legs] == EXPECTED[name]
    for leg in legs:
        d = leg.to_dict()
        assert d["samples"] == 1
        for part in ("value", "baseline", "ratio"):
            s = d[part]
            assert s["min"] == s["median"] == s["max"]
            assert math.isfinite(s["median"]) and s["median"] > 0, (leg.name, part, s)
        assert d["ratio"]["median"] == pytest.approx(
            leg.ratios[0]) and len(leg.lines()) >= 4


def test_bench_json_names_the_machine_and_the_legs():
    out = subprocess.run([sys.executable, "-m", "harness", "bench", "jsbsim", "-n", "2",
                          "--seconds", "0.1", "--json"], capture_output=True, text=True,
                         cwd=REPO_ROOT, check=True).stdout
    data = json.loads(out)
    assert data["samples"] == 2 and data["machine"]["cores"] >= 1
    assert len(data["machine"]["loadavg"]) == 3 and data["machine"]["date"]
    (leg,) = data["legs"]
    assert leg["leg"] == "jsbsim" and leg["samples"] == 2
    assert leg["value"]["min"] <= leg["value"]["median"] <= leg["value"]["max"]


def test_the_law_leg_times_the_c_frame_when_it_is_built(monkeypatch):
    """The leg says which path it timed, and with the C frame built no frame of it falls back
    to the Python definition (rows of a column selection once did: the leg then timed
    `python_update` while flights ran the C frame)."""
    from controllers import kernels
    from controllers.adaptive import DFMRACLaw

    calls = []
    definition = DFMRACLaw.python_update
    monkeypatch.setattr(DFMRACLaw, "python_update",
                        lambda self, *a: calls.append(1) or definition(self, *a))
    (leg,) = run_legs(("law",), 1, 0.2)
    if kernels.KERNELS is None:
        assert leg.extra["law path"].startswith("the Python definition: ")
        return
    assert leg.extra["law path"] == "the C frame (controllers._kernels)"
    assert not calls, f"{len(calls)} frames of the law leg ran the Python definition"
