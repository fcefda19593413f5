"""MAVLink 2 framing for the few message types of the control link (fast path).

pymavlink stays the definition: every message layout (id, CRC extra, wire-order struct) is read
from pymavlink's ardupilotmega dialect classes, and the tests check that `Packer.pack` is
byte-identical to pymavlink's own encoder (trailing-zero payload truncation, sequence numbers,
signing) and that `Parser` accepts exactly what pymavlink accepts. The fast path only skips
pymavlink's per-message Python object construction, which costs ~15 us per message.

`Packer.pack_many` and `Parser.parse_exact` are also the definition of the C fast path
`harness.link._wire` (see `harness.link.codec`), which copies them for the link's per-frame
messages when unsigned; tests/test_link_codec.py checks that the two agree byte for byte.

Signing (MAVLink 2, 6-byte truncated SHA-256 over key + packet + link id + 48-bit timestamp) is
optional; when a key is set, unsigned and wrongly signed packets are dropped and counted.
"""

from __future__ import annotations

import hashlib
import struct
import time
from collections.abc import Iterable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mavlink

try:  # pymavlink itself uses fastcrc when present; fall back to pymavlink's own CRC class
    from fastcrc.crc16 import mcrf4xx as _mcrf4xx
except ImportError:  # pragma: no cover - fastcrc is a declared dependency

    def _mcrf4xx(data: bytes, crc: int) -> int:
        x = mavlink.x25crc()
        x.crc = crc
        x.accumulate(data)
        return x.crc

MAGIC_V2 = 0xFD
_MAGIC_BYTE = bytes((MAGIC_V2,))
IFLAG_SIGNED = mavlink.MAVLINK_IFLAG_SIGNED
HEADER = struct.Struct("<BBBBBBBHB")
HEADER_LEN = 10
CRC_LEN = 2
SIGNATURE_LEN = 13
_SIGNING_EPOCH_UNIX_S = 1420070400  # 2015-01-01T00:00:00Z, the MAVLink signing epoch


def crc_x25(data: bytes) -> int:
    """CRC-16/MCRF4XX of `data` (MAVLink's X.25 checksum)."""
    return _mcrf4xx(data, 0xFFFF)


@dataclass(frozen=True)
class MessageSpec:
    """Wire layout of one MAVLink message type, taken from its pymavlink class."""

    name: str
    msgid: int
    crc_extra: int
    payload: struct.Struct
    msgid_bytes: bytes = b""  # the 3 little-endian msgid bytes of the header
    msgid_bits: int = 0  # the msgid in place in the 9 header bytes after the magic, as an int
    crc_extra_byte: bytes = b""
    padding: tuple[bytes, ...] = ()  # padding[n]: zeros that restore a payload of n bytes

    @classmethod
    def from_pymavlink(cls, message_class: type) -> MessageSpec:
        payload = struct.Struct(message_class.unpacker.format)
        return cls(
            name=message_class.msgname,
            msgid=message_class.id,
            crc_extra=message_class.crc_extra,
            payload=payload,
            msgid_bytes=message_class.id.to_bytes(3, "little"),
            msgid_bits=message_class.id << 48,
            crc_extra_byte=bytes((message_class.crc_extra,)),
            padding=tuple(bytes(payload.size - n) for n in range(payload.size + 1)),
        )

    def unpack(self, data: bytes, start: int, plen: int) -> tuple:
        """Wire values of the payload of `plen` bytes at data[start:] (zeros restored)."""
        size = self.payload.size
        if plen >= size:  # whole, or with extension fields this layout does not know
            return self.payload.unpack_from(data, start)
        return self.payload.unpack(data[start:start + plen] + self.padding[plen])


def spec_of(name: str) -> MessageSpec:
    return MessageSpec.from_pymavlink(getattr(mavlink, f"MAVLink_{name.lower()}_message"))


HIL_SENSOR = spec_of("HIL_SENSOR")
HIL_STATE_QUATERNION = spec_of("HIL_STATE_QUATERNION")
AOA_SSA = spec_of("AOA_SSA")
LOCAL_POSITION_NED = spec_of("LOCAL_POSITION_NED")
SET_ATTITUDE_TARGET = spec_of("SET_ATTITUDE_TARGET")
HIL_ACTUATOR_CONTROLS = spec_of("HIL_ACTUATOR_CONTROLS")
HEARTBEAT = spec_of("HEARTBEAT")
COMMAND_LONG = spec_of("COMMAND_LONG")
COMMAND_ACK = spec_of("COMMAND_ACK")
STATUSTEXT = spec_of("STATUSTEXT")

