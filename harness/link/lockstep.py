"""Lockstep protocol of the control link: the sans-IO state machines of both sides.

The aircraft sends frame k (`codec.encode_downlink`, keyed on the frame time in us) and steps
only when HIL_ACTUATOR_CONTROLS for exactly that time arrives. Loss, duplication and
reordering are recovered by retransmission keyed on the frame time:

* aircraft: resends frame k (re-encoded, so signed packets stay fresh) every
  `retransmit_s` of wall clock until the commands for k arrive; answers for other times
  are ignored; if nothing valid arrives for `timeout_s` the run ends with `LinkLost`
  ("link lost at t=...").
* ground: computes a frame exactly once, and only the frame one period after the last
  computed one (the first is announced at session start); a frame it has already answered
  is answered again from its cache of recent answers (the law is not stepped twice);
  anything else is stale and dropped. Stepping the law exactly once per frame, in order,
  is what makes a link run bit-identical to an in-process run.

Session start: the aircraft sends COMMAND_LONG(MAV_CMD_USER_1, param1=session id,
param2=frame period in us, param3=index of the first frame) until COMMAND_ACK arrives; a new
session id resets the law. (float32 params: all three are exact below 2^24.) The accepting
ack comes with the ground's `LawDeclaration` (STATUSTEXT, severity info), which the aircraft
compares with its own controller before frame 0.
Peers: a session belongs to the address that started it; while it is open (not closed, its
aircraft heard within `SESSION_HOLD_S`) the ground answers a start from any other address
with COMMAND_ACK TEMPORARILY_REJECTED and ignores everything else that address sends. The
aircraft's socket is connected to the ground's address, so it hears no one else. With a
signing key, a start signing refuses is answered COMMAND_ACK DENIED (a key mismatch).
Close: HEARTBEAT with system_status MAV_STATE_POWEROFF and custom_mode = session id.
Law fault: when the hosted law breaks its contract in a frame (`harness.ground.laws.LawFault`), the
ground answers that frame, and every later one of the session, with STATUSTEXT (severity
MAV_SEVERITY_CRITICAL, the one-line reason in 50-character chunks: id = low 16 bits of the
frame time in ms + 1, chunk_seq 0, 1, ...; the last chunk shorter than 50 or NUL-padded) and
no commands; the aircraft ends the run with `GroundFault` (verdict ``law-fault``).
The full specification: docs/link-protocol.md.

`AircraftProtocol` builds the aircraft's datagrams and recognises the ground's answers;
`GroundProtocol` answers a datagram with the datagrams to send back. Neither touches a socket
or a timer: `harness.link.lockstep_io` drives the aircraft side over a transport (wall-clock
retransmission and timeouts) and holds the in-process ground transport.
"""

from __future__ import annotations

import collections
import random
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from harness.core.errors import HarnessError, LawFault
from harness.link import codec
from harness.link import mavlink2 as wire
from harness.link.declaration import LawDeclaration

MAV_CMD_START_LOCKSTEP = 31010  # MAV_CMD_USER_1: start a lockstep session
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_TEMPORARILY_REJECTED = 1  # the ground serves another aircraft's session
MAV_RESULT_DENIED = 2  # signing refused the start (no key, or another key)
MAV_STATE_ACTIVE = 4
MAV_STATE_POWEROFF = 7
MAV_TYPE_FIXED_WING = 1
MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
_MAX_SESSION = 1 << 24  # session ids and frame periods travel as float32 params: exact below 2^24


MAV_SEVERITY_CRITICAL = 2
MAV_SEVERITY_INFO = 6
STATUSTEXT_CHARS = 50
# A session whose aircraft has been silent this long (wall clock) may be taken over by a
# start from another address. An aircraft alive in its session is never that silent: it
# retransmits every 5 ms while it waits, and gives up itself after its 2 s link timeout.
SESSION_HOLD_S = 1.0


class GroundFault(HarnessError):
    """The ground reported that its law failed (STATUSTEXT, severity critical)."""

    def __init__(self, reason: str) -> None:
        super().__init__(f"law-fault: {reason}", exit_code=1)
        self.reason = reason


class GroundBusy(HarnessError):
    """The ground kept answering that it serves another aircraft's session."""


class KeyMismatch(HarnessError):
    """The ground and the aircraft do not sign with the same key (or only one signs)."""


