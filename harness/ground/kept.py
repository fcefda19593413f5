"""Kept grounds: one `harness ground --runs-from-stdin` per job slot of a suite, serving its
runs one after another (each run's law, design, parameters and key sent as one JSON line on
its stdin; a fresh session and declaration check per run), started again after a run it
died in; and the slot's launched ground programs (``--ground launch:CMD``), each kept for the
next run with the same command line while it keeps running."""

from __future__ import annotations

import json
import queue
import sys
from pathlib import Path

from harness.core.errors import HarnessError
from harness.ground.process import LOADED, GroundProcess
from harness.link.declaration import design_file_digest

MAX_LAUNCHED = 4  # launched ground programs a job slot keeps running (the oldest stopped)


class KeptGround(GroundProcess):
    """One `harness ground --runs-from-stdin` serving a job slot's runs one after another
    (`serve_runs`): `load(...)` names the next run's law, design file, parameters and key,
    and returns the address to start its session at once the ground has loaded them. The
    session's declaration is checked by the aircraft as for a ground started per run.
    It exits when its stdin closes (`terminate`, or the death of this process)."""

    def __init__(self, slot: str = "", start_timeout_s: float = 30.0) -> None:
        self.start_timeout_s = start_timeout_s
        cmd = [sys.executable, "-m", "harness.cli", "ground", "--runs-from-stdin",
               "--listen", "udp:127.0.0.1:0"]
        super().__init__("", "", start_timeout_s=start_timeout_s, command=cmd,
                         replies=queue.Queue())
        self.label = f"kept ground process{' ' + slot if slot else ''} (pid {self.pid})"

    def load(self, law: str, design_path: str | Path, params: dict | None,
             key_file: str | Path | None) -> tuple[str, int]:
        """Have the ground host `law` on `design_path` with `params` and `key_file` for the
        next session; its address. One-line `HarnessError` if it refuses or is gone."""
        request = {"law": law, "design": str(design_path), "params": params or {},
                   "key": None if key_file is None else str(key_file)}
        try:
            self.process.stdin.write(json.dumps(request) + "\n")
            self.process.stdin.flush()
            reply = self.replies.get(timeout=self.start_timeout_s)
        except (OSError, ValueError):  # its stdin is closed: it has exited
            reply = None
        except queue.Empty:
            raise HarnessError(f"{self.label} did not load law {law!r} within "
                               f"{self.start_timeout_s:g} s") from None
        if reply is None:
            self.wait(1.0)
            raise HarnessError(self.gone() or f"{self.label} closed its stdout")
        if reply.endswith(f" {LOADED}"):
            return self.address
        raise HarnessError(f"{self.label}: {reply.removeprefix('ground: ')}")


class GroundSlot:
    """A job slot's kept ground (`KeptGround`): started for the slot's first run, started
    again for the run after one it died in, stopped by `close()`; and its launched ground
    programs (`launched`)."""

    def __init__(self, name: str = "") -> None:
        self.name = name
        self.ground: KeptGround | None = None
        # launched programs by their command line, the design file by its content (the same
        # program, law, parameters and design: what its declaration will say), oldest first
        self._launched: dict[tuple[str, ...], GroundProcess] = {}

    def load(self, law: str, design_path: str | Path, params: dict | None,
             key_file: str | Path | None) -> tuple[str, int]:
        """`KeptGround.load` on the slot's ground (a live one)."""
        if self.ground is not None and self.ground.gone() is not None:
            self.close()
        if self.ground is None:
            self.ground = KeptGround(self.name)
        return self.ground.load(law, design_path, params, key_file)

    def gone(self) -> str | None:
        """`GroundProcess.gone` of the slot's ground (None: running, or none started)."""
        return None if self.ground is None else self.ground.gone()

    def launched(self, argv: list[str], design_path: str | Path, fresh: bool = False
                 ) -> tuple[GroundProcess, bool]:
        """(the program of the run's filled command line `argv`, whether it served an earlier
        run): the one the slot launched with the same command line (the run's design file
        `design_path` compared by content) if it is still running and not `fresh`, else a
        new launch. A program that ends after one session is launched for every run, as
        without a slot; one that keeps serving is launched once per command line."""
        digest = design_file_digest(design_path)
        key = tuple(arg.replace(str(design_path), f"<design sha256 {digest}>") for arg in argv)
        proc = self._launched.pop(key, None)
        if proc is not None and (fresh or proc.gone() is not None):
            proc.terminate()
            proc = None
        reused = proc is not None
        if proc is None:
            proc = GroundProcess("", design_path, command=list(argv))
        self._launched[key] = proc
        while len(self._launched) > MAX_LAUNCHED:
            self._launched.pop(next(iter(self._launched))).terminate()
        return proc, reused

    def close(self) -> None:
        """Stop the kept ground and every launched program."""
        if self.ground is not None:
            self.ground.terminate()
            self.ground = None
        while self._launched:
            self._launched.popitem()[1].terminate()

    def __enter__(self) -> GroundSlot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