LINK_MESSAGES: dict[int, MessageSpec] = {
    s.msgid: s
    for s in (
        HIL_SENSOR, HIL_STATE_QUATERNION, AOA_SSA, LOCAL_POSITION_NED, SET_ATTITUDE_TARGET,
        HIL_ACTUATOR_CONTROLS, HEARTBEAT, COMMAND_LONG, COMMAND_ACK, STATUSTEXT,
    )
}


def signing_timestamp_now() -> int:
    """Current MAVLink signing timestamp: 10 us units since 2015-01-01 (wall clock)."""
    return int((time.time() - _SIGNING_EPOCH_UNIX_S) * 100_000)


@dataclass
class Packer:
    """Encodes messages from one (system, component) with MAVLink 2 framing.

    `pack(spec, *wire_values)` takes the field values in pymavlink's wire order
    (`ordered_fieldnames`, arrays flattened) and returns the packet bytes exactly as
    `pymavlink.MAVLink.send` would produce them with the same sequence/signing state.
    """

    system_id: int
    component_id: int
    key: bytes | None = None
    link_id: int = 0
    seq: int = 0
    sign_timestamp: int = field(default_factory=signing_timestamp_now)

    def pack(self, spec: MessageSpec, *wire_values: object) -> bytes:
        return self.pack_many([(spec, wire_values)])

    def pack_many(self, items: Iterable[tuple[MessageSpec, tuple]]) -> bytes:
        """The packets of `items` [(spec, wire values), ...] back to back, numbered in turn
        (one call per frame instead of one per message). If a value does not fit its field,
        the error propagates and no sequence number is used up."""
        key = self.key
        seq = self.seq
        # header after the magic byte as a little-endian int: len, incompat flags, compat
        # flags, seq, sysid, compid, msgid
        fixed = (0 if key is None else IFLAG_SIGNED) << 8 | self.system_id << 32 | (
            self.component_id << 40)
        out = []
        for spec, values in items:
            payload = spec.payload.pack(*values).rstrip(b"\0") or b"\0"
            body = (spec.msgid_bits | fixed | seq << 24 | len(payload)).to_bytes(9, "little")
            body += payload
            packet = _MAGIC_BYTE + body + _mcrf4xx(
                spec.crc_extra_byte, _mcrf4xx(body, 0xFFFF)).to_bytes(2, "little")
            if key is not None:
                packet += self._signature(key, packet)
            out.append(packet)
            seq = (seq + 1) & 0xFF
        self.seq = seq
        return b"".join(out)

    def _signature(self, key: bytes, packet: bytes) -> bytes:
        """MAVLink 2 signing: link id, 48-bit timestamp and 6 bytes of SHA-256."""
        # the timestamp never repeats and never falls behind the clock, so a receiver's
        # replay check also accepts the next session of the same sender
        stamp = max(self.sign_timestamp, signing_timestamp_now())
        self.sign_timestamp = stamp + 1
        head = bytes((self.link_id,)) + stamp.to_bytes(6, "little")
        return head + hashlib.sha256(key + packet + head).digest()[:6]


class Message:
    """One accepted packet: header fields and the payload values in wire order."""

    __slots__ = ("spec", "system_id", "component_id", "seq", "values")

    def __init__(
        self, spec: MessageSpec, system_id: int, component_id: int, seq: int, values: tuple
    ) -> None:
        self.spec = spec
        self.system_id = system_id
        self.component_id = component_id
        self.seq = seq
        self.values = values

    def __repr__(self) -> str:
        return f"Message({self.spec.name}, sys={self.system_id}, values={self.values})"


@dataclass
class ParserStats:
    """Counters of what the parser accepted and dropped."""

    accepted: int = 0
    bad_crc: int = 0
    unsigned: int = 0
    bad_signature: int = 0
    replayed: int = 0
    unknown: int = 0
    garbage_bytes: int = 0

    @property
    def dropped_by_signing(self) -> int:
        return self.unsigned + self.bad_signature + self.replayed


