"""Campaigns under attack (issue 24, item 7), with real processes and a real Dask scheduler:
a lock on --out, a scheduler that disappears mid-campaign, a scheduler that never speaks."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from harness.cli import main
from harness.core.paths import REPO_ROOT
from tests.cli_support import ENV, one_error_line

SHORT = REPO_ROOT / "test_cards" / "examples" / "short_doublet.yaml"
def test_a_campaign_folder_in_use_is_refused_with_the_pid(tmp_path, capsys):
    """A second campaign into the --out of one that is flying is refused before it reads or
    clears anything (the first one's scratch and results stay as they are)."""
    out = tmp_path / "camp"
    first = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", "campaign", str(SHORT), "--monte-carlo", "20",
         "--seed", "1", "--out", str(out), "--workers", "1", "--no-progress"],
        env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not list((out / "runs").glob("*.json")):
            assert first.poll() is None, first.communicate()[1]
            assert time.monotonic() < deadline, "the first campaign stored nothing in 120 s"
            time.sleep(0.02)
        scratch = sorted(p.name for p in (out / ".scratch").iterdir())
        code = main(["campaign", str(SHORT), "--monte-carlo", "1", "--seed", "1", "--out",
                     str(out), "--workers", "1", "--no-progress"])
        line = one_error_line(capsys, code)
        assert sorted(p.name for p in (out / ".scratch").iterdir()) == scratch
        assert first.poll() is None  # still flying: nothing of it was disturbed
    finally:
        os.killpg(first.pid, signal.SIGKILL)  # the campaign, its cluster and its worker
        first.wait(timeout=30)
    assert line == (f"harness: error: campaign folder {out} is in use by pid {first.pid} "
                    f"(another harness command); wait for it or choose another --out")


def test_a_scheduler_that_accepts_but_never_speaks_is_bounded(tmp_path, capsys):
    from harness.campaigns.cluster import SCHEDULER_ANSWER_S

    server = socket.create_server(("127.0.0.1", 0))
    accepted: list[socket.socket] = []
    hold_s = SCHEDULER_ANSWER_S + 60  # then it closes: the test is bounded even if we hang

    def silent_peer() -> None:
        while True:
            try:
                conn = server.accept()[0]
            except OSError:
                return
            accepted.append(conn)
            threading.Timer(hold_s, conn.close).start()

    threading.Thread(target=silent_peer, daemon=True).start()
    address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    start = time.monotonic()
    try:
        code = main(["campaign", str(SHORT), "--monte-carlo", "1", "--seed", "1", "--out",
                     str(tmp_path / "c"), "--scheduler", address, "--no-progress"])
    finally:
        for s in (*accepted, server):
            s.close()
    elapsed = time.monotonic() - start
    line = one_error_line(capsys, code)
    assert accepted, "the scheduler's port was never connected to"
    assert line == (f"harness: error: the Dask scheduler at {address} accepted the connection "
                    f"but sent nothing within {SCHEDULER_ANSWER_S:g} s (not a Dask scheduler, "
                    f"or a stalled one)")
    assert elapsed < SCHEDULER_ANSWER_S + 20, elapsed  # (trim and design come first)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_scheduler_that_disappears_ends_the_campaign_in_one_line(tmp_path):
    """A real `dask scheduler` and `dask worker`; the scheduler is SIGKILLed once two
    results are stored. One line says how many runs are done and that a rerun continues;
    the runs never flown are not failures; the summary counts what it holds; a rerun (on an
    embedded cluster) flies only the rest."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                              "127.0.0.1", "--port", str(port), "--no-dashboard"],
                             env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                               "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],
                              env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    out = tmp_path / "camp"
    cmd = [sys.executable, "-m", "harness.cli", "campaign", str(SHORT), "--monte-carlo", "2",
           "--seed", "3", "--out", str(out), "--no-progress"]
    try:
        campaign = subprocess.Popen(cmd + ["--scheduler", address], env=ENV, text=True,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        deadline = time.monotonic() + 180
        while len(list((out / "runs").glob("*.json"))) < 2:
            assert campaign.poll() is None, campaign.communicate()
            assert time.monotonic() < deadline, "no result stored in 180 s"
            time.sleep(0.02)
        sched.send_signal(signal.SIGKILL)
        stdout, stderr = campaign.communicate(timeout=120)
    finally:
        for proc in (sched, campaign):
            if proc.poll() is None:
                proc.kill()
        if worker.poll() is None:
            os.killpg(worker.pid, signal.SIGKILL)
        for proc in (sched, worker, campaign):
            proc.wait(timeout=30)
    done = len(list((out / "runs").glob("*.json")))
    lines = stderr.strip().splitlines()
    assert campaign.returncode == 2 and len(lines) == 1, (campaign.returncode, lines)
    assert lines[0] == (f"harness: error: the Dask scheduler at {address} disappeared: {done} "
                        f"of 4 run(s) are done and stored in {out} ({done} flown now); "
                        f"{4 - done} never flew (not failures): re-run the same command to "
                        f"fly them"), lines
    assert 2 <= done < 4
    held = len({p.name[:5] for p in (out / "runs").glob("*.json")})
    summary = stdout.split("\n", 1)[1] if stdout.startswith("Dask dashboard: ") else stdout
    assert summary.startswith(f"# Campaign short-doublet, {held} of 2 runs, seed 3\n"), stdout
    rerun = subprocess.run(cmd + ["--workers", "1"], env=ENV, capture_output=True, text=True,
                           timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert "\n# Campaign short-doublet, 2 runs, seed 3\n" in "\n" + rerun.stdout
    assert f"flew {4 - done} run(s), {done} already complete" in rerun.stdout


@pytest.mark.parametrize("address, reason", [
    ("tcp://127.0.0.1:99999", "Port out of range 0-65535"),
    ("tcp://[::1", "Invalid IPv6 URL"),
    ("tcp://127.0.0.1:x", "Port could not be cast to integer value as 'x'"),
    ("tcp://nonexistent.invalid:8786", ""),
])
def test_a_malformed_or_unknown_scheduler_address_is_one_line(address, reason):
    from harness.campaigns.cluster import check_scheduler_answers
    from harness.core.errors import HarnessError

    with pytest.raises(HarnessError) as err:
        check_scheduler_answers(address, 2.0)
    assert str(err.value).startswith(f"cannot reach the Dask scheduler at {address}: {reason}")
    assert "\n" not in str(err.value)


def test_a_refused_scheduler_port_is_one_line():
    from harness.campaigns.cluster import check_scheduler_answers
    from harness.core.errors import HarnessError

    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    with pytest.raises(HarnessError, match=f"^cannot reach the Dask scheduler at {address}: "
                                           f"Connection refused$"):
        check_scheduler_answers(address, 2.0)
