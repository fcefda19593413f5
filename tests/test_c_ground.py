"""A second, independent ground program (C, ground_c/) flies a card over UDP through
`harness run --ground attach:udp:HOST:PORT`, against the Python ground process with the same
law (the baseline LQR-PI): the same history up to float32 rounding.

Stated tolerance: every surface command within one float32 ulp of the Python ground's (the
wire carries float32; both grounds compute in float64 from the same float32 frames, so they
can differ only where a float64 difference of ~1e-16 moves a float32 rounding), and the
aircraft states within 1e-6 (SI, rad) over the flight. What was measured: bit-identical.
"""

from __future__ import annotations

import selectors
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness import record
from harness.paths import REPO_ROOT
from harness.sim import SEGMENTS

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

    from harness.ground import GroundProcess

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
