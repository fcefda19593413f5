"""Progress bars: tqdm on stderr, only on a terminal and without --no-progress."""

from __future__ import annotations

import fcntl
import io
import os
import select
import struct
import sys
import termios
import time

import pytest

from harness.cli import build_parser
from harness.core import progress


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("tty,enabled,drawn", [(True, True, True), (True, False, False),
                                               (False, True, False)])
def test_bar_is_drawn_only_on_a_terminal_when_enabled(monkeypatch, tty, enabled, drawn):
    stream = _Terminal() if tty else io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    with progress.bar(3, "flying cards", enabled, unit="card") as done:
        for _ in range(3):
            done.update()
    assert ("flying cards" in stream.getvalue()) == drawn
    assert drawn or stream.getvalue() == ""


def terminal_pair() -> tuple[int, int]:
    """A pty (master, slave) 80 columns wide, as a user's terminal."""
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))
    return master, slave


def read_until(master: int, text: str, timeout_s: float = 10.0) -> str:
    """What the pty's master has received once `text` arrived, or at `timeout_s`.

    The kernel hands a pty's output to its master in chunks, later than the
    writes: one read can return only the first of the bar's redraws.
    """
    out, deadline = "", time.monotonic() + timeout_s
    while text not in out and time.monotonic() < deadline:
        if select.select([master], [], [], 0.1)[0]:
            out += os.read(master, 65536).decode()
    return out


def test_a_real_pty_is_a_terminal(monkeypatch):
    master, slave = terminal_pair()
    with os.fdopen(slave, "w") as tty:
        monkeypatch.setattr(sys, "stderr", tty)
        with progress.bar(2, "sweep", True) as done:
            done.update(2)
        tty.flush()
        out = read_until(master, "2/2")
    os.close(master)
    assert "sweep" in out and "2/2" in out


@pytest.mark.parametrize("argv", [["run", "c.yaml"], ["sweep", "c.yaml", "--delay-margin"],
                                  ["campaign", "c.yaml", "--monte-carlo", "2", "--seed", "1"],
                                  ["study", "c.yaml", "--vary", "adaptive.kappa_m=1"]])
def test_every_long_command_has_no_progress(argv):
    assert build_parser().parse_args([*argv, "--no-progress"]).no_progress
