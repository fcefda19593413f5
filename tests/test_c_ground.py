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


def _history(results: Path) -> tuple[dict, pd.DataFrame]:
    return record.read_run(record.run_dir(results, "c-ground", "baseline"))


def test_c_ground_flies_a_card_like_the_python_ground(c_ground, tmp_path):
    card = tmp_path / "c_ground.yaml"
    card.write_text(CARD)
    harness = [sys.executable, "-m", "harness.cli", "run", str(card), "--jobs", "1"]
    py = subprocess.run([*harness, "--results", str(tmp_path / "py")], capture_output=True,
                        text=True, timeout=600)
    assert py.returncode == 0, py.stderr
    design = record.run_dir(tmp_path / "py", "c-ground", "baseline") / "design.json"
    ground = CGround(c_ground, design)
    _send_garbage(ground.port)  # hostile datagrams first: ignored, the session still flies
    c = subprocess.run([*harness, "--results", str(tmp_path / "c"),
                        "--ground", f"attach:udp:127.0.0.1:{ground.port}"],
                       capture_output=True, text=True, timeout=600)
    code, err = ground.finish()
    assert c.returncode == 0, c.stderr
    assert code == 0 and "link closed by the aircraft; 1200 frames" in err, err

    m_py, h_py = _history(tmp_path / "py")
    m_c, h_c = _history(tmp_path / "c")
    assert m_c["verdict"] == m_py["verdict"] == "completed"
    assert m_c["ground"] == f"attach:udp:127.0.0.1:{ground.port}"
    assert len(h_c) == len(h_py) == 1200
    cmd_cols = [f"{seg}_cmd" for seg in SEGMENTS]
    cmd_py = h_py[cmd_cols].to_numpy(np.float32)
    cmd_c = h_c[cmd_cols].to_numpy(np.float32)
    ulp = np.spacing(np.abs(cmd_py))
    assert np.all(np.abs(cmd_c - cmd_py) <= ulp)          # one float32 ulp per command
    # the Python law replayed on the frames the C ground received: within one ulp as well
    assert m_c["replay_max_abs_diff_rad"] <= float(ulp.max())
    states = ["p", "q", "r", "alpha", "beta", "V", "u", "v", "w", "phi", "theta", "psi"]
    np.testing.assert_allclose(h_c[states].to_numpy(), h_py[states].to_numpy(), rtol=0,
                               atol=1e-6)


def test_c_ground_refuses_bad_input_in_one_line(c_ground, tmp_path):
    bad = tmp_path / "design.json"
    cases = {
        "missing": ([str(c_ground), "--design", str(tmp_path / "nope.json")],
                    "cannot read design"),
        "not a design": ([str(c_ground), "--design", str(bad)], "is not an AirSTAR design"),
        "NaN gain": ([str(c_ground), "--design", str(bad)], "holds a non-number"),
        "remote listen": ([str(c_ground), "--design", str(bad), "--listen", "udp:0.0.0.0:1"],
                          "loopback only"),
    }
    for name, (cmd, msg) in cases.items():
        if name == "not a design":
            bad.write_text('{"schema": "other"}')
        elif name == "NaN gain":
            bad.write_text('{"schema": "airstar-design/1", "channels": ["a"], "segments": ['
                           + ", ".join(['"s"'] * 16) + '], "dt_s": NaN}')
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=10)
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and len(lines) == 1, (name, out.stderr)
        assert lines[0].startswith("airstar_ground: error: ") and msg in lines[0], lines[0]
