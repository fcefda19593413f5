"""The live terminal display of `harness run --realtime` (issue 23): on a real pty, the
card's timeline and next call, rates against commands, distance to each knock-it-off limit
and the link's health, redrawn in place; nothing of it on a pipe."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np

from harness.cards.loading import load_card
from harness.flight.live_display import render
from harness.link import codec
from tests.test_ground_station import _drain
from tests.test_progress import terminal_pair

CARD = Path(__file__).parents[1] / "test_cards" / "examples" / "short_doublet.yaml"


def _state(**values: float) -> np.ndarray:
    y = np.zeros(codec.N_MEASUREMENTS)
    for name, v in values.items():
        y[codec.MEASUREMENT_FIELDS.index(name)] = v
    return y


def test_render_shows_timeline_rates_limits_and_link():
    card = load_card(CARD)
    y = _state(t=0.25, p=math.radians(3.0), q=math.radians(-1.5), phi=math.radians(10.0),
               alpha=math.radians(3.0), az=-9.80665, h=800 * 0.3048)
    lines = render("short-doublet/adaptive", card, y, np.radians([4.0, 5.0, 0.0]),
                   {"aircraft": {"frames": 50, "retransmissions": 2, "ignored": 1}}, True)
    assert lines[0].startswith("short-doublet/adaptive  t   0.25/4 s [#")
    assert "next: pitch doublet in 0.2 s" in lines[0]  # the doublet at 0.5 s
    assert "p   +3.00 (cmd   +4.00)" in lines[1] and "q   -1.50 (cmd   +5.00)" in lines[1]
    assert "bank 50 deg" in lines[2]  # 60 deg limit, 10 deg of bank
    assert "altitude 400 ft" in lines[2]  # 800 ft, limits 400..2000 ft
    assert "load_factor 2 g" in lines[2]  # 1 g, limits -1..3.5 g: 2 g to the nearer bound
    assert lines[3] == "link  frames 50  retransmissions 2  ignored 1  stick live"


def test_harness_run_realtime_draws_the_display_on_a_terminal(tmp_path):
    master, slave = terminal_pair()
    out = bytearray()
    reader = threading.Thread(target=_drain, args=(master, out), daemon=True)
    reader.start()
    proc = subprocess.run(
        [sys.executable, "-m", "harness.cli", "run", str(CARD), "--results", str(tmp_path),
         "--realtime", "--rate", "2", "--no-telemetry"],
        stdout=subprocess.PIPE, stderr=slave, text=True, timeout=300)
    os.close(slave)
    reader.join(10)
    os.close(master)
    screen = out.decode(errors="replace")
    assert proc.returncode == 0, screen
    for text in ("short-doublet/baseline  t", "short-doublet/adaptive  t", "rates deg/s",
                 "to limits  bank", "link  frames", "\x1b[4F"):  # redrawn in place
        assert text in screen, (text, screen[-2000:])
    assert "flying cards" not in screen  # the display replaces the bar


def test_no_display_on_a_pipe(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "harness.cli", "run", str(CARD), "--results", str(tmp_path),
         "--realtime", "--rate", "4", "--no-telemetry", "--transport", "in_process"],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "rates deg/s" not in proc.stderr and "\x1b[" not in proc.stderr
