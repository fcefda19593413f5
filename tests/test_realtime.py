"""Real-time pacing (`harness run --realtime [--rate R]`, issue 23): frames released at
their wall-clock deadlines, the pacing recorded in each run's manifest and printed, and a
paced run's history bit-identical to the batch run's (wall time only paces)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from harness.flight.pacing import Pacer, describe

CARD = Path(__file__).parents[1] / "test_cards" / "examples" / "short_doublet.yaml"


def _harness(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.cli", *args], capture_output=True,
                          text=True, timeout=300)


_TELEMETRY_IDS = {1, 24, 30, 33, 74, 242, 245, 253}  # SYS_STATUS, GPS_RAW_INT, ATTITUDE...


def _tlog(path: Path) -> list[tuple[int, bytes]]:
    """(stamp us, MAVLink 2 packet) of every entry of a .tlog."""
    data, out, i = path.read_bytes(), [], 0
    while i < len(data):
        stamp = int.from_bytes(data[i:i + 8], "big")
        n = 12 + data[i + 9] + (13 if data[i + 10] & 1 else 0)
        out.append((stamp, data[i + 8:i + 8 + n]))
        i += 8 + n
    return out


def test_pacer_statistics_from_a_scripted_clock():
    """A clock that is always late by the scripted amount: the pacer never sleeps, and its
    statistics are those lateness values (ms) exactly."""
    late_s = [0.0, 0.001, 0.002, 0.0005, 0.006, 0.012, 0.0, 0.0001, 0.003, 0.0]
    period = 0.005
    ticks = iter([k * period + d for k, d in enumerate(late_s)])
    pacer = Pacer(period, 1.0, clock=lambda: next(ticks))
    for k in range(len(late_s)):
        pacer.wait(k)
    stats = pacer.stats()
    assert stats["frames"] == 10 and stats["rate"] == 1.0 and stats["period_ms"] == 5.0
    assert stats["lateness_ms"]["max"] == pytest.approx(12.0)
    assert stats["lateness_ms"]["p50"] == pytest.approx(0.75)
    assert stats["overruns"] == 2  # 6 and 12 ms: more than one 5 ms period late
    assert "2 overruns" in describe(stats)


def test_a_half_speed_pacer_waits_two_periods_per_frame():
    pacer = Pacer(0.005, 0.5)
    t0 = time.perf_counter()
    for k in range(21):
        pacer.wait(k)
    assert time.perf_counter() - t0 >= 20 * 0.010  # never early: a lower bound, not a timing
    assert pacer.stats()["period_ms"] == 10.0


@pytest.mark.parametrize("rate", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_rates_are_refused(rate):
    with pytest.raises(ValueError, match="finite number > 0"):
        Pacer(0.005, rate)


def test_harness_run_realtime_records_its_pacing_and_flies_the_batch_history(tmp_path):
    t0 = time.monotonic()
    paced = _harness("run", str(CARD), "--results", str(tmp_path / "paced"), "--realtime",
                     "--rate", "4", "--transport", "in_process", "--no-telemetry",
                     "--jobs", "1")
    wall = time.monotonic() - t0
    assert paced.returncode == 0, paced.stderr
    batch = _harness("run", str(CARD), "--results", str(tmp_path / "batch"), "--transport",
                     "in_process", "--no-telemetry")
    assert batch.returncode == 0, batch.stderr
    assert wall >= 2 * 4 / 4  # two 4 s runs at R = 4 (a lower bound)
    for run in ("baseline", "adaptive"):
        paced_m = json.loads((tmp_path / "paced" / "short-doublet" / run / "manifest.json")
                             .read_text())
        batch_m = json.loads((tmp_path / "batch" / "short-doublet" / run / "manifest.json")
                             .read_text())
        assert paced_m["history_sha256"] == batch_m["history_sha256"]  # wall time only paces
        assert "pacing" not in batch_m
        stats = paced_m["pacing"]
        assert stats["rate"] == 4 and stats["frames"] == 800 and stats["period_ms"] == 1.25
        assert set(stats["lateness_ms"]) == {"p50", "p99", "max"}
        assert 0 <= stats["lateness_ms"]["p50"] <= stats["lateness_ms"]["p99"] \
            <= stats["lateness_ms"]["max"]
        assert f"pacing short-doublet/{run}: R=4, 800 frames" in paced.stdout
        tlogs = [_tlog(tmp_path / side / "short-doublet" / run / "link.tlog")
                 for side in ("paced", "batch")]
        assert [s for s, _ in tlogs[0]] == [s for s, _ in tlogs[1]]  # sim time, fixed date
        telemetry = [[p for _, p in t if p[6] == 1 and p[7] in _TELEMETRY_IDS] for t in tlogs]
        assert telemetry[0] == telemetry[1] and len(telemetry[0]) > 100
    assert "pacing" not in batch.stdout


@pytest.mark.parametrize("args, says", [
    (["--rate", "2"], "--rate needs --realtime"),
    (["--realtime", "--rate", "0"], "expected a number in [0.0001, 100]"),
    (["--realtime", "--rate", "nan"], "expected a number in [0.0001, 100]"),
    (["--pilot", "--no-telemetry"], "--pilot needs a ground station"),
    (["--pilot", "--stick-max-rates", "40,20"], "expected P,Q,R"),
    (["--pilot", "--stick-deadband", "1.5"], "expected a fraction"),
    (["--knock-off-margin-s", "0.1"], "--knock-off-margin-s needs --realtime"),
    (["--realtime", "--knock-off-margin-s", "nan"], "expected a delay margin in seconds > 0"),
    (["--realtime", "--knock-off-margin-s", "-1"], "expected a delay margin in seconds > 0"),
    (["--realtime", "--knock-off-on", "floor"], "--knock-off-on needs --knock-off-margin-s"),
    (["--realtime", "--knock-off-margin-s", "0.1", "--knock-off-on", "mean"],
     "argument --knock-off-on: invalid choice: 'mean'"),
])
def test_bad_live_options_are_one_line_errors(tmp_path, capsys, args, says):
    from harness.cli import main

    try:
        code = main(["run", str(CARD), "--results", str(tmp_path / "r"), *args])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and says in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "r").exists()


def test_sigint_during_a_real_time_run_records_it_up_to_there(tmp_path):
    """Ctrl-C while a run waits for its deadlines: recorded 'interrupted' with its pacing, exit
    130, nothing left running (the pacer sleeps at most a frame period at a time)."""
    import signal

    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", "run", str(CARD), "--results",
         str(tmp_path / "r"), "--realtime", "--no-telemetry", "--transport", "in_process",
         "--jobs", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    staging = tmp_path  # the result set is built beside --results, the run in its folder
    while not list(staging.glob(".r.*.partial/short-doublet/.baseline.*.partial/design.json")):
        assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    time.sleep(1.5)  # inside the first run's 4 s of wall time
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    manifest = json.loads((tmp_path / "r" / "short-doublet" / "baseline" / "manifest.json")
                          .read_text())
    assert manifest["verdict"] == "interrupted"
    assert 0 < manifest["frames"] < 800 and manifest["pacing"]["frames"] >= manifest["frames"]
