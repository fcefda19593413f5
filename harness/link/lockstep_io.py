"""The IO side of the lockstep link: `LockstepClient` drives `AircraftProtocol` over a
transport with wall-clock timers (retransmission, link-loss timeout, why a session start
failed), and `LocalGround` is the instant in-memory transport to a `GroundProtocol` in this
thread (the in-process run: same codec and protocol, no sockets).

The protocol itself (messages, sequencing, session start, faults): `harness.link.lockstep`.
"""

from __future__ import annotations

import collections
import time
from collections.abc import Callable

import numpy as np

from harness.core.errors import HarnessError
from harness.link.lockstep import (
    AircraftProtocol,
    GroundBusy,
    GroundProtocol,
    KeyMismatch,
    LinkLost,
)
from harness.link.transport import Transport


class LockstepClient:
    """Aircraft-side driver of `AircraftProtocol` over a transport (wall-clock timers only).

    `timeout_s`: wall-clock time without the awaited answer that ends the run with
    `LinkLost`. `retransmit_s`: wall-clock wait before resending the pending frames (instant
    in-memory transports resend as soon as nothing is left to receive). `ground_gone()`, if
    given, says why the ground program is no longer there (it exited) or returns None; it is
    asked while the session start waits, so a ground that exits before the session ends the
    run at once with its reason instead of a link loss after `timeout_s`.
    """

    def __init__(
        self, transport: Transport, protocol: AircraftProtocol, timeout_s: float = 2.0,
        retransmit_s: float = 0.005,
        on_datagram: Callable[[bytes, bool], None] | None = None,  # (datagram, sent): .tlog
        ground_gone: Callable[[], str | None] | None = None,
    ) -> None:
        self.transport = transport
        self.protocol = protocol
        self.timeout_s = timeout_s
        self.retransmit_s = retransmit_s
        self.on_datagram = on_datagram
        self.ground_gone = ground_gone
        self.instant = bool(getattr(transport, "instant", False))
        # the in-process ground, its datagrams not recorded: `exchange` calls it directly
        self._local = (transport if type(transport) is LocalGround and on_datagram is None
                       else None)
        self._frames: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # sent, not yet answered
        self._answers: dict[int, np.ndarray] = {}

    def _send(self, datagram: bytes) -> None:
        self.transport.send(datagram)
        if self.on_datagram is not None:
            self.on_datagram(datagram, True)

    def _receive(self, datagram: bytes) -> None:
        if self.on_datagram is not None:
            self.on_datagram(datagram, False)
        frames = self._frames
        for answer in self.protocol.receive(datagram, frames.__contains__):
            del frames[answer.time_usec]
            self._answers[answer.time_usec] = answer.surfaces

    def _resend(self) -> None:
        self.protocol.stats.retransmissions += 1
        if not self.protocol.connected:
            self._send(self.protocol.hello())
            return
        frame = self.protocol.frame
        self._send(b"".join(frame(t, *self._frames[t]) for t in sorted(self._frames)))

    def _ready(self, time_usec: int | None) -> bool:
        return self.protocol.connected if time_usec is None else time_usec in self._answers

    def _wait(self, time_usec: int | None) -> None:
        """Receive until the answer for `time_usec` (None: the session ack) is in."""
        recv = self.transport.recv
        t_s = 0.0 if time_usec is None else time_usec * 1e-6
        if self.instant:
            polls = 0
            while not self._ready(time_usec):
                datagram = recv(0.0)
                if datagram is not None:
                    self._receive(datagram)
                    continue
                polls += 1
                if polls > 10_000:
                    raise LinkLost(t_s, self.timeout_s)
                self._resend()
            return
        clock = time.monotonic
        now = clock()
        give_up = now + self.timeout_s
        next_resend = now + self.retransmit_s
        starting = time_usec is None
        while not self._ready(time_usec):
            datagram = recv(max(0.0, min(next_resend, give_up) - now))
            now = clock()
            if datagram is not None:
                self._receive(datagram)
                if self._ready(time_usec):
                    return
            if starting:
                self._check_start()
            if now >= give_up:
                raise self._start_failure() if starting else LinkLost(t_s, self.timeout_s)
            if now >= next_resend:
                self._resend()
                next_resend = now + self.retransmit_s

    def _check_start(self) -> None:
        """While the session start waits: a refused signature or a ground that exited ends
        it at once."""
        if self.protocol.denied:
            raise KeyMismatch("key mismatch: the ground refused the session start's signature "
                              "(the aircraft signs with no key or another key than the "
                              "ground's; --key FILE, a card's link.key_file)")
        gone = self.ground_gone() if self.ground_gone is not None else None
        if gone is not None:
            raise HarnessError(gone)

    def _start_failure(self) -> HarnessError:
        """Why the session did not start within the timeout: the ground kept answering busy,
        its packets failed the signature check (a key mismatch), or nothing came (LinkLost)."""
        parser = self.protocol.parser.stats
        if parser.unsigned or parser.bad_signature:
            what = (f"{parser.bad_signature} signed with another key"
                    if parser.bad_signature else f"{parser.unsigned} unsigned")
            return KeyMismatch(f"key mismatch: the ground's answers fail the signature check "
                               f"({what}); give the aircraft and the ground the same key")
        if self.protocol.busy:
            return GroundBusy(f"the ground is busy: it kept answering for {self.timeout_s:g} s "
                              f"that it serves another aircraft's session (another suite on "
                              f"the same --ground attach:?)")
        return LinkLost(0.0, self.timeout_s)

    def connect(self) -> None:
        """Start the session (resets the ground law); raises LinkLost at t=0 on silence,
        GroundBusy or KeyMismatch when the ground answers but will not start it."""
        self._send(self.protocol.hello())
        self._wait(None)

    def send_frame(self, time_usec: int, y: np.ndarray, pilot: np.ndarray) -> None:
        """Send frame k; its commands are collected by `commands(time_usec)`."""
        self._frames[time_usec] = (y, pilot)
        self._send(self.protocol.frame(time_usec, y, pilot))

    def commands(self, time_usec: int) -> np.ndarray:
        """The commands of `time_usec`, waiting (and retransmitting) until they arrive."""
        answers = self._answers
        if time_usec not in answers:
            self._wait(time_usec)
        self.protocol.stats.frames += 1
        return answers.pop(time_usec)

    def exchange(self, time_usec: int, y: np.ndarray, pilot: np.ndarray) -> np.ndarray:
        """Strict lockstep: send frame k and return its surface commands (16,)."""
        local = self._local
        if local is not None and self.protocol.connected and not self._frames:
            # the in-process ground answers at once: its usual answer is taken as `commands`
            # would take it, without the queues; anything else is queued as received
            protocol = self.protocol
            replies = local.ground.handle(protocol.frame(time_usec, y, pilot))
            if len(replies) == 1:
                answers = protocol.receive_usual(replies[0], time_usec.__eq__)
                if answers:
                    protocol.stats.frames += 1
                    return answers[0].surfaces
                if answers is not None:  # an answer to another frame: ignored (counted)
                    replies = []
            self._frames[time_usec] = (y, pilot)
            local.deliver(replies)
            return self.commands(time_usec)
        self.send_frame(time_usec, y, pilot)
        return self.commands(time_usec)

    def close(self) -> None:
        """Tell the ground the run is over (sent a few times: it may be lost)."""
        for _ in range(3):
            self._send(self.protocol.goodbye())


class LocalGround:
    """An instant in-memory transport whose far end is a `GroundProtocol` in this thread."""

    instant = True

    def __init__(self, ground: GroundProtocol) -> None:
        self.ground = ground
        self._inbox: collections.deque[bytes] = collections.deque()

    def send(self, datagram: bytes) -> None:
        self._inbox.extend(self.ground.handle(datagram))

    def deliver(self, replies: list[bytes]) -> None:
        """Queue the ground's `replies` to a datagram handed to it directly."""
        self._inbox.extend(replies)

    def recv(self, timeout_s: float = 0.0) -> bytes | None:
        return self._inbox.popleft() if self._inbox else None

    def close(self) -> None:
        pass