class LinkLost(HarnessError):
    """The ground side stayed silent for the wall-clock timeout."""

    def __init__(self, t_s: float, timeout_s: float) -> None:
        super().__init__(
            f"link lost at t={t_s:.3f} s: no answer from the ground for {timeout_s:g} s"
        )
        self.t_s = t_s


@dataclass
class LinkStats:
    """Counters of one side of the link."""

    frames: int = 0
    retransmissions: int = 0
    answered_again: int = 0  # ground: duplicate frames answered from the cache
    ignored: int = 0  # answers/frames for other times (duplicates, late, stale)
    refused: int = 0  # ground: session starts answered busy or denied
    foreign: int = 0  # ground: messages from an address that is not the session's peer


class AircraftProtocol:
    """Sans-IO aircraft side: builds datagrams and recognises the answers."""

    def __init__(
        self, frame_usec: int, key: bytes | None = None, session: int | None = None,
        first_frame: int = 0,
    ) -> None:
        if not 1000 <= frame_usec < _MAX_SESSION:
            raise ValueError(f"frame period must be in [1 ms, 16.7 s), got {frame_usec} us")
        if not 0 <= first_frame < _MAX_SESSION:
            raise ValueError(f"first frame index must be in [0, 2^24), got {first_frame}")
        self.frame_usec = frame_usec
        self.first_frame = first_frame
        self.session = random.randrange(1, _MAX_SESSION) if session is None else session
        self.packer = wire.Packer(codec.AIRCRAFT_SYSTEM_ID, codec.AIRCRAFT_COMPONENT_ID, key)
        self.parser = wire.Parser(key)
        self.stats = LinkStats()
        self.connected = False
        self.busy = False  # the ground answered that it serves another session
        self.denied = False  # the ground refused the start's signature
        self.declared: LawDeclaration | None = None  # what the ground said it hosts

    def hello(self) -> bytes:
        return self.packer.pack(
            wire.COMMAND_LONG, float(self.session), float(self.frame_usec),
            float(self.first_frame), 0.0, 0.0, 0.0, 0.0, MAV_CMD_START_LOCKSTEP,
            codec.GROUND_SYSTEM_ID, codec.GROUND_COMPONENT_ID, 0,
        )

    def goodbye(self) -> bytes:
        return self.packer.pack(
            wire.HEARTBEAT, self.session, MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_INVALID, 0,
            MAV_STATE_POWEROFF, 3,
        )

    def frame(self, time_usec: int, y: np.ndarray, pilot: np.ndarray) -> bytes:
        return codec.encode_downlink(self.packer, time_usec, y, pilot)

    def receive_usual(self, datagram: bytes, pending: Callable[[int], bool],
                      ) -> list[codec.UplinkFrame] | None:
        """What `receive` returns when `datagram` is the usual one (one unsigned
        HIL_ACTUATOR_CONTROLS), counted as it counts it; else None, counting nothing."""
        fast = codec.read_exact_uplink(self.parser, datagram)
        return None if fast is None else self._answers(fast, pending)

    def receive(self, datagram: bytes, pending: Callable[[int], bool]) -> list[codec.UplinkFrame]:
        """Answers in `datagram` whose time satisfies `pending`; marks the session acked;
        raises `GroundFault` on the ground's law-fault report."""
        usual = self.receive_usual(datagram, pending)
        if usual is not None:
            return usual
        out = []
        fault_chunks = []
        info_chunks = []
        for m in self.parser.parse(datagram):
            msgid = m.spec.msgid
            if m.system_id != codec.GROUND_SYSTEM_ID:
                continue  # not the ground (its peer address is checked by the socket)
            if msgid == wire.HIL_ACTUATOR_CONTROLS.msgid:
                out += self._answers([codec.decode_uplink(m.values)], pending)
            elif msgid == wire.COMMAND_ACK.msgid:
                if m.values[0] == MAV_CMD_START_LOCKSTEP and m.values[3] == self.session:
                    self._acked(m.values[1], info_chunks)
            elif msgid == wire.STATUSTEXT.msgid:
                if m.values[0] <= MAV_SEVERITY_CRITICAL:
                    fault_chunks.append(m.values[1])
                elif m.values[0] == MAV_SEVERITY_INFO:
                    info_chunks.append(m.values[1])
        if fault_chunks:
            raise GroundFault(_text(fault_chunks) or "(no text)")
        return out

    def _acked(self, result: int, info_chunks: list[bytes]) -> None:
        """A COMMAND_ACK of this session's start; `info_chunks`: the STATUSTEXT (info)
        before it in its datagram, the ground's declaration."""
        if result == MAV_RESULT_ACCEPTED:
            self.connected = True
            self.declared = self.declared or LawDeclaration.parse(_text(info_chunks))
        elif result == MAV_RESULT_TEMPORARILY_REJECTED:
            self.busy = True
        elif result == MAV_RESULT_DENIED:
            self.denied = True

    def _answers(
        self, commands: list[codec.UplinkFrame], pending: Callable[[int], bool]
    ) -> list[codec.UplinkFrame]:
        """The `commands` whose time is pending."""
        out = []
        for frame in commands:
            if pending(frame.time_usec):
                out.append(frame)
            else:
                self.stats.ignored += 1
        return out


