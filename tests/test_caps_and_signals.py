"""Hangs and tracebacks (issue 33): every count a user gives has a cap (one line, exit 2,
stated in --help), every --rate is one line past its bounds, and a signal stops a slowly
paced run at once, named as the signal it was. Real `harness` processes, real signals."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from harness.cli import main
from harness.commands import MAX_CAMPAIGN_RUNS, MAX_PROCESSES
from harness.core.paths import REPO_ROOT
from harness.flight import record
from tests.cli_support import ENV

SHORT = REPO_ROOT / "test_cards" / "examples" / "short_doublet.yaml"
MINIMAL = REPO_ROOT / "test_cards" / "examples" / "minimal.yaml"


def harness(*argv: object, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness", *map(str, argv)], env=ENV,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("argv", [
    ["campaign", SHORT, "--seed", "1", "--monte-carlo", str(MAX_CAMPAIGN_RUNS + 1)],
    ["campaign", SHORT, "--seed", "1", "--monte-carlo", "100000000"],
    ["campaign", SHORT, "--seed", "1", "--monte-carlo", "1", "--workers",
     str(MAX_PROCESSES + 1)],
    ["run", MINIMAL, "--jobs", str(MAX_PROCESSES + 1)],
    ["reproduce", "--jobs", str(MAX_PROCESSES + 1)],
    ["bench", "--repeat", "1000000"],
])
def test_a_count_past_its_cap_is_one_line_exit_2(argv, tmp_path, capsys, monkeypatch):
    """In this process (a parse error's exit from the command itself: the --rate test)."""
    monkeypatch.chdir(tmp_path)
    option, value = argv[-2], argv[-1]
    with pytest.raises(SystemExit) as helped:  # the cap is stated where the option is
        main([argv[0], "--help"])
    out = capsys.readouterr().out
    assert helped.value.code == 0 and option in out
    cap = str(MAX_CAMPAIGN_RUNS if option == "--monte-carlo" else
              1000 if option == "--repeat" else MAX_PROCESSES)
    assert cap in out.replace(",", ""), out
    with pytest.raises(SystemExit) as stop:
        main([str(a) for a in argv])
    lines = capsys.readouterr().err.strip().splitlines()
    assert stop.value.code == 2 and len(lines) == 1, lines
    assert "expected a whole number in [1, " in lines[0], lines
    assert value in lines[0] and not list(tmp_path.iterdir())


RATE_ARGS = ("--realtime", "--results", "r", "--no-telemetry", "--transport", "in_process")


def test_a_rate_out_of_bounds_is_one_line_exit_2_from_the_command(tmp_path):
    proc = harness("run", MINIMAL, "--rate=nan", *RATE_ARGS, timeout=60)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "argument --rate: expected a number in [0.0001, 100]" in lines[0], lines


@pytest.mark.parametrize("rate", ["1e-300", "0", "-1", "1e400", "inf", "-inf", "101", "5e-5"])
def test_any_rate_out_of_bounds_is_one_line_exit_2(rate, tmp_path, capsys, monkeypatch):
    """The same parse in this process (the command's own exit above), for every kind of bad
    number."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as stop:
        main(["run", str(MINIMAL), f"--rate={rate}", *RATE_ARGS])
    lines = capsys.readouterr().err.strip().splitlines()
    assert stop.value.code == 2 and len(lines) == 1, lines
    assert "argument --rate: expected a number in [0.0001, 100]" in lines[0], lines
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_stops_a_slowly_paced_run_at_once_named_as_it_was(signum, tmp_path):
    """--rate 1e-4: a frame every 50 s. The signal, sent once the run is flying, ends it in
    its wait: exit 130, the run recorded as interrupted by that signal."""
    results = tmp_path / "r"
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness", "run", str(MINIMAL), "--results", str(results),
         "--transport", "in_process", "--no-telemetry", "--no-progress", "--realtime",
         "--rate", "1e-4"], env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob(".r.*.partial/*/.baseline.*.partial")):
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.1)
        time.sleep(2.0)  # inside the first frames' waits
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=30)  # a frame's wait is 50 s: it did not end it
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    name = signal.Signals(signum).name
    assert f"by {name}" in err and ".partial" not in err, err
    manifest, _ = record.read_run(record.run_dir(results, "example-minimal", "baseline"))
    assert manifest["verdict"] == "interrupted" and name in manifest["verdict_detail"], manifest
