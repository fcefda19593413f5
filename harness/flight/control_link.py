"""The ground control law as the aircraft side sees it (`ControlLink`): how it is reached
(`LinkOptions`: in-process, a `harness ground` subprocess, a job slot's kept ground, a user's
ground program attached to or launched), the session start with its declaration check, and one
call per frame through the codec and the lockstep protocol. `harness.flight.closed_loop.fly`
is the closed loop on top of it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from harness.core.errors import HarnessError
from harness.core.signing_key import load_signing_key
from harness.link import codec
from harness.link.declaration import LawDeclaration, design_file_digest, params_digest
from harness.link.gcs import GcsUrl
from harness.link.impair import DuplicatingTransport, FaultyTransport, PacketFaults
from harness.link.lockstep import AircraftProtocol, GroundProtocol, LinkLost
from harness.link.lockstep_io import LocalGround, LockstepClient
from harness.link.telemetry import DEFAULT_TELEMETRY
from harness.link.tlog import TlogWriter
from harness.link.transport import UdpTransport

if TYPE_CHECKING:
    from harness.ground.kept import GroundSlot


@dataclass(frozen=True)
class LinkOptions:
    """How the law is reached.

    transport: "in_process" (same codec and protocol, no sockets) or "udp".
    attach: (host, port) of a running ground program; launch: the command line of one to
    start for this run (`harness.ground.process.ExternalGround.command`); kept_ground: a job
    slot's `harness.ground.process.GroundSlot`, whose kept ground loads this run's law; none
    of them: `harness ground` started as a subprocess for this run.
    """

    transport: str = "in_process"
    attach: tuple[str, int] | None = None
    launch: tuple[str, ...] = ()
    local: tuple[str, int] = ("127.0.0.1", 0)  # the aircraft's own UDP address
    key_file: str | Path | None = None
    timeout_s: float = 2.0
    retransmit_s: float = 0.005
    downlink_faults: PacketFaults = PacketFaults()
    uplink_faults: PacketFaults = PacketFaults()
    pipeline: bool = False
    tlog: str | Path | None = None
    telemetry: tuple[GcsUrl, ...] | None = DEFAULT_TELEMETRY  # ground stations; None, (): off
    telemetry_rate_hz: float = 10.0
    telemetry_system_id: int = codec.AIRCRAFT_SYSTEM_ID  # one per run of a parallel suite
    kept_ground: GroundSlot | None = None

    def __post_init__(self) -> None:
        if self.transport not in ("in_process", "udp"):
            raise ValueError(f"transport must be 'in_process' or 'udp', got {self.transport!r}")



def frame_period_usec(dt: float) -> int:
    """dt (s) as whole microseconds; the link keys frames on integer us."""
    us = round(dt * 1e6)
    if us < 1000 or not math.isclose(us * 1e-6, dt, rel_tol=1e-9):
        raise ValueError(f"frame period {dt} s must be a whole number of us and >= 1 ms")
    return us


class ControlLink:
    """The ground control law as the aircraft side sees it: one call per frame, always
    through the codec and the lockstep protocol (in-process or over UDP).

    ``with ControlLink(law, design_path, dt, options) as link:`` connects (starting a
    `harness ground` subprocess or the `options.launch` program, or reaching the one at
    `options.attach`, or hosting the law in this process); ``link(k, y, pilot)`` returns the
    surface commands (16,) for frame k. With ``options.pipeline`` it returns the commands
    computed for frame k - 1 (the trim for frame 0): an explicit one-frame transport delay
    that lets the ground work while the aircraft steps. A silent ground raises `LinkLost`;
    `close()` ends the session and stops the ground process it started for the run (a job
    slot's kept ones, `options.kept_ground`, stay with the slot). `stats()` gives the link
    counters. Before frame 0 the ground's declaration (`declared`) must be this run's
    law on this design and parameters, else the run is not flown (HarnessError).
    """

    def __init__(
        self, law: str, design_path: str | Path | None, dt: float,
        options: LinkOptions | None = None, initial_surfaces: np.ndarray | None = None,
        hosted=None, params: dict | None = None,
    ) -> None:
        self.law = law
        self.params = params or {}
        self.design_path = design_path
        self.options = options or LinkOptions()
        self.frame_usec = frame_period_usec(dt)
        self.trim = (np.zeros(codec.N_SURFACES) if initial_surfaces is None
                     else np.asarray(initial_surfaces, dtype=float))
        self._hosted = hosted
        try:
            self._key = (load_signing_key(self.options.key_file) if self.options.key_file
                         else None)
        except ValueError as exc:
            raise HarnessError(str(exc)) from None
        self._ground_proc = None
        self._kept_launch = False  # `_ground_proc` is the job slot's launched program
        self.tlog: TlogWriter | None = None
        self._client: LockstepClient | None = None
        self.ground_exit: str = ""  # how a ground subprocess ended, if it failed
        self.declared: LawDeclaration | None = None
        # per frame, whether its datagram travels twice (a card's link faults), or None
        self.duplicates: tuple[np.ndarray | None, np.ndarray | None] = (None, None)
        self._duplicating: DuplicatingTransport | None = None

    def __enter__(self) -> ControlLink:
        self.open()
        return self

    def __exit__(self, exc_type: type | None, exc: BaseException | None, tb: object) -> None:
        self.close(lost=isinstance(exc, LinkLost))

    def open(self) -> None:
        o = self.options
        expected = self._expected()
        self.tlog = TlogWriter(o.tlog) if o.tlog else None
        reused = self._start_session()
        try:
            self._client.connect()
        except HarnessError:
            if not reused:
                raise
            # the job slot's launched program ended, or went silent, after its last session
            # (one that serves a single session): launched again for this run
            close = getattr(self._client.transport, "close", None)
            if close is not None:
                close()
            self._start_session(fresh=True)
            self._client.connect()
        self.declared = self._client.protocol.declared
        mismatch = ("declared no law (docs/link-protocol.md, session start)"
                    if self.declared is None else self.declared.mismatch(expected))
        if mismatch is not None:
            raise HarnessError(f"the ground {mismatch}; not flown")

    def _start_session(self, fresh: bool = False) -> bool:
        """The transport to the law and the lockstep client on it (not yet connected);
        whether its ground is a launched program the job slot kept from an earlier run
        (`fresh`: launch the slot's program again)."""
        from harness.ground.process import GroundProcess, host_law

        o = self.options
        reused = False
        if o.transport == "in_process":
            hosted = self._hosted or host_law(self.law, self.design_path, self.params)
            transport = LocalGround(GroundProtocol(hosted.step, hosted.reset, key=self._key,
                                                   declaration=hosted.declaration))
        else:
            if o.kept_ground is not None and o.launch:
                self._ground_proc, reused = o.kept_ground.launched(
                    list(o.launch), self.design_path, fresh)
                self._kept_launch = True
                address = self._ground_proc.address
            elif o.kept_ground is not None:
                address = o.kept_ground.load(self.law, self.design_path, self.params,
                                             o.key_file)
            elif o.attach is None:
                self._ground_proc = GroundProcess(self.law, self.design_path,
                                                  key_file=o.key_file, params=self.params,
                                                  command=list(o.launch) or None)
                address = self._ground_proc.address
            else:
                address = o.attach
            transport = UdpTransport(o.local, remote=address)
        if o.downlink_faults.active or o.uplink_faults.active:
            transport = FaultyTransport(transport, o.downlink_faults, o.uplink_faults)
        if any(d is not None and d.any() for d in self.duplicates):
            transport = self._duplicating = DuplicatingTransport(transport)
        self._client = LockstepClient(
            transport, AircraftProtocol(self.frame_usec, key=self._key),
            timeout_s=o.timeout_s, retransmit_s=o.retransmit_s,
            on_datagram=self.tlog.record if self.tlog is not None else None,
            ground_gone=self._ground_proc.gone if self._ground_proc is not None
            else o.kept_ground.gone if o.kept_ground is not None else None,
        )
        return reused

    def _expected(self) -> LawDeclaration:
        """What the ground must declare: this run's law, design file and parameters."""
        design = (self._hosted.declaration.design_sha256 if self._hosted is not None
                  else design_file_digest(self.design_path))
        return LawDeclaration(self.law, design, params_digest(self.params))

    def __call__(self, k: int, y: np.ndarray, pilot: np.ndarray) -> np.ndarray:
        """Surface commands (16,) rad for frame k from measurement y (17,), pilot (3,)."""
        t_usec = k * self.frame_usec
        if self.tlog is not None:
            self.tlog.sim_time_usec = t_usec
        client = self._client
        if self._duplicating is not None:
            down, up = self.duplicates
            self._duplicating.arm(down is not None and bool(down[k]),
                                  up is not None and bool(up[k]))
        if self.options.pipeline:
            client.send_frame(t_usec, y, pilot)
            return client.commands(t_usec - self.frame_usec) if k else self.trim
        return client.exchange(t_usec, y, pilot)

    def close(self, lost: bool = False) -> None:
        """End the session (not announced if the link is already lost) and clean up."""
        if self._client is not None and not lost:
            self._client.close()
        if self._ground_proc is not None and self._kept_launch:  # the job slot's: kept
            if lost:
                self.ground_exit = self._ground_proc.gone() or ""
            self._ground_proc = None
        elif self._ground_proc is not None:
            self._ground_proc.wait(2.0)  # it exits by itself when the link closes
            code = self._ground_proc.terminate()
            if code not in (0, None, -15):
                self.ground_exit = (f"ground process exited {code}: "
                                    f"{self._ground_proc.last_message}")
            self._ground_proc = None
        elif lost and self.options.kept_ground is not None:
            self.ground_exit = self.options.kept_ground.gone() or ""
        if self.tlog is not None:
            self.tlog.close()

    def stats(self) -> dict:
        client = self._client
        if client is None:
            return {}
        stats = {"aircraft": asdict(client.protocol.stats),
                 "parser": asdict(client.protocol.parser.stats)}
        if self._duplicating is not None:
            stats["duplicated"] = {"downlink": self._duplicating.duplicated_down,
                                   "uplink": self._duplicating.duplicated_up}
        faulty = (self._duplicating.inner if self._duplicating is not None
                  else client.transport)
        if isinstance(faulty, FaultyTransport):
            sp, rp = faulty.send_pipe, faulty.recv_pipe
            stats["faults"] = {"downlink_lost": sp.lost, "downlink_duplicated": sp.duplicated,
                               "uplink_lost": rp.lost, "uplink_duplicated": rp.duplicated}
        inner = client.transport
        while hasattr(inner, "inner"):
            inner = inner.inner
        if isinstance(inner, LocalGround):
            stats["ground"] = asdict(inner.ground.stats)
        return stats