@dataclass
class Parser:
    """Parses datagrams of concatenated MAVLink 2 packets of the link's message types.

    With a signing `key`, only correctly signed packets with a timestamp newer than the last
    one accepted on the same (link id, system, component) stream are accepted; the signature
    is checked before the timestamp is remembered, so a forged packet cannot poison the stream.
    """

    key: bytes | None = None
    messages: dict[int, MessageSpec] = field(default_factory=lambda: dict(LINK_MESSAGES))
    stats: ParserStats = field(default_factory=ParserStats)
    # with `keep_refused`, the packets signing refused (unsigned, wrong key; not replays) are
    # kept in `refused` for the caller to look at and clear (a ground answers a refused
    # session start: docs/link-protocol.md, "Signing")
    keep_refused: bool = False
    refused: list[Message] = field(default_factory=list)
    _stream_timestamps: dict[tuple[int, int, int], int] = field(default_factory=dict)

    def parse(self, data: bytes) -> list[Message]:
        out: list[Message] = []
        append = out.append
        n = len(data)
        i = 0
        get_spec = self.messages.get
        key = self.key
        stats = self.stats
        while i < n:
            if data[i] != MAGIC_V2:
                j = data.find(MAGIC_V2, i + 1)
                j = n if j < 0 else j
                stats.garbage_bytes += j - i
                i = j
                continue
            if n - i < HEADER_LEN + CRC_LEN:
                stats.garbage_bytes += n - i
                break
            plen = data[i + 1]
            end = i + HEADER_LEN + plen + CRC_LEN
            signed = data[i + 2] & IFLAG_SIGNED
            total_end = end + SIGNATURE_LEN if signed else end
            if total_end > n:
                stats.garbage_bytes += n - i
                break
            spec = get_spec(data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16)
            if spec is None:
                stats.unknown += 1
                i = total_end
                continue
            body = data[i + 1:end - CRC_LEN]  # header after the magic byte, then payload
            if (_mcrf4xx(spec.crc_extra_byte, _mcrf4xx(body, 0xFFFF))
                    != data[end - 2] | data[end - 1] << 8):
                stats.bad_crc += 1
                i += 1  # resynchronise on the next magic byte
                continue
            if key is not None and (
                    refusal := self._refusal(data, i, end, signed, body[4], body[5])):
                if self.keep_refused and refusal != "replayed":
                    self.refused.append(Message(spec, body[4], body[5], body[3],
                                                spec.unpack(data, i + HEADER_LEN, plen)))
                i = total_end
                continue
            values = spec.unpack(data, i + HEADER_LEN, plen)
            append(Message(spec, body[4], body[5], body[3], values))
            i = total_end
        stats.accepted += len(out)
        return out

    def parse_exact(self, data: bytes, specs: tuple[MessageSpec, ...]) -> list[tuple] | None:
        """Fast path of `parse` for a datagram of exactly one valid unsigned packet of each of
        `specs`, in this order, on a link without signing: the packets' wire values, counted
        as `parse` counts them. Anything else returns None and counts nothing (then `parse`
        decides). Skips the `Message` objects and the resync bookkeeping."""
        if self.key is not None:
            return None
        out = []
        append = out.append
        get_spec = self.messages.get
        i = 0
        try:  # a short datagram raises IndexError at the CRC bytes
            for spec in specs:
                plen = data[i + 1]
                end = i + HEADER_LEN + plen  # where the CRC starts
                if (data[i] != MAGIC_V2 or data[i + 2] & IFLAG_SIGNED
                        or data[i + 7:i + HEADER_LEN] != spec.msgid_bytes
                        or get_spec(spec.msgid) is not spec
                        or _mcrf4xx(spec.crc_extra_byte, _mcrf4xx(data[i + 1:end], 0xFFFF))
                        != data[end] | data[end + 1] << 8):
                    return None
                append(spec.unpack(data, i + HEADER_LEN, plen))
                i = end + CRC_LEN
        except IndexError:
            return None
        if i != len(data):
            return None
        self.stats.accepted += len(out)
        return out

    def _refusal(
        self, data: bytes, start: int, end: int, signed: bool, sysid: int, compid: int
    ) -> str:
        """Why signing refuses the packet ('unsigned', 'bad_signature', 'replayed'; counted
        in `stats`), or '' when it is accepted."""
        if not signed:
            self.stats.unsigned += 1
            return "unsigned"
        sig_start = end + 7
        digest = hashlib.sha256(self.key + data[start:sig_start]).digest()[:6]
        if digest != data[sig_start:sig_start + 6]:
            self.stats.bad_signature += 1
            return "bad_signature"
        stream = (data[end], sysid, compid)
        stamp = int.from_bytes(data[end + 1:end + 7], "little")
        if stamp <= self._stream_timestamps.get(stream, -1):
            self.stats.replayed += 1
            return "replayed"
        self._stream_timestamps[stream] = stamp
        return ""


def split_packets(data: bytes) -> list[bytes]:
    """Split a datagram of concatenated MAVLink 2 packets into packets (for the .tlog)."""
    out = []
    i, n = 0, len(data)
    while i + HEADER_LEN <= n and data[i] == MAGIC_V2:
        end = i + HEADER_LEN + data[i + 1] + CRC_LEN
        if data[i + 2] & IFLAG_SIGNED:
            end += SIGNATURE_LEN
        out.append(data[i:end])
        i = end
    return out
