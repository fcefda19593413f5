"""`harness study`: a small grid on a short card, checked against `harness run --json` and
`harness sweep --json` of the same gains, and the hostile grid inputs (one line, exit 2)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from harness.campaigns.study.grid import MAX_FLIGHTS, MAX_POINTS, Vary, grid, point_card
from harness.cards.loading import load_card
from harness.cli import main
from harness.core.errors import HarnessError
from harness.core.paths import REPO_ROOT

SHORT = REPO_ROOT / "test_cards" / "examples" / "short_doublet.yaml"
ENV = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
# coarse, to keep the default suite fast: 0.04 s resolution up to 0.3 s (a handful of probes)
SWEEP = ["--resolution", "0.04", "--max-delay", "0.3"]
SCALES = (1.0, 8.0)


def _harness(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.cli", *argv], env=ENV,
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("study")
    res = _harness("study", str(SHORT), "--vary",
                   f"adaptive.learning_rate_scale={','.join(map(str, SCALES))}",
                   "--delay-margin", str(SHORT), *SWEEP, "--workers", "1", "--out", str(out),
                   "--no-progress", "--json")
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout), out


def _card_with_gains(tmp: Path, scale: float) -> Path:
    """The short card as a file whose adaptive controller carries the point's gains."""
    from harness.flight.condition import prepare_condition

    card = load_card(SHORT)
    pc = point_card(card, prepare_condition(card), {"adaptive.learning_rate_scale": scale})
    data = yaml.safe_load(SHORT.read_text())
    data["controllers"] = [{"name": c.name, "law": c.law, "gains": dict(c.gains)}
                           for c in pc.controllers]
    path = tmp / f"short_x{scale:g}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_study_json_is_harness_run_and_sweep_of_the_same_gains(study, tmp_path):
    data, out = study
    assert [p["values"] for p in data["points"]] == [
        {"adaptive.learning_rate_scale": s} for s in SCALES]
    point = data["points"][1]  # scale 8: gains that are in no gain set
    card_file = _card_with_gains(tmp_path, SCALES[1])
    run = _harness("run", str(card_file), "--results", str(tmp_path / "r"), "--json",
                   "--no-progress", "--no-telemetry")  # over UDP to a ground subprocess
    assert run.returncode == 0, run.stderr
    runs = json.loads(run.stdout)["cards"][0]["runs"]
    got = point["cards"]["short-doublet"]
    for ctrl in ("baseline", "adaptive"):
        assert got[ctrl]["verdict"] == runs[ctrl]["verdict"] == "completed"
        assert got[ctrl]["rms_error"] == runs[ctrl]["metrics"]["rms_error"]  # bit-identical
    m_ad, m_base = runs["adaptive"]["metrics"], runs["baseline"]["metrics"]
    for a in "pqr":
        assert got["adaptive"]["ratio"][a] == m_ad["rms_error"][a] / m_base["rms_error"][a]
        assert got["adaptive"]["ref_ratio"][a] == (m_ad["rms_ref_error"][a]
                                                   / m_base["rms_ref_error"][a])
    assert got["baseline"]["ratio"] is None and got["baseline"]["ref_ratio"] is None
    sweep = _harness("sweep", str(card_file), "--delay-margin", *SWEEP, "--controllers",
                     "adaptive", "--workers", "1", "--no-progress", "--json")
    assert sweep.returncode == 0, sweep.stderr
    assert point["delay_margin_s"]["adaptive"] == json.loads(sweep.stdout)["adaptive"][
        "delay_margin_s"]
    # the learning rate costs margin on this card, and the baseline's is the same at each point
    assert point["delay_margin_s"]["adaptive"] < data["points"][0]["delay_margin_s"]["adaptive"]
    assert len({p["delay_margin_s"]["baseline"] for p in data["points"]}) == 1
    for name in ("table.md", "table.csv", "study.png", "report.html", "study.json"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "study.json").read_text()) == data
    rows = (out / "table.md").read_text().splitlines()
    assert len(rows) == 2 + len(SCALES) and rows[3].startswith("| 8 ")


def test_scale_one_flies_the_gain_set_as_it_is_and_a_rerun_flies_nothing(study):
    from harness.flight.condition import controller_design, prepare_condition

    card = load_card(SHORT)
    cond = prepare_condition(card)
    pc = point_card(card, cond, {"adaptive.learning_rate_scale": 1.0})
    spec = pc.controllers[1]
    flight = controller_design(cond, spec)["dfmrac"]
    assert spec.gains == {"gamma_kappa2": list(flight["gamma_kappa2"]),
                          "kappa12": flight["kappa12"], "kappa22": flight["kappa22"]}
    _, out = study
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}
    # 2 points: baseline flown once, adaptive twice, and 3 bisections (baseline once)
    assert len(stamps) == 6
    res = _harness("study", str(SHORT), "--vary", "adaptive.learning_rate_scale=8",
                   "--delay-margin", str(SHORT), *SWEEP, "--workers", "1", "--out", str(out),
                   "--no-progress")
    assert res.returncode == 0, res.stderr
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()} == stamps