def _text(chunks: list[bytes]) -> str:
    """The text of STATUSTEXT chunks (NUL-padded 50-byte pieces)."""
    return b"".join(chunks).split(b"\0", 1)[0].decode("utf-8", "replace")


LawStep = Callable[[codec.DownlinkFrame], np.ndarray]


def _valid_start(v: tuple) -> bool:
    """Session id, frame period (us) and first frame of a start are in range (NaN is not)."""
    return (1 <= v[0] < _MAX_SESSION and 1000 <= v[1] < _MAX_SESSION
            and 0 <= v[2] < _MAX_SESSION)


class GroundProtocol:
    """Sans-IO ground side: `handle(datagram, sender)` returns the datagrams to send back to
    `sender`.

    `step(frame) -> surfaces (16,)` runs the control law once for a frame; `reset()` restarts
    it for a new session. `declaration` is what the accepting acks say the ground hosts.
    A session belongs to the `sender` that started it (None: in-process, one peer only);
    `clock` (s, monotonic) times how long its aircraft has been silent (`SESSION_HOLD_S`).
    """

    def __init__(
        self, step: LawStep, reset: Callable[[], None], key: bytes | None = None,
        cache_frames: int = 4, declaration: LawDeclaration | None = None,
        clock: Callable[[], float] = time.monotonic, hold_s: float = SESSION_HOLD_S,
    ) -> None:
        self._step = step
        self._reset = reset
        self.declaration = declaration
        self.packer = wire.Packer(codec.GROUND_SYSTEM_ID, codec.GROUND_COMPONENT_ID, key)
        self.parser = wire.Parser(key, keep_refused=key is not None)
        self.assembler = codec.FrameAssembler()
        self.stats = LinkStats()
        self.session: int | None = None
        self.peer: object = None  # the address the session belongs to
        self.frame_usec = 0
        self.closed = False
        self._clock = clock
        self._hold_s = hold_s
        self._heard = 0.0  # when the peer was last heard (clock)
        self._last_usec = 0
        self._cache: collections.OrderedDict[int, np.ndarray] = collections.OrderedDict()
        self._cache_frames = cache_frames
        self._retired: set[int] = set()  # sessions closed or replaced by a newer one
        self.fault: str | None = None  # why the law failed in this session (LawFault)

    def handle(self, datagram: bytes, sender: object = None) -> list[bytes]:
        now = self._clock()
        if sender == self.peer:
            self._heard = now
            replies = self._from_peer(datagram)
        else:
            replies = self._from_stranger(datagram, sender, now)
        if self.parser.refused:
            replies += self._denials()
        return replies

    def held(self, now: float) -> bool:
        """The session is open and its aircraft was heard within the hold time."""
        return (self.session is not None and not self.closed
                and now - self._heard < self._hold_s)

    def _from_peer(self, datagram: bytes) -> list[bytes]:
        if self.session is not None:  # the usual datagram: exactly one frame's five messages
            fast = codec.read_exact_downlink(self.parser, self.assembler, datagram)
            if fast is not None:
                return self._answers(fast)
        replies = []
        frame_messages = []
        for m in self.parser.parse(datagram):
            msgid = m.spec.msgid
            if msgid == wire.COMMAND_LONG.msgid:
                if m.values[7] == MAV_CMD_START_LOCKSTEP and _valid_start(m.values):
                    v = m.values
                    ack = self._start(int(v[0]), int(v[1]), int(v[2]))
                    if ack is not None:
                        replies.append(ack)
            elif msgid == wire.HEARTBEAT.msgid:
                if m.values[4] == MAV_STATE_POWEROFF and m.values[0] == self.session:
                    self.closed = True
                    self._retired.add(self.session)
            else:
                frame_messages.append(m)
        if frame_messages and self.session is not None:
            replies += self._answers(self.assembler.add_datagram(frame_messages))
        return replies

    def _from_stranger(self, datagram: bytes, sender: object, now: float) -> list[bytes]:
        """Another address than the session's: only a session start counts. It takes the
        ground if no session is held (none yet, closed, or its aircraft silent for the hold
        time), else is answered busy."""
        replies = []
        for m in self.parser.parse(datagram):
            v = m.values
            if not (m.spec is wire.COMMAND_LONG and v[7] == MAV_CMD_START_LOCKSTEP
                    and _valid_start(v)):
                self.stats.foreign += 1
            elif self.held(now):
                self.stats.refused += 1
                replies.append(self._ack(int(v[0]), MAV_RESULT_TEMPORARILY_REJECTED))
            elif int(v[0]) not in self._retired:
                self.peer, self._heard = sender, now
                replies.append(self._start(int(v[0]), int(v[1]), int(v[2])))
        return replies

    def _denials(self) -> list[bytes]:
        """DENIED for the session starts signing refused (unsigned or another key)."""
        replies = [self._ack(int(m.values[0]), MAV_RESULT_DENIED)
                   for m in self.parser.refused
                   if m.spec is wire.COMMAND_LONG and m.values[7] == MAV_CMD_START_LOCKSTEP
                   and _valid_start(m.values)]
        self.parser.refused.clear()
        self.stats.refused += len(replies)
        return replies

    def _answers(self, frames: list[codec.DownlinkFrame]) -> list[bytes]:
        return [reply for frame in frames if (reply := self._answer(frame)) is not None]

    def _start(self, session: int, frame_usec: int, first_frame: int) -> bytes | None:
        if session in self._retired:
            return None  # a late duplicate of an earlier run's hello must not reset this run
        if session != self.session:
            if self.session is not None:
                self._retired.add(self.session)
            self._reset()
            self.session, self.frame_usec = session, frame_usec
            self._last_usec = (first_frame - 1) * frame_usec
            self._cache.clear()
            self.closed = False
            self.fault = None
        return self._ack(session, MAV_RESULT_ACCEPTED)

    def _ack(self, session: int, result: int) -> bytes:
        """COMMAND_ACK of a start of `session`; an accepting one after the declaration
        (packed first: signing timestamps must increase in the order packets are read)."""
        head = b""
        if result == MAV_RESULT_ACCEPTED and self.declaration is not None:
            head = self._statustext(MAV_SEVERITY_INFO, self.declaration.text().encode(),
                                    session % 0xFFFF + 1)
        return head + self.packer.pack(
            wire.COMMAND_ACK, MAV_CMD_START_LOCKSTEP, result, 100, session,
            codec.AIRCRAFT_SYSTEM_ID, codec.AIRCRAFT_COMPONENT_ID,
        )

    def _answer(self, frame: codec.DownlinkFrame) -> bytes | None:
        t = frame.time_usec
        cached = self._cache.get(t)
        if cached is not None:
            self.stats.answered_again += 1
            return codec.encode_uplink(self.packer, t, cached)
        if self.fault is not None:
            return self._fault_report(t)
        if t != self._last_usec + self.frame_usec:
            self.stats.ignored += 1
            return None
        try:
            surfaces = np.asarray(self._step(frame), dtype=float)
        except LawFault as exc:
            self.fault = str(exc)
            return self._fault_report(t)
        self._last_usec = t
        self._cache[t] = surfaces
        if len(self._cache) > self._cache_frames:
            self._cache.popitem(last=False)
        self.stats.frames += 1
        return codec.encode_uplink(self.packer, t, surfaces)

    def _fault_report(self, time_usec: int) -> bytes:
        """STATUSTEXT chunks (critical) with `fault`: the law failed, no commands follow."""
        ident = (time_usec // 1000) % 0xFFFF + 1  # 1..65535 (0: not chunked)
        return self._statustext(MAV_SEVERITY_CRITICAL, self.fault.encode("utf-8"), ident)

    def _statustext(self, severity: int, raw: bytes, ident: int) -> bytes:
        """`raw` as STATUSTEXT chunks of 50 bytes (id `ident`, chunk_seq 0, 1, ...)."""
        raw = raw[:255 * STATUSTEXT_CHARS]
        n = len(raw) // STATUSTEXT_CHARS + 1
        return b"".join(
            self.packer.pack(wire.STATUSTEXT, severity,
                             raw[i * STATUSTEXT_CHARS:(i + 1) * STATUSTEXT_CHARS], ident, i)
            for i in range(n))
