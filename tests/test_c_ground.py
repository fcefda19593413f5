"""A second, independent ground program (C, ground_c/) flies a card over UDP through
`harness run --ground attach:udp:HOST:PORT`, against the Python ground process with the same
law (the baseline LQR-PI): the same history up to float32 rounding.

Stated tolerance: every surface command within one float32 ulp of the Python ground's (the
wire carries float32; both grounds compute in float64 from the same float32 frames, so they
can differ only where a float64 difference of ~1e-16 moves a float32 rounding), and the
aircraft states within 1e-6 (SI, rad) over the flight. What was measured: bit-identical.
"""

from __future__ import annotations

import os
import selectors
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.aircraft.sim import SEGMENTS
from harness.core.paths import REPO_ROOT
from harness.flight import record

SOURCE = REPO_ROOT / "ground_c" / "airstar_ground.c"
BINARY = REPO_ROOT / "build" / "ground_c" / "airstar_ground"

CARD = """
id: c-ground
title: "C ground program against the Python ground: AirSTAR case 1 pitch doublet, 6 s"
objective: "The link protocol has a second implementation that gives the same history."
source: "test_cards/airstar/case1.yaml, first doublet, baseline law only"
condition: {alt_ft: 800, alpha_deg: 3.0}
controllers:
  - {name: baseline, law: baseline}
duration_s: 6
inputs:
  q:
    - {kind: doublet, start_s: 1.0, width_s: 1.0, amplitude_deg_s: 10.0}
environment:
  seed: 4801
  turbulence: {intensity: light, model: jsbsim}
"""


@pytest.fixture(scope="module")
def c_ground() -> Path:
    """The binary .ci/run builds (ground_c/build.sh); rebuilt here when missing or stale."""
    if not BINARY.exists() or BINARY.stat().st_mtime < SOURCE.stat().st_mtime:
        subprocess.run([str(REPO_ROOT / "ground_c" / "build.sh")], check=True,
                       capture_output=True, timeout=300, env={"PYTHON": sys.executable,
                                                              "PATH": "/usr/bin:/bin"})
    return BINARY