HOSTILE = [
    (["--vary", "nope.kappa_m=1"], "no controller 'nope'"),
    (["--vary", "adaptive.nope=1"], "has no parameter 'nope'"),
    (["--vary", "baseline.learning_rate_scale=2"], "no learning rates"),
    (["--vary", "adaptive.omega1=0.5,1.5"], "eq 77"),
    (["--vary", "adaptive.tau_s=0.001"], "whole number"),
    (["--vary", "adaptive.kappa_m=nan"], "not a finite number"),
    (["--vary", "adaptive.kappa_m=inf"], "not a finite number"),
    (["--vary", "adaptive.kappa_m=1e300"], "not a finite number within"),
    (["--vary", "adaptive.learning_rate_scale=0"], "must be > 0"),
    (["--vary", "adaptive.learning_rate_scale=1e7"], "within"),
    (["--vary", "adaptive.kappa_m="], "empty"),
    (["--vary", "adaptive.kappa_m=1,,2"], "empty"),
    (["--vary", "adaptive.kappa_m=one"], "not a number"),
    (["--vary", "adaptive.kappa_m=1,1"], "twice"),
    (["--vary", "adaptive=1"], "expected CONTROLLER.PARAM"),
    ([], "say what to vary"),
    (["--vary", "adaptive.kappa_m=1", "--vary", "adaptive.kappa_m=2"], "given twice"),
    (["--vary", "adaptive.learning_rate_scale=1", "--vary", "adaptive.kappa12=0.1"],
     "vary one or the other"),
    (["--vary", "adaptive.kappa_m=" + ",".join(str(i) for i in range(11)),
      "--vary", "adaptive.tau_s=" + ",".join(f"{0.005 * (i + 1):g}" for i in range(11))],
     f"121 points, at most {MAX_POINTS}"),
    (["--vary", "adaptive.kappa_m=" + ",".join(str(i) for i in range(101))], "at most 100"),
    (["--vary", "adaptive.kappa_m=" + "1" * 5000], "longer than"),
    ([a for f in ("omega1", "tau_s", "xi11", "xi21", "kappa12", "kappa22", "tau1e_s",
                  "tau2e_s", "kappa_m") for a in ("--vary", f"adaptive.{f}=0.5")],
     "9 --vary options, at most 8"),
    (["--vary", "adaptive.kappa_m=1", "--reference", "nope"], "--reference"),
    (["--vary", "adaptive.kappa_m=1", "--delay-margin", str(SHORT), "--resolution", "0.001"],
     "--resolution"),
    (["--vary", "adaptive.kappa_m=1", "--delay-margin", str(SHORT), "--max-delay", "nan"],
     "--max-delay"),
    (["--vary", "adaptive.kappa_m=1", "--delay-margin", "/dev/null"], "/dev/null"),
    (["--vary", "adaptive.kappa_m=1", "--key", "/dev/null"], "signing key file /dev/null"),
    (["--vary", "adaptive.kappa_m=1", "--key", "/nonexistent/key"], "cannot read signing key"),
]


@pytest.mark.parametrize(("argv", "message"), HOSTILE, ids=[m for _, m in HOSTILE])
def test_hostile_grid_input_is_one_line_and_exit_2_before_anything_flies(
        argv, message, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["study", str(SHORT), *argv, "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and message in err[0], err
    assert not out.exists()  # nothing flown, no folder made


def test_an_out_that_is_a_file_is_one_line(tmp_path, capsys):
    out = tmp_path / "file"
    out.write_text("not a folder\n")
    rc = main(["study", str(SHORT), "--vary", "adaptive.kappa_m=1", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and str(out) in err[0], err
    assert out.read_text() == "not a folder\n"


def test_the_flight_cap_counts_points_cards_and_controllers():
    varies = [Vary("adaptive", "kappa_m", tuple(float(i) for i in range(100)))]
    assert len(grid(varies, 10, 2)) == 100  # 2,000 flights: at the cap
    with pytest.raises(HarnessError, match=f"2200 flights, at most {MAX_FLIGHTS}"):
        grid(varies, 11, 2)


def test_a_corrupt_result_in_the_study_folder_is_one_line(tmp_path, capsys):
    from harness.campaigns.campaign import CampaignStore
    from harness.campaigns.study.tasks import STUDY_IDENTITY

    store = CampaignStore(tmp_path, STUDY_IDENTITY)
    store.path("f-0123").write_bytes(b"\x00{garbage")
    rc = main(["study", str(SHORT), "--vary", "adaptive.kappa_m=1", "--out", str(tmp_path),
               "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "f-0123.json" in err[0], err


def test_study_on_an_existing_cluster_via_scheduler(study, tmp_path, capsys):
    """Worker processes of a cluster the study does not own fly the same numbers."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        rc = main(["study", str(SHORT), "--vary", "adaptive.learning_rate_scale=8",
                   "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "s"),
                   "--no-progress", "--json"])
        assert len(cluster.workers) == 1  # left running for its owner
    assert rc == 0
    got = json.loads(capsys.readouterr().out)["points"][0]
    assert got["cards"] == study[0]["points"][1]["cards"]
    assert got["delay_margin_s"] == {}


@pytest.mark.slow  # 12-20 s; the default run keeps "a rerun flies nothing"
def test_an_interrupted_study_keeps_its_results_and_a_rerun_flies_the_rest(tmp_path):
    import signal
    import time

    out = tmp_path / "s"
    cmd = [sys.executable, "-m", "harness.cli", "study", str(SHORT), "--vary",
           "adaptive.kappa_m=1,2,3", "--workers", "1", "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 300
    while not (out / "runs").exists() or not any((out / "runs").iterdir()):
        assert proc.poll() is None and time.monotonic() < deadline, "ended before SIGINT"
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}
    if proc.returncode == 0:  # the last flight landed before the signal: nothing to resume
        pytest.skip("the study ended before the signal arrived")
    assert proc.returncode == 130 and "harness: interrupted" in err.splitlines(), err
    assert 1 <= len(kept) < 4
    res = _harness(*cmd[3:])
    assert res.returncode == 0, res.stderr
    after = {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}
    assert len(after) == 4 and all(after[k] == v for k, v in kept.items())
