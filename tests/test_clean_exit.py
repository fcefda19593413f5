"""The exit is clean (issue 33): `harness replay` and `harness run`, run again and again as
processes of their own, exit 0 every time with nothing on stderr. A replay used to print
"bit-identical" and then abort at exit now and then (exit 134, "terminate called without an
active exception": an Arrow thread-pool thread alive at interpreter exit); Parquet is now
read and written without Arrow's pool. 3 replays in the default run, 100 of each with
-m slow."""

from __future__ import annotations

import pstats
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from harness.core.paths import REPO_ROOT
from harness.flight import record
from tests.cli_support import ENV

MINIMAL = REPO_ROOT / "test_cards" / "examples" / "minimal.yaml"


def _harness(*argv: object) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness", *map(str, argv)], env=ENV,
                          capture_output=True, text=True, timeout=300)


def _tiny_card(folder: Path) -> Path:
    data = yaml.safe_load(MINIMAL.read_text())
    data.update(duration_s=0.2, inputs={"q": [
        {"kind": "doublet", "start_s": 0.05, "width_s": 0.05, "amplitude_deg_s": 5.0}]})
    path = folder / "tiny.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _run(card: Path, results: Path) -> subprocess.CompletedProcess:
    return _harness("run", card, "--results", results, "--transport", "in_process",
                    "--jobs", "1", "--no-telemetry", "--no-progress")


@pytest.mark.parametrize("times", [3, pytest.param(100, marks=pytest.mark.slow)])
def test_replays_exit_0_every_time(tmp_path, times):
    card = _tiny_card(tmp_path)
    assert _run(card, tmp_path / "r").returncode == 0
    run = record.run_dir(tmp_path / "r", "example-minimal", "baseline")
    codes = []
    for i in range(times):
        proc = _harness("replay", run, "--results", tmp_path / f"again{i % 2}")
        codes.append((proc.returncode, proc.stderr.strip()[-200:]))
    assert codes == [(0, "")] * times, [c for c in codes if c != (0, "")]


@pytest.mark.slow
def test_tiny_runs_exit_0_every_time(tmp_path):
    card = _tiny_card(tmp_path)
    codes = []
    for i in range(100):
        proc = _run(card, tmp_path / f"r{i % 2}")
        codes.append((proc.returncode, proc.stderr.strip()[-200:]))
    assert codes == [(0, "")] * 100, [c for c in codes if c != (0, "")]


def test_a_profiler_gets_its_output(tmp_path):
    """`python -m cProfile -o FILE -m harness ...` writes FILE: under a profiler the exit goes
    through sys.exit (os._exit would end the process before cProfile writes)."""
    out = tmp_path / "validate.prof"
    proc = subprocess.run([sys.executable, "-m", "cProfile", "-o", out, "-m", "harness",
                           "validate", MINIMAL], env=ENV, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert any("validate" in func[2] for func in pstats.Stats(str(out)).stats)
