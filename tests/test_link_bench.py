"""`harness bench --json` flies the three legs and prints one object with the agreed keys."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from harness.core.paths import REPO_ROOT


def test_bench_json_has_the_three_rates_and_ratios():
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    out = subprocess.run(
        [sys.executable, "-m", "harness.cli", "bench", "--seconds", "0.25",
         "--json"], capture_output=True, text=True, env=env, timeout=300, cwd=REPO_ROOT,
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)  # exactly one JSON object on stdout
    for key in ("raw_steps_per_s", "in_process_steps_per_s", "link_steps_per_s",
                "link_pipelined_steps_per_s"):
        assert result[key] > 0, key
    assert result["frames"] == 50 and result["law"] == "dfmrac_alr"
    assert result["link_ratio"] == result["link_steps_per_s"] / result["raw_steps_per_s"]
