"""Hostile files and outputs (issue 24, items 3, 5, 8, 9): what the harness reads must be a
regular file, what it cannot write is one line, a replay mismatch is a verdict, and a result
set edited after the fact is refused.

Read-only outputs are real read-only file systems: a tmpfs mounted read-only (or a folder
bind-mounted read-only) in a private mount namespace (`unshare --user --map-root-user
--mount`), since chmod does not stop root.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from harness import record
from harness.cli import main
from harness.paths import REPO_ROOT

CARDS = REPO_ROOT / "test_cards"
MINIMAL = CARDS / "examples" / "minimal.yaml"
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    [str(REPO_ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}


def one_error_line(capsys, code: int, exit_code: int = 2) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert code == exit_code, err
    assert len(err) == 1, err
    assert err[0].startswith("harness: error: "), err[0]
    return err[0]


# ----- 5. anything that is not a regular file is refused before it is opened --------------

class FifoGuard:
    """A real FIFO at `path`, watched: a thread notices a reader opening it (a writer can
    then open it without blocking) and releases it at once with an empty write end, so a
    harness that opens the FIFO records `opened` instead of hanging the test."""

    def __init__(self, path: Path) -> None:
        self.path = path
        os.mkfifo(path)
        self.opened = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, daemon=True)
        self._thread.start()

    def _watch(self) -> None:
        while not self._stop.wait(0.02):
            try:
                fd = os.open(self.path, os.O_WRONLY | os.O_NONBLOCK)
            except OSError as exc:
                if exc.errno in (errno.ENXIO, errno.ENOENT):
                    continue  # no reader (the harness did not open it)
                raise
            self.opened = True
            os.close(fd)  # the reader sees end of file and goes on

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)


@pytest.fixture
def fifo():
    guards = []

    def make(path: Path) -> FifoGuard:
        guards.append(FifoGuard(path))
        return guards[-1]

    yield make
    for g in guards:
        g.close()


@pytest.fixture(scope="module")
def result_set(tmp_path_factory) -> Path:
    """A real result set: the minimal card flown in-process for 1 s."""
    folder = tmp_path_factory.mktemp("results")
    card = folder.parent / "short.yaml"
    data = yaml.safe_load(MINIMAL.read_text())
    card.write_text(yaml.safe_dump({**data, "duration_s": 1.0, "inputs": {"q": [
        {"kind": "doublet", "start_s": 0.1, "width_s": 0.2, "amplitude_deg_s": 5.0}]}}))
    code = main(["run", str(card), "--results", str(folder / "r"), "--transport",
                 "in_process", "--jobs", "1", "--no-telemetry", "--no-progress"])
    assert code == 0
    return folder / "r"


def _copy(result_set: Path, tmp_path: Path) -> Path:
    out = tmp_path / "r"
    shutil.copytree(result_set, out)
    return out


def _only_run(results: Path) -> Path:
    (manifest,) = results.glob(f"*/*/{record.MANIFEST_FILE}")
    return manifest.parent


@pytest.mark.parametrize("what", ["card", "card-in-folder", "trace", "campaign-file",
                                  "results.json", "golden", "design", "time-history",
                                  "metrics.json"])
def test_a_fifo_is_refused_in_one_line_without_being_opened(tmp_path, capsys, fifo, what,
                                                            result_set):
    if what == "card":
        guard = fifo(tmp_path / "card.yaml")
        argv = ["validate", str(guard.path)]
    elif what == "card-in-folder":
        guard = fifo(tmp_path / "card.yaml")
        argv = ["run", str(tmp_path), "--results", str(tmp_path / "r"), "--no-telemetry"]
    elif what == "trace":
        guard = fifo(tmp_path / "trace.csv")
        data = yaml.safe_load(MINIMAL.read_text())
        data["inputs"] = {"p": [{"kind": "trace", "start_s": 1.0, "file": "trace.csv"}]}
        (tmp_path / "card.yaml").write_text(yaml.safe_dump(data))
        argv = ["validate", str(tmp_path / "card.yaml")]
    elif what == "campaign-file":
        guard = fifo(tmp_path / "campaign.yaml")
        argv = ["campaign", str(CARDS / "examples" / "short_doublet.yaml"), "--monte-carlo",
                "1", "--seed", "1", "--dispersions", str(guard.path), "--out",
                str(tmp_path / "c")]
    elif what == "design":
        guard = fifo(tmp_path / "design.json")
        argv = ["ground", "--law", "baseline", "--design", str(guard.path), "--listen",
                "udp:127.0.0.1:0"]
    else:
        results = _copy(result_set, tmp_path)
        name = {"results.json": results / record.RESULTS_FILE,
                "golden": tmp_path / "golden.json",
                "time-history": _only_run(results) / record.HISTORY_FILE,
                "metrics.json": _only_run(results) / "metrics.json"}[what]
        name.unlink(missing_ok=True)
        guard = fifo(name)
        argv = (["check", str(results), "--golden", str(name)] if what == "golden"
                else ["report", str(results)])
    line = one_error_line(capsys, main(argv))
    assert not guard.opened, f"the harness opened the FIFO {guard.path}"
    assert f"{guard.path} is a FIFO, not a regular file; refused" in line, line


@pytest.mark.parametrize("path, kind", [("/dev/null", "a character device"),
                                        ("/dev/zero", "a character device")])
def test_a_device_is_refused_as_such(capsys, path, kind):
    line = one_error_line(capsys, main(["validate", path]))
    assert f"{path} is {kind}, not a regular file; refused" in line, line


def test_a_socket_and_a_folder_are_refused(tmp_path, capsys):
    import socket

    sock_path = tmp_path / "card.yaml"
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(sock_path))
        line = one_error_line(capsys, main(["validate", str(sock_path)]))
        assert "is a socket, not a regular file; refused" in line, line
    (tmp_path / "design.json").mkdir()
    line = one_error_line(capsys, main(["ground", "--law", "baseline", "--design",
                                        str(tmp_path / "design.json"), "--listen",
                                        "udp:127.0.0.1:0"]))
    assert "is a folder, not a regular file; refused" in line, line