class CGround:
    """The C ground as a process the harness did not start (it attaches to it)."""

    def __init__(self, binary: Path, design: Path) -> None:
        self.proc = subprocess.Popen(
            [str(binary), "--design", str(design), "--listen", "udp:127.0.0.1:0",
             "--idle-timeout", "60"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stdout, selectors.EVENT_READ)
        assert sel.select(10.0), "the C ground did not start"
        banner = self.proc.stdout.readline().strip()
        assert banner.startswith("ground: law baseline-c listening on udp:127.0.0.1:"), banner
        self.port = int(banner.rsplit(":", 1)[1])

    def finish(self) -> tuple[int, str]:
        try:
            code = self.proc.wait(10.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait()
        err = self.proc.stderr.read()
        self.proc.stdout.close()
        self.proc.stderr.close()
        return code, err


def _send_garbage(port: int) -> None:
    """Datagrams no aircraft sends: random bytes, a 60 kB datagram, a MAVLink 2 frame with a
    bad checksum, an empty one."""
    rng = np.random.default_rng(14)
    frame = bytearray([0xFD, 9, 0, 0, 0, 1, 1, 0, 0, 0]) + bytes(9) + b"\x00\x00"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for data in (rng.bytes(300), rng.bytes(60000), bytes(frame), b""):
            s.sendto(data, ("127.0.0.1", port))


def _history(results: Path, card_id: str = "c-ground") -> tuple[dict, pd.DataFrame]:
    return record.read_run(record.run_dir(results, card_id, "baseline"))


@pytest.fixture(scope="module")
def python_ground_run(tmp_path_factory) -> tuple[Path, list[str]]:
    """The card flown with the Python ground: (its results folder, the `harness run` argv)."""
    tmp = tmp_path_factory.mktemp("c_ground")
    card = tmp / "c_ground.yaml"
    card.write_text(CARD)
    harness = [sys.executable, "-m", "harness.cli", "run", str(card), "--jobs", "1"]
    py = subprocess.run([*harness, "--results", str(tmp / "py")], capture_output=True,
                        text=True, timeout=600)
    assert py.returncode == 0, py.stderr
    return tmp / "py", harness


def _same_commands_as_python(results: Path, python_results: Path,
                             card_id: str = "c-ground") -> dict:
    """The run's manifest, after checking its commands against the Python ground's (one
    float32 ulp each, and the same for the Python law's replay on the frames it received)."""
    m_py, h_py = _history(python_results)
    m_c, h_c = _history(results, card_id)
    assert m_c["verdict"] == m_py["verdict"] == "completed"
    assert len(h_c) == len(h_py) == 1200
    cmd_cols = [f"{seg}_cmd" for seg in SEGMENTS]
    cmd_py = h_py[cmd_cols].to_numpy(np.float32)
    cmd_c = h_c[cmd_cols].to_numpy(np.float32)
    ulp = np.spacing(np.abs(cmd_py))
    assert np.all(np.abs(cmd_c - cmd_py) <= ulp)          # one float32 ulp per command
    assert m_c["replay_max_abs_diff_rad"] <= float(ulp.max())
    states = ["p", "q", "r", "alpha", "beta", "V", "u", "v", "w", "phi", "theta", "psi"]
    np.testing.assert_allclose(h_c[states].to_numpy(), h_py[states].to_numpy(), rtol=0,
                               atol=1e-6)
    return m_c


def test_c_ground_launched_per_run_flies_like_the_python_ground(c_ground, python_ground_run,
                                                                 tmp_path):
    """`--ground launch:CMD`: the harness starts the C ground for each run with the run's
    design ({design}) and reads its port from its banner; two cards at once (--jobs 2), each
    with its own C ground."""
    python_results, _ = python_ground_run
    twin = tmp_path / "twin.yaml"  # the same card under another id
    twin.write_text(CARD.replace("id: c-ground", "id: c-ground-twin"))
    card = tmp_path / "c_ground.yaml"
    card.write_text(CARD)
    launch = f"launch:{c_ground} --design {{design}} --listen udp:127.0.0.1:0"
    c = subprocess.run([sys.executable, "-m", "harness.cli", "run", str(card), str(twin),
                        "--jobs", "2", "--results", str(tmp_path / "r"), "--ground", launch],
                       capture_output=True, text=True, timeout=600)
    assert c.returncode == 0, c.stderr
    for card_id in ("c-ground", "c-ground-twin"):
        manifest = _same_commands_as_python(tmp_path / "r", python_results, card_id)
        assert manifest["ground"] == launch


@pytest.mark.parametrize("after, launched", [
    ("--keep-serving", 1),          # serves the next session too
    ("", 2),                        # exits after its session
    ("; sleep 30", 2),              # exits, its wrapper stays: the next session goes unanswered
])
def test_a_job_slot_keeps_a_launched_ground_while_it_keeps_serving(c_ground, python_ground_run,
                                                                   tmp_path, after, launched):
    """Two cards on one design through one job slot: a launched program that keeps running
    after its session (the C ground with --keep-serving) is launched once and serves both
    runs, each in its own session; one that exits after its session is launched per run, as
    is one whose process stays but no longer answers (the kept one is stopped, the run's
    session started on a new launch), and any with --ground-per-run. Every run flies like the
    Python ground."""
    python_results, _ = python_ground_run
    launches = tmp_path / "launches"
    paths = []
    for i in range(2):
        paths.append(tmp_path / f"c_ground_{i}.yaml")
        paths[-1].write_text(CARD.replace("id: c-ground", f"id: c-ground-{i}"))
    program = f'{c_ground} --design "$0" --listen udp:127.0.0.1:0'
    if after.startswith("--"):
        program = f"exec {program} {after}"
    else:
        program += after
    launch = f"launch:sh -c 'echo launched >> {launches}; {program}' {{design}}"
    per_run = [(("--ground-per-run",), 2)] if launched == 1 else []
    for extra, expected in [((), launched), *per_run]:
        launches.write_text("")
        out = subprocess.run([sys.executable, "-m", "harness.cli", "run", *map(str, paths),
                              "--jobs", "1", "--results", str(tmp_path / "r"), "--ground",
                              launch, "--no-telemetry", *extra],
                             capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, out.stderr
        assert launches.read_text().count("launched") == expected, extra
        for i in range(2):
            manifest = _same_commands_as_python(tmp_path / "r", python_results,
                                                f"c-ground-{i}")
            assert manifest["ground"] == launch


def test_a_launched_ground_that_fails_to_start_aborts_its_run_with_its_message(tmp_path):
    card = tmp_path / "c_ground.yaml"
    card.write_text(CARD)
    broken = "launch:sh -c 'echo no design for {law} >&2; exit 3'"
    out = subprocess.run([sys.executable, "-m", "harness.cli", "run", str(card), "--results",
                          str(tmp_path / "r"), "--ground", broken],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 1, out.stderr
    manifest, _ = record.read_run(record.run_dir(tmp_path / "r", "c-ground", "baseline"))
    assert manifest["verdict"] == "aborted"
    assert manifest["verdict_detail"].endswith(
        "ground process failed to start: no design for baseline"), manifest["verdict_detail"]


@pytest.mark.parametrize("ground, msg", [
    ("launch:", "no command"),
    ("launch:'unclosed {design}", "No closing quotation"),
    ("launch:/nonexistent/ground --design {design}", "no program '/nonexistent/ground'"),
    ("launch:ground\x07", "printable characters"),
    ("launch:" + "x" * 5000, "at most 4096 printable characters"),
    ("exec:ground", "expected attach:udp:HOST:PORT or launch:COMMAND"),
    ("attach:udp:127.0.0.1:99999", "port"),
])
def test_bad_ground_options_are_one_line_errors(ground, msg, tmp_path, capsys):
    from harness.cli import main

    card = tmp_path / "c_ground.yaml"
    card.write_text(CARD)
    assert main(["run", str(card), "--results", str(tmp_path / "r"), "--ground", ground]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and msg in err[0], err
    assert not (tmp_path / "r").exists()


def test_c_ground_flies_a_card_like_the_python_ground(c_ground, python_ground_run, tmp_path):
    python_results, harness = python_ground_run
    design = record.run_dir(python_results, "c-ground", "baseline") / "design.json"
    ground = CGround(c_ground, design)
    _send_garbage(ground.port)  # hostile datagrams first: ignored, the session still flies
    c = subprocess.run([*harness, "--results", str(tmp_path / "c"),
                        "--ground", f"attach:udp:127.0.0.1:{ground.port}"],
                       capture_output=True, text=True, timeout=600)
    code, err = ground.finish()
    assert c.returncode == 0, c.stderr
    assert code == 0 and "link closed by the aircraft; 1200 frames" in err, err
    manifest = _same_commands_as_python(tmp_path / "c", python_results)
    assert manifest["ground"] == f"attach:udp:127.0.0.1:{ground.port}"


def test_a_chatty_launched_ground_does_not_stall_on_a_full_pipe(tmp_path):
    """A launched program may log as much as it likes on stdout and stderr after its banner:
    the harness reads both as they come, and keeps the last stderr line."""
    import time

    from harness.ground.process import GroundProcess

    done = tmp_path / "done"
    script = ("import sys, time; print('x listening on udp:127.0.0.1:9', flush=True); "
              "[(sys.stdout.write('o' * 999 + '\\n'), sys.stderr.write('e' * 999 + '\\n')) "
              f"for _ in range(400)]; sys.stderr.write('last words\\n'); sys.stderr.flush(); "
              f"open({str(done)!r}, 'w').close(); time.sleep(60)")
    proc = GroundProcess("any", tmp_path / "design.json", command=[sys.executable, "-c", script])
    deadline = time.monotonic() + 30
    while not done.exists():  # 400 kB on each pipe: a 64 kB pipe nobody read would stall it
        assert time.monotonic() < deadline, "the launched program stalled on a full pipe"
        time.sleep(0.05)
    assert proc.address == ("127.0.0.1", 9)
    proc.terminate()
    assert proc.last_message == "last words"


def _run_card(tmp_path: Path, ground: str, *args: str, card_text: str = CARD):
    card = tmp_path / "c_ground.yaml"
    card.write_text(card_text)
    return subprocess.run([sys.executable, "-m", "harness.cli", "run", str(card), "--results",
                           str(tmp_path / "r"), "--no-telemetry", "--ground", ground, *args],
                          capture_output=True, text=True, timeout=600)


def _aborted(tmp_path: Path, out) -> tuple[dict, pd.DataFrame]:
    """The run's manifest and history after `harness run` ended it `aborted` (exit 1)."""
    assert out.returncode == 1, out.stderr
    assert out.stderr.strip().splitlines()[-1].startswith(
        "harness: error: 1 run(s) did not complete: c-ground/baseline aborted")
    manifest, history = _history(tmp_path / "r")
    assert manifest["verdict"] == "aborted" and "\n" not in manifest["verdict_detail"]
    return manifest, history


@pytest.mark.slow  # ~25 s; the same with the stand-in law flies fast in test_link_peers.py
def test_a_python_ground_hosting_another_law_aborts_the_run_before_frame_0(python_ground_run,
                                                                         tmp_path):
    """Issue 19.3: `harness ground --law dfmrac_alr` attached for a card's baseline."""
    design = record.run_dir(python_ground_run[0], "c-ground", "baseline") / "design.json"
    from harness.ground.process import GroundProcess

    ground = GroundProcess("dfmrac_alr", design, extra_args=("--keep-serving",))
    try:
        out = _run_card(tmp_path, f"attach:udp:127.0.0.1:{ground.address[1]}")
    finally:
        ground.terminate()
    manifest, history = _aborted(tmp_path, out)
    assert manifest["verdict_detail"] == ("aborted at t=0.000 s: the ground hosts law "
                                          "'dfmrac_alr', not the run's 'baseline'; not flown")
    assert len(history) == 0
    assert manifest["ground_declared"]["law"] == "dfmrac_alr"


@pytest.mark.parametrize("how, says", [
    ("attach", "the ground hosts law 'baseline', not the run's 'dfmrac_alr'; not flown"),
    ("launch", "ground process failed to start: airstar_ground: error: law 'dfmrac_alr' is "
               "not hosted here: this program hosts only 'baseline' (the LQR-PI of eqs 2, "
               "146)"),
])
def test_the_c_ground_flies_no_law_but_its_own(c_ground, python_ground_run, tmp_path, how,
                                               says):
    """Issue 19.3: the card's controller flown with another law (--law baseline=dfmrac_alr)
    against the C ground: attached, it declares 'baseline' and the run aborts before frame
    0; launched with --law {law}, it refuses the law itself (exit 2, one line)."""
    design = record.run_dir(python_ground_run[0], "c-ground", "baseline") / "design.json"
    if how == "attach":
        ground = CGround(c_ground, design)
        out = _run_card(tmp_path, f"attach:udp:127.0.0.1:{ground.port}",
                        "--law", "baseline=dfmrac_alr")
        ground.proc.kill()
        ground.finish()
    else:
        out = _run_card(tmp_path, f"launch:{c_ground} --law {{law}} --params {{params}} "
                                  f"--design {{design}} --listen udp:127.0.0.1:0",
                        "--law", "baseline=dfmrac_alr")
    manifest, history = _aborted(tmp_path, out)
    assert manifest["verdict_detail"] == f"aborted at t=0.000 s: {says}"
    assert len(history) == 0


@pytest.mark.slow  # ~15 s more harness run; the law check flies in the default run above
def test_the_c_ground_declares_the_digest_of_its_design(c_ground, python_ground_run, tmp_path):
    """Issue 19.3: the C ground on another design file (here: the run's, with one more
    newline) is not the run's law; its declaration is in the manifest."""
    import hashlib

    design = tmp_path / "design.json"
    design.write_bytes((record.run_dir(python_ground_run[0], "c-ground", "baseline")
                        / "design.json").read_bytes() + b"\n")
    ground = CGround(c_ground, design)
    out = _run_card(tmp_path, f"attach:udp:127.0.0.1:{ground.port}")
    ground.proc.kill()
    ground.finish()
    manifest, _ = _aborted(tmp_path, out)
    assert "the ground hosts law 'baseline' with another design (sha256 " in \
        manifest["verdict_detail"]
    assert manifest["ground_declared"] == {
        "law": "baseline", "design_sha256": hashlib.sha256(design.read_bytes()).hexdigest(),
        "params_sha256": hashlib.sha256(b"{}").hexdigest()}


@pytest.mark.parametrize("args, says", [
    (["--law", "dfmrac_alr"], "law 'dfmrac_alr' is not hosted here"),
    (["--params", '{"gamma": 2}'], "law 'baseline' takes no parameters"),
])
def test_the_c_ground_refuses_what_it_does_not_host(c_ground, python_ground_run, args, says):
    design = record.run_dir(python_ground_run[0], "c-ground", "baseline") / "design.json"
    out = subprocess.run([str(c_ground), "--design", str(design), *args], capture_output=True,
                         text=True, timeout=30)
    assert out.returncode == 2 and out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("airstar_ground: error: ") and says in lines[0]


def _connected_to(port: int) -> bool:
    """A UDP socket of this machine is connected to 127.0.0.1:`port` (/proc/net/udp)."""
    remote = f"0100007F:{port:04X}"
    lines = Path("/proc/net/udp").read_text().splitlines()[1:]
    return any(line.split()[2] == remote for line in lines)


@pytest.mark.slow  # ~20 s; the Python ground's rule is tested fast in test_link_peers.py
def test_a_session_start_from_another_port_cannot_take_over_the_c_ground(
        c_ground, python_ground_run, tmp_path):
    """Issue 24.2, the C ground: once the run's aircraft has its session (its socket is
    connected to the ground), a flood of session starts with another id from another port
    is answered busy, never accepted, and the run flies as with the Python ground."""
    from pymavlink.dialects.v20.ardupilotmega import (
        MAV_RESULT_ACCEPTED,
        MAV_RESULT_TEMPORARILY_REJECTED,
    )

    from harness.link import mavlink2 as wire
    from tests.link_support import Flood, acks_in, session_start

    python_results, harness = python_ground_run
    design = record.run_dir(python_results, "c-ground", "baseline") / "design.json"
    ground = CGround(c_ground, design)
    run = subprocess.Popen([*harness, "--results", str(tmp_path / "c"), "--ground",
                            f"attach:udp:127.0.0.1:{ground.port}"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not _connected_to(ground.port):
        assert time.monotonic() < deadline and run.poll() is None, run.stderr.read()
        time.sleep(0.005)
    time.sleep(0.2)  # its session start has been answered long since
    attacker = Flood(("127.0.0.1", ground.port), lambda: session_start(4242, wire.Packer(1, 1)))
    try:
        _, stderr = run.communicate(timeout=600)
    finally:
        attacker.stop()
    code, err = ground.finish()
    assert run.returncode == 0, stderr
    assert code == 0 and "link closed by the aircraft; 1200 frames" in err, err
    _same_commands_as_python(tmp_path / "c", python_results)
    acks = acks_in(attacker.replies)
    assert acks.count((MAV_RESULT_TEMPORARILY_REJECTED, 4242)) > 20
    assert (MAV_RESULT_ACCEPTED, 4242) not in acks


@pytest.mark.slow  # ~20 s; key mismatches are tested fast in test_link_peers.py
def test_a_signed_run_against_the_unsigned_c_ground_is_a_key_mismatch(c_ground, tmp_path):
    """Issue 24.4: the C ground does not sign; `--key` makes that a key mismatch, not a
    link loss."""
    key = tmp_path / "link.key"
    key.write_text("correct horse battery staple\n")
    key.chmod(0o600)  # a signing key is private
    out = _run_card(tmp_path, f"launch:{c_ground} --design {{design}} --listen "
                              f"udp:127.0.0.1:0", "--key", str(key))
    manifest, _ = _aborted(tmp_path, out)
    assert manifest["verdict_detail"].startswith(
        "aborted at t=0.000 s: key mismatch: the ground's answers fail the signature check ("), \
        manifest["verdict_detail"]
    assert " unsigned)" in manifest["verdict_detail"]


def _guide_block(section: str) -> str:
    """The first ```bash block of `section` of docs/guide/laws.md."""
    text = (REPO_ROOT / "docs" / "guide" / "laws.md").read_text()
    body = text.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    return body.split("```bash\n", 1)[1].split("```", 1)[0]


@pytest.mark.slow  # ~40 s: three harness runs of a 10 s card
def test_guide_external_ground_example_works_as_written(c_ground, tmp_path):
    """docs/guide/laws.md, "An external ground program": the commands as printed, from a
    folder where the repository's ground_c/, test_cards/ and build/ are at hand: the launched run,
    then one C ground serving two `harness run` in a row (issue 19.3: the second failed when
    the example did not say --keep-serving)."""
    block = _guide_block("An external ground program")
    assert "--keep-serving" in block and block.count("--ground attach:") == 2
    for name in ("ground_c", "test_cards", "build"):
        (tmp_path / name).symlink_to(REPO_ROOT / name)
    env = dict(os.environ, PYTHON=sys.executable,
               PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ["PATH"]]))
    out = subprocess.run(["bash", "-euo", "pipefail", "-c", block], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    manifest, history = _history(tmp_path / "results", "example-minimal")
    assert manifest["verdict"] == "completed" and len(history) == 2000
    assert manifest["ground"] == "attach:udp:127.0.0.1:14600"
    assert manifest["ground_declared"]["law"] == "baseline"
    assert manifest["replay_max_abs_diff_rad"] == 0.0


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_a_launched_ground_behind_a_wrapper_is_stopped_with_its_process_group(c_ground,
                                                                            tmp_path):
    """Issue 24.6: ``launch:sh -c 'ground & wait'`` (sh forks the ground, which keeps serving
    and, being C, does not watch its parent): when the run ends the whole process group is
    stopped, so the ground is not orphaned. The stand-in plant and design of
    tests/link_support.py (the C ground declares `baseline`, so the run is not flown: what
    is tested is the stop)."""
    from harness.flight.closed_loop import fly
    from harness.flight.control_link import LinkOptions
    from tests.link_support import DT, LAW, StandInPlant, write_design

    design = write_design(tmp_path)
    pid_file = tmp_path / "ground.pid"
    ground = f"{c_ground} --design {design} --listen udp:127.0.0.1:0 --keep-serving"
    launch = ("sh", "-c", f"{ground} & echo $! > {pid_file}; wait")
    plant = StandInPlant()
    flight = threading.Thread(target=fly, daemon=True, args=(
        plant, plant.frame(), 10, DT, LAW, design),
        kwargs={"link": LinkOptions(transport="udp", launch=launch, telemetry=None)})
    flight.start()
    flight.join(60.0)  # the run ends (it used to block on the orphan's pipes)
    pid = int(pid_file.read_text())
    deadline = time.monotonic() + 5.0
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    alive = _alive(pid)
    if alive:
        os.kill(pid, 9)
    assert not alive, f"the wrapped ground {pid} outlived its run"
    flight.join(10.0)
    assert not flight.is_alive(), "the run blocked after it ended"
