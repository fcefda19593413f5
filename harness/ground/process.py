"""The ground control process: hosts a control law from `controllers` behind the link.

`host_law(name, design_path, params)` builds the law (`harness.ground.laws`: entry point or
module:factory, checked every frame) and wraps it as the per-frame step of
`lockstep.GroundProtocol`; `serve` runs the protocol on a UDP socket until the aircraft
closes the link, SIGINT/SIGTERM arrives, its parent process dies or (optionally) the aircraft
stays silent for `idle_timeout_s`; `GroundProcess` starts `harness ground` as a subprocess
for a run, in its own session and process group (a Ctrl-C at the terminal reaches the
runner, which closes the link; stopping it signals the whole group, so a wrapper's children
go too) and with an idle timeout, so it never outlives the run.

"""

from __future__ import annotations

import json
import math
import os
import queue
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.core import jsonio
from harness.core.errors import HarnessError, printable
from harness.core.heap import freeze_loaded
from harness.core.inputfiles import (
    MAX_JSON_BYTES,
    check_law_name,
    decode_text,
    parse_json,
    read_capped,
)
from harness.core.interrupt import StopOnSignals, signal_name
from harness.core.paths import REPO_ROOT
from harness.core.threads import one_core_env
from harness.link import codec
from harness.link.declaration import LawDeclaration
from harness.link.lockstep import GroundProtocol
from harness.link.transport import UdpTransport, parse_udp_endpoint


@dataclass
class HostedLaw:
    """A law as the ground runs it: `step(frame) -> segment commands (16,)`, `reset()`, and
    what the ground declares it hosts."""

    name: str
    step: Callable[[codec.DownlinkFrame], np.ndarray]
    reset: Callable[[], None]
    declaration: LawDeclaration


def parse_params(text: str | None) -> dict:
    """`--params` of `harness ground`: a JSON object of finite numbers or lists of them."""
    if not text:
        return {}
    try:
        data = json.loads(text, parse_constant=_refuse_constant)
    except (json.JSONDecodeError, RecursionError, ValueError) as exc:
        raise HarnessError(f"law parameters are not a JSON object of numbers: {exc}") from None
    ok = isinstance(data, dict) and all(
        _finite(v) or isinstance(v, list) and all(_finite(x) for x in v)
        for v in data.values())
    if not ok:
        raise HarnessError("law parameters must be a JSON object of numbers or lists of numbers")
    return {k: tuple(float(x) for x in v) if isinstance(v, list) else v
            for k, v in data.items()}


