"""Campaigns on Dask: resumable after an interruption, no result lost to a dead worker."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from harness.campaigns.campaign import (
    CampaignStore,
    fly_run,
    plan,
    run_campaign,
    summary_table,
    write_results,
)
from harness.campaigns.cluster import close_client, make_client
from harness.cards.loading import load_card
from harness.core.errors import HarnessError
from harness.core.paths import REPO_ROOT

SHORT = REPO_ROOT / "test_cards" / "examples" / "short_doublet.yaml"


@pytest.fixture(scope="module")
def baseline_card():
    """The short card with the baseline only (every task is one 4 s flight)."""
    card = load_card(SHORT)
    return card.model_copy(update={"controllers": card.controllers[:1]})


@pytest.fixture(scope="module")
def cond(baseline_card):
    from harness.flight.condition import prepare_condition

    return prepare_condition(baseline_card)


def _stamps(folder: Path) -> dict[str, tuple[int, int]]:
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in (folder / "runs").glob("*.json")}


# 12-20 s; the default run keeps the lost-scheduler rerun of tests/test_campaign_hostile.py
@pytest.mark.slow
def test_interrupted_campaign_rerun_flies_only_the_missing_runs(tmp_path):
    out = tmp_path / "camp"
    cmd = [sys.executable, "-m", "harness.cli", "campaign", str(SHORT), "--monte-carlo", "5",
           "--seed", "5", "--workers", "1", "--out", str(out), "--no-progress"]
    tmp = tmp_path / "tmp"  # the system's temporary folder of the campaign's processes
    tmp.mkdir()
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "TMPDIR": str(tmp)}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not out.exists() or len(_stamps(out)) < 3:
            assert proc.poll() is None, "the campaign ended before it could be interrupted"
            assert time.monotonic() < deadline
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the CLI, its cluster and its worker
        proc.wait()
    before = _stamps(out)
    assert 3 <= len(before) < 10
    # killed mid-flight: its scratch is all inside --out (multiprocessing's own pymp-* folders
    # are Python's, removed at a normal exit); `--workers 1` flies in its thread, in-process:
    # no Dask spill space, no run files (the Dask route's below, with --dashboard)
    assert [p.name for p in tmp.iterdir() if not p.name.startswith("pymp-")] == []
    assert (out / ".scratch").is_dir()
    res = subprocess.run([*cmd, "--dashboard"], env=env, capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert any((out / ".scratch").iterdir())  # Dask's spill space: inside --out
    assert f"flew {10 - len(before)} run(s), {len(before)} already complete" in res.stdout
    assert "Dask dashboard: http://127.0.0.1:" in res.stdout  # its page: test_cli_conventions
    after = _stamps(out)
    assert len(after) == 10 and all(after[k] == v for k, v in before.items())
    rows = pd.read_parquet(out / "runs.parquet")
    assert len(rows) == 10 and set(rows["controller"]) == {"baseline", "adaptive"}
    assert sorted(rows["run"].unique()) == [0, 1, 2, 3, 4]
    again = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert "flew 0 run(s), 10 already complete" in again.stdout
    assert "Dask dashboard" not in again.stdout  # none unless asked for
    assert _stamps(out) == after


def test_a_killed_worker_loses_no_other_result(tmp_path, baseline_card, cond):
    client = make_client(2)
    try:
        client.wait_for_workers(2)
        pids = client.run(os.getpid)  # {worker address: pid}
        stored: list[dict] = []
        killed: list[int] = []

        def kill_one_worker(row: dict) -> None:
            stored.append(row)
            if len(stored) == 2 and not killed:
                killed.append(next(iter(pids.values())))
                os.kill(killed[0], signal.SIGKILL)

        out = run_campaign(baseline_card, cond, baseline_card.dispersions, 9, 8,
                           tmp_path / "camp", client, progress=False,
                           on_result=kill_one_worker)
    finally:
        close_client(client)
    assert killed and out.errors == {} and out.flown == 8
    keys = [r["run_id"] for r in stored]
    assert sorted(keys) == [f"{i:05d}-baseline" for i in range(8)]  # each stored once
    assert list(out.rows["run_id"]) == sorted(keys)
    # a run is reproducible on its own: run 3 flown again, alone, in this process
    task = plan(baseline_card, baseline_card.dispersions, 9, 8)[3]
    alone = fly_run(baseline_card, cond, baseline_card.dispersions, task)
    same = next(r for r in stored if r["run"] == 3)
    assert json.dumps(alone, sort_keys=True) == json.dumps(same, sort_keys=True)


def test_a_folder_of_another_campaign_is_refused(tmp_path, baseline_card):
    from harness.campaigns.campaign import identity

    CampaignStore(tmp_path, identity(baseline_card, baseline_card.dispersions, 1, "in_process"))
    with pytest.raises(HarnessError, match="holds another campaign"):
        CampaignStore(tmp_path, identity(baseline_card, baseline_card.dispersions, 2,
                                         "in_process"))


def test_summary_percentiles_and_failure_rate(tmp_path):
    rows = pd.DataFrame({
        "run": [0, 1, 2, 3, 0, 1, 2, 3], "controller": ["a"] * 4 + ["b"] * 4,
        "verdict": ["completed"] * 4 + ["completed", "knock-it-off:bank"] * 2,
        "rms_error.p": [1.0, 2.0, 3.0, 4.0, 1.0, 1.0, 1.0, 1.0]})
    for m in ("rms_error.q", "rms_error.r", "peak_error.p", "peak_error.q", "peak_error.r",
              "final_rms_error.p", "final_rms_error.q", "final_rms_error.r", "flown_s"):
        rows[m] = 1.0
    table = summary_table(rows).set_index(["controller", "metric"])
    assert table.loc[("a", "failure_rate"), "mean"] == 0.0
    assert table.loc[("b", "failure_rate"), "mean"] == 0.5
    assert table.loc[("a", "rms_error.p"), "p50"] == 2.5
    assert table.loc[("a", "rms_error.p"), "max"] == 4.0
    paths = write_results(rows, tmp_path, "t")
    assert all(p.stat().st_size > 0 for p in paths.values())
    assert "| b | failure_rate | 4 | 0.5 |" in paths["markdown"].read_text()


def test_cli_errors_are_one_line(tmp_path):
    from harness.cli import main

    bad = tmp_path / "d.yaml"
    bad.write_text("dispersions: {damage_scale: {dist: uniform, low: 1}}\n")
    case1 = REPO_ROOT / "test_cards" / "airstar" / "case1.yaml"
    assert main(["campaign", str(case1), "--monte-carlo", "2", "--seed", "1"]) == 2
    assert main(["campaign", str(SHORT), "--monte-carlo", "2", "--seed", "1",
                 "--dispersions", str(bad)]) == 2
    assert main(["sweep", str(SHORT)]) == 2
    assert main(["sweep", str(SHORT), "--delay-margin", "--controllers", "nope"]) == 2


def test_campaign_on_an_existing_cluster_via_scheduler(tmp_path, capsys):
    from distributed import LocalCluster

    from harness.cli import main

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        rc = main(["campaign", str(SHORT), "--monte-carlo", "1", "--seed", "2",
                   "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "c"),
                   "--no-progress", "--histories"])
        assert len(cluster.workers) == 1  # the cluster is left running for its owner
    assert rc == 0
    assert "flew 2 run(s), 0 already complete" in capsys.readouterr().out
    assert len(pd.read_parquet(tmp_path / "c" / "runs.parquet")) == 2
    kept = sorted(p.parent.name for p in (tmp_path / "c" / "histories").rglob("manifest.json"))
    assert kept == ["adaptive", "baseline"]  # --histories: every run recorded



def test_a_corrupt_campaign_or_run_file_is_one_line(tmp_path):
    """Both are refused before any cluster starts, naming the file (exit 2)."""
    from harness.campaigns.campaign import identity

    card = load_card(SHORT)
    cmd = [sys.executable, "-m", "harness.cli", "campaign", str(SHORT), "--monte-carlo", "1",
           "--seed", "4", "--out", str(tmp_path), "--no-progress"]
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    store = CampaignStore(tmp_path, identity(card, card.dispersions, 4, "in_process"))
    store.path("00000-baseline").write_bytes(b"\x00\x01{garbage")
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    assert "campaign run file" in lines[0] and "00000-baseline.json" in lines[0]
    store.path("00000-baseline").write_text('{"run_id": "00000-adaptive"}')
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "delete it to fly that run again" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    (tmp_path / "campaign.json").write_text('{"card_id": ')
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and "campaign.json" in lines[0], res.stderr


def test_an_unrecorded_run_gives_the_recorded_runs_row_and_writes_nothing(tmp_path,
                                                                         baseline_card, cond):
    """A campaign skips the record (Parquet, tlog, manifest, replay) unless it keeps
    histories; its result row is the same either way, and a kept history is a full record."""
    from harness.flight import record

    task = plan(baseline_card, baseline_card.dispersions, 9, 2)[1]
    cwd_before = set(Path.cwd().iterdir())
    row = fly_run(baseline_card, cond, baseline_card.dispersions, task)
    assert set(Path.cwd().iterdir()) == cwd_before
    kept = fly_run(baseline_card, cond, baseline_card.dispersions, task,
                   histories=tmp_path / "histories")
    assert json.dumps(row, sort_keys=True) == json.dumps(kept, sort_keys=True)
    folder = record.run_dir(tmp_path / "histories" / "00001", baseline_card.id, task.controller)
    manifest, history = record.read_run(folder)  # hash-checked
    assert (folder / "link.tlog").stat().st_size > 0 and "q_ref" in history
    assert manifest["frames"] == len(history) == 800


def test_one_worker_is_a_thread_of_this_process_and_more_are_processes():
    for workers, here in ((1, True), (2, False)):
        client = make_client(workers)
        try:
            client.wait_for_workers(workers)
            pids = set(client.run(os.getpid).values())
        finally:
            close_client(client)
        assert (pids == {os.getpid()}) is here and len(pids) == (1 if here else 2)


def test_without_a_client_the_runs_fly_in_this_thread_as_on_dask(tmp_path, baseline_card,
                                                                  cond):
    """`harness campaign --workers 1`'s route: the same result files as a 1-worker cluster's."""
    here = run_campaign(baseline_card, cond, baseline_card.dispersions, 4, 3, tmp_path / "a",
                        None, progress=False)
    client = make_client(1, dashboard=False)
    try:
        on_dask = run_campaign(baseline_card, cond, baseline_card.dispersions, 4, 3,
                               tmp_path / "b", client, progress=False)
    finally:
        close_client(client)
    assert (here.flown, here.errors) == (3, {}) and (on_dask.flown, on_dask.errors) == (3, {})
    pd.testing.assert_frame_equal(here.rows, on_dask.rows)
    files = sorted(p.name for p in (tmp_path / "a" / "runs").glob("*.json"))
    assert files == sorted(p.name for p in (tmp_path / "b" / "runs").glob("*.json"))
    for name in files:
        assert (tmp_path / "a" / "runs" / name).read_bytes() == \
            (tmp_path / "b" / "runs" / name).read_bytes()


@pytest.mark.parametrize("histories", [False, True], ids=["unrecorded", "histories"])
def test_a_stop_inside_a_run_in_this_thread_ends_the_campaign_and_stores_no_half_run(
        tmp_path, baseline_card, cond, histories):
    from harness.core import interrupt

    def stop_after_the_first(row: dict) -> None:
        interrupt.request(signal.SIGINT)  # the next run's first frame sees it

    try:
        with pytest.raises(KeyboardInterrupt):
            run_campaign(baseline_card, cond, baseline_card.dispersions, 4, 3, tmp_path / "c",
                         None, progress=False, on_result=stop_after_the_first,
                         histories=histories)
    finally:
        interrupt._received.clear()
    stored = [json.loads(p.read_text()) for p in (tmp_path / "c" / "runs").glob("*.json")]
    assert [r["verdict"] for r in stored] == ["completed"]


def test_one_worker_campaign_command_does_not_import_dask(tmp_path):
    code = ("import sys; from harness.cli import main; "
            f"rc = main(['campaign', {str(SHORT)!r}, '--monte-carlo', '1', '--seed', '1', "
            f"'--workers', '1', '--out', {str(tmp_path / 'd')!r}, '--no-progress']); "
            "print(rc, 'distributed' in sys.modules)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, env={**os.environ, "PYTHONPATH": str(REPO_ROOT)})
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines()[-1] == "0 False"
    assert len(list((tmp_path / "d" / "runs").glob("*.json"))) == 2