def _finite(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a finite number")


def host_law(name: str, design_path: str | Path, params: dict | None = None) -> HostedLaw:
    """The law `name` (`harness.ground.laws`) on the design in `design_path` (JSON), checked every
    frame, ready for `GroundProtocol`; it declares the SHA-256 of the file's bytes."""
    check_law_name(name)  # before the design: a bad name is the error a user sees first
    raw = read_capped(design_path, "design", MAX_JSON_BYTES)
    data = parse_json(decode_text(raw, design_path, "design"), design_path, "design",
                      non_finite=True)
    return hosted_law(name, data, params, raw)


def hosted_law(name: str, design_data: dict, params: dict | None = None,
               design_raw: bytes | None = None) -> HostedLaw:
    """The law `name` (`harness.ground.laws`) on a design given as plain data, with `params`;
    `design_raw`: the file it was read from (None: the design file the harness writes for
    it, whose digest the ground declares)."""
    from controllers.design import Design
    from harness.ground.laws import build_law, segment_step

    check_law_name(name)  # before the design: a bad name is the error a user sees first
    if design_raw is None:
        design_raw = jsonio.cached_file_text(design_data).encode()
    try:
        design = Design.from_dict(design_data)
    except ValueError as exc:  # controllers' input errors are ValueError subclasses
        raise HarnessError(str(exc)) from None
    except (TypeError, IndexError, KeyError) as exc:  # a field of the wrong shape or type
        raise HarnessError(f"malformed design for law {name!r}: {exc}") from None
    law = build_law(name, design, params)
    order = [codec.MEASUREMENT_FIELDS.index(f) for f in design.sensor_fields]
    identity = order == list(range(codec.N_MEASUREMENTS))

    segments = segment_step(law, design)

    def step(frame: codec.DownlinkFrame) -> np.ndarray:
        y = frame.measurement if identity else frame.measurement[order]
        return segments(frame.time_usec * 1e-6, y, frame.pilot_rates)

    return HostedLaw(name, step, law.reset, LawDeclaration.of(name, design_raw, params))


def serve(
    transport: UdpTransport, protocol: GroundProtocol, stop: StopOnSignals,
    idle_timeout_s: float | None = None, poll_s: float = 0.1, keep_serving: bool = False,
) -> str:
    """Answer the aircraft until the link closes (unless `keep_serving`: then wait for the
    next run's session), `stop` is signalled, the aircraft stays silent for `idle_timeout_s`
    (wall clock, counted from the start too) or the parent process dies; returns why it
    stopped."""
    parent = os.getppid()
    last_heard = time.monotonic()
    while True:
        if stop.signal is not None:
            return f"stopped by {signal_name(stop.signal)}"
        if protocol.closed and not keep_serving:
            return "link closed by the aircraft"
        datagram = transport.recv(poll_s)
        if datagram is None:
            if idle_timeout_s is not None and time.monotonic() - last_heard > idle_timeout_s:
                return f"aircraft silent for {idle_timeout_s:g} s"
            if os.getppid() != parent:
                return f"parent process {parent} died"
            continue
        last_heard = time.monotonic()
        for reply in protocol.handle(datagram, transport.last_sender):
            transport.send(reply)  # to the sender of `datagram`


LOADED = "ready"  # the last word of a kept ground's answer to a run it loaded


def load_run(request: dict) -> GroundProtocol:
    """A fresh `GroundProtocol` for one run of a kept ground: the law `request["law"]` on the
    design file `request["design"]` with `request["params"]`, signing with the key file
    `request["key"]` (None: unsigned). One-line `HarnessError` if any of it is unusable."""
    from harness.core.signing_key import load_signing_key

    if not isinstance(request, dict) or not isinstance(request.get("law"), str) or not \
            isinstance(request.get("design"), str):
        raise HarnessError("a run request is a JSON object with law and design (strings)")
    params = request.get("params") or {}
    if not isinstance(params, dict):
        raise HarnessError("a run request's params must be a JSON object")
    law = host_law(request["law"], request["design"], parse_params(json.dumps(params)))
    try:
        key = load_signing_key(request["key"]) if request.get("key") else None
    except ValueError as exc:
        raise HarnessError(str(exc)) from None
    return GroundProtocol(law.step, law.reset, key=key, declaration=law.declaration)


def serve_runs(transport: UdpTransport, stop: StopOnSignals, requests: int,
               poll_s: float = 0.1) -> tuple[str, int]:
    """A kept ground (`harness ground --runs-from-stdin`): serve run after run, each on the
    law, design and key named by one JSON line read from the file descriptor `requests`
    (`load_run`), in a session of its own with a protocol of its own. Each line is answered on
    stdout, ``ground: law NAME ready`` or ``ground: cannot load: REASON``; datagrams still
    queued from earlier runs are dropped before the answer, so the next run starts on a clean
    socket. Returns (why it stopped: stdin closed, a signal, the parent's death; runs
    served)."""
    import selectors

    sel = selectors.DefaultSelector()
    sel.register(transport.fileno(), selectors.EVENT_READ)
    sel.register(requests, selectors.EVENT_READ)
    parent = os.getppid()
    protocol: GroundProtocol | None = None
    pending = b""
    runs = 0
    while True:
        if stop.signal is not None:
            return f"stopped by {signal_name(stop.signal)}", runs
        if protocol is not None and protocol.session is not None and not protocol.closed:
            # a run in flight: its frames through the link's own wait, as `serve` does
            datagram = transport.recv(poll_s)
            if datagram is not None:
                for reply in protocol.handle(datagram, transport.last_sender):
                    transport.send(reply)
                continue
        ready = [key.fd for key, _ in sel.select(poll_s)]
        if requests in ready:
            chunk = os.read(requests, 65536)
            if not chunk:
                return "stdin closed by the runner", runs
            pending += chunk
            while b"\n" in pending:
                line, pending = pending.split(b"\n", 1)
                while transport.recv(0.0) is not None:  # an earlier run's late datagrams
                    pass
                try:
                    protocol = load_run(json.loads(line))
                except (HarnessError, ValueError) as exc:
                    protocol = None
                    print(f"ground: cannot load: {printable(str(exc))}", flush=True)
                    continue
                freeze_loaded()  # the laws' modules are loaded now (harness.core.heap)
                runs += 1
                print(f"ground: law {protocol.declaration.law} {LOADED}", flush=True)
        elif ready:
            datagram = transport.recv(0.0)
            if datagram is not None and protocol is not None:
                for reply in protocol.handle(datagram, transport.last_sender):
                    transport.send(reply)
        elif os.getppid() != parent:
            return f"parent process {parent} died", runs


GROUND_PLACEHOLDERS = ("{design}", "{law}", "{params}")
MAX_GROUND_COMMAND = 4096  # characters of a --ground launch: command line


@dataclass(frozen=True)
class ExternalGround:
    """A ground program the harness did not write (docs/link-protocol.md): one already
    listening at `address` (``attach:udp:HOST:PORT``, every run of a suite, one at a time), or
    a command line launched for a run (``launch:CMD``, `argv` with the placeholders
    {design} {law} {params} filled per run, kept for the job slot's next run with the same
    command line while it keeps running: `harness.ground.kept.GroundSlot.launched`; it prints
    ``... listening on udp:HOST:PORT`` as its first stdout line, as `harness ground` does)."""

    address: tuple[str, int] | None = None
    argv: tuple[str, ...] = ()
    text: str = ""  # the launch: option as given

    @property
    def label(self) -> str:
        """What the run's manifest records as its ground."""
        if self.address is not None:
            return f"attach:udp:{self.address[0]}:{self.address[1]}"
        return self.text

    def command(self, design_path: str | Path, law: str, params: dict) -> list[str]:
        """`argv` with the run's design file, law name and parameters (JSON) filled in."""
        values = dict(zip(GROUND_PLACEHOLDERS, (str(design_path), law, json.dumps(params)),
                          strict=True))
        out = []
        for arg in self.argv:
            for key, value in values.items():
                arg = arg.replace(key, value)
            out.append(arg)
        return out


def parse_ground(text: str) -> ExternalGround:
    """``attach:udp:HOST:PORT`` or ``launch:CMD`` (shell words) -> `ExternalGround`;
    one-line errors (an unknown scheme, bad quoting, a program that is not there)."""
    shown = printable(text[:80])
    if text.startswith("attach:udp:"):
        return ExternalGround(address=parse_udp_endpoint(text[len("attach:"):]))
    if not text.startswith("launch:"):
        raise HarnessError(f"bad --ground {shown!r}: expected attach:udp:HOST:PORT or "
                           f"launch:COMMAND")
    if len(text) > MAX_GROUND_COMMAND or not text.isprintable():
        raise HarnessError(f"bad --ground {shown!r}: a command line of at most "
                           f"{MAX_GROUND_COMMAND} printable characters")
    try:
        argv = tuple(shlex.split(text[len("launch:"):]))
    except ValueError as exc:
        raise HarnessError(f"bad --ground {shown!r}: {exc}") from None
    if not argv:
        raise HarnessError("bad --ground 'launch:': no command")
    if shutil.which(argv[0]) is None:
        raise HarnessError(f"bad --ground {shown!r}: no program {printable(argv[0])!r} "
                           f"(not an executable file, nor on PATH)")
    return ExternalGround(argv=argv, text=text)


def _drain(stream, tail: list[str] | None, lines: queue.Queue | None = None) -> None:
    """Read `stream` to its end, keeping its last non-empty line in `tail` (None: discard)
    and putting every line in `lines` (if given; None at the end)."""
    try:
        for line in stream:
            if tail is not None and line.strip():
                tail[:] = [line.strip()]
            if lines is not None:
                lines.put(line.strip())
    except (OSError, ValueError):  # closed under us
        pass
    if lines is not None:
        lines.put(None)


class GroundProcess:
    """`harness ground` as a subprocess on a free loopback port (the runner's default); it
    exits by itself after `idle_timeout_s` of silence (None: never) or when this process dies.
    With `command`, that program instead (a launched `ExternalGround`), read the same way.
    It runs in a process group of its own, which `terminate` stops as a whole."""

    def __init__(
        self, law: str, design_path: str | Path, key_file: str | Path | None = None,
        start_timeout_s: float = 30.0, extra_args: tuple[str, ...] = (),
        idle_timeout_s: float | None = 30.0, params: dict | None = None,
        command: list[str] | None = None, replies: queue.Queue | None = None,
    ) -> None:
        self.label = "ground process"
        self.replies = replies  # its stdout lines after the banner, its stdin a pipe (or None)
        if command is None:
            cmd = [sys.executable, "-m", "harness.cli", "ground", "--law", law,
                   "--design", str(design_path), "--listen", "udp:127.0.0.1:0", *extra_args]
            if idle_timeout_s is not None:
                cmd += ["--idle-timeout", f"{idle_timeout_s:g}"]
            if params:
                cmd += ["--params", json.dumps(params)]
            if key_file is not None:
                cmd += ["--key", str(key_file)]
        else:  # a user's ground program (`ExternalGround.command`), started the same way
            cmd = command
        env = one_core_env()  # one law, one core: no native thread pool (harness.core.threads)
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (env.get("PYTHONPATH", ""), str(REPO_ROOT)) if p
        )
        try:
            self.process = subprocess.Popen(
                cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                start_new_session=True, stdin=None if replies is None else subprocess.PIPE,
            )
        except OSError as exc:
            raise HarnessError(f"cannot start ground program {printable(cmd[0])!r}: "
                               f"{exc.strerror}") from None
        self.last_message = ""
        self._stderr_tail: list[str] = []
        self._readers: list[threading.Thread] = []
        try:
            line = self._read_banner(start_timeout_s)
        except BaseException:  # an interrupt while it starts must not leave it running
            self.terminate()
            raise
        # banner: "ground: law NAME listening on udp:127.0.0.1:PORT"
        self.address = ("127.0.0.1", int(line.rsplit(":", 1)[1]))
        # whatever it prints later is read as it comes (a full pipe would stall a chatty
        # program); the last stderr line is kept for the run's record
        self._readers = [threading.Thread(target=_drain, args=args, daemon=True)
                         for args in ((self.process.stdout, None, self.replies),
                                      (self.process.stderr, self._stderr_tail))]
        for reader in self._readers:
            reader.start()

    def _read_banner(self, timeout_s: float) -> str:
        import selectors

        sel = selectors.DefaultSelector()
        sel.register(self.process.stdout, selectors.EVENT_READ)
        if not sel.select(timeout_s):
            self.terminate()
            raise HarnessError(f"ground process did not start within {timeout_s:g} s")
        line = self.process.stdout.readline().strip()
        if "listening on udp:" not in line:
            self.terminate()  # then its stderr is at its end: its last line is why
            detail = self.last_message or line or "no output"
            raise HarnessError(f"ground process failed to start: {detail}")
        return line

    @property
    def pid(self) -> int:
        return self.process.pid

    def wait(self, timeout_s: float = 5.0) -> int | None:
        try:
            return self.process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def gone(self) -> str | None:
        """None while the program runs; once it has exited, one line: its exit code and its
        last stderr line."""
        code = self.process.poll()
        if code is None:
            return None
        for reader in self._readers:  # it has exited: its pipes end unless a child holds them
            reader.join(0.5)
        tail = self._stderr_tail[-1] if self._stderr_tail else "(nothing on stderr)"
        if self.replies is not None:
            return f"{self.label} exited with code {code}: {tail}"
        return f"ground process exited with code {code} before the session started: {tail}"

    def _signal_group(self, signum: int) -> bool:
        """Send `signum` to the program's process group; False if no process is left in it."""
        try:
            os.killpg(self.process.pid, signum)
        except ProcessLookupError:
            return False
        except PermissionError:  # the group id was reused by someone else's process
            return False
        return True

    def terminate(self, timeout_s: float = 5.0, grace_s: float = 0.2) -> int:
        """SIGTERM to its process group, up to `timeout_s` for the program to exit (and
        `grace_s` more for the rest of its group), then SIGKILL to what is left of the group;
        returns the program's exit code. A wrapper's children (e.g. of ``sh -c '...'``) are
        in the group, so none is orphaned. The last stderr line stays in `last_message`."""
        if self._signal_group(signal.SIGTERM):
            try:
                self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                pass
            end = time.monotonic() + grace_s
            while self._signal_group(0) and time.monotonic() < end:
                time.sleep(0.01)
            self._signal_group(signal.SIGKILL)
        self.process.wait()
        for reader in self._readers:  # the group has exited: its pipes are at their end
            reader.join(timeout_s)
        if self._readers:
            self.last_message = self._stderr_tail[-1] if self._stderr_tail else ""
        elif self.process.stderr is not None and not self.process.stderr.closed:
            lines = self.process.stderr.read().strip().splitlines()
            self.last_message = lines[-1] if lines else ""
        for stream in (self.process.stdin, self.process.stdout, self.process.stderr):
            if stream is not None:
                try:
                    stream.close()
                except OSError:  # stdin's last buffered line to a program that has exited
                    pass
        return self.process.returncode
