"""Sans-IO codec of the control link: frames <-> MAVLink 2 messages; defines the wire precision.

Downlink (aircraft -> ground), one datagram per frame k, keyed on the frame time ``time_usec``
(messages with only ``time_boot_ms`` carry the frame time in ms; frames must be >= 1 ms apart):

================  ===========================================  ==============================
measurement       MAVLink field                                wire precision
================  ===========================================  ==============================
t                 ``time_usec`` of HIL_SENSOR etc.             1 us (integer)
p, q, r           HIL_SENSOR.x/y/zgyro (rad/s)                 float32
ax, ay, az        HIL_SENSOR.x/y/zacc (m/s^2, body)            float32
h                 HIL_SENSOR.pressure_alt (m)                  float32
V                 HIL_SENSOR.diff_pressure (hPa) = ISA         float32 of the dynamic
                  density at h x V^2 / 2 (pitot relation,      pressure (V to ~3e-8
                  decoded with the same density)               relative)
alpha, beta       AOA_SSA.AOA / SSA (deg; ardupilotmega)       float32 of the value in deg
phi, theta, psi   HIL_STATE_QUATERNION.attitude_quaternion     float32 quaternion (3-2-1)
u, v, w           LOCAL_POSITION_NED.vx/vy/vz: the body        float32 of the NED velocity
                  velocity rotated to NED with the float32     (~2e-6 m/s at 50 m/s)
                  quaternion on the wire, rotated back on the
                  ground with the same matrix
pilot p,q,r cmd   SET_ATTITUDE_TARGET.body_roll/pitch/yaw_     float32
                  rate (rad/s); type_mask ignores attitude
                  and thrust
================  ===========================================  ==============================

Why float32 throughout: with the velocities at the 1 cm/s of HIL_STATE_QUATERNION's integer
fields, DF-MRAC+ALR on the T2 diverged from the float64 run by up to 12 deg/s in yaw rate in
a 20 s doublet flight; at float32 the difference is ~1e-5 deg/s.

Informative fields (ground stations, .tlogs; not decoded): HIL_SENSOR's ISA static pressure
and temperature; HIL_STATE_QUATERNION's NED velocity (cm/s), airspeeds (cm/s), accelerations
(mG), altitude (mm) and a fixed nominal position (the sim has no latitude/longitude;
`NOMINAL_ORIGIN` is its initial position); LOCAL_POSITION_NED's x, y (0: the sim keeps no
horizontal position; a finite value, as ground stations expect) and z = -h.

The pilot's rate command is sent with the frame because the director (test card) runs on the
aircraft side; the pilot sits at the ground station, so the command is taken at frame k and
does not pass through the downlink latency FIFO unless a card says so.

Uplink (ground -> aircraft): HIL_ACTUATOR_CONTROLS with ``time_usec`` echoing the frame,
``flags`` = HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP, ``controls[16]`` = the 16 surface segments
of `harness.aircraft.sim.SEGMENTS` in RADIANS (float32; not MAVLink's normalised -1..1), ``mode`` =
armed + HIL. Throttle is not commanded by the ground laws; it stays on the aircraft side.

Both an in-process run and a link run pass through this codec, so both see the same precision.

Native fast path: the functions here are the definition. When the optional C extension
`harness.link._wire` is built (`NATIVE`), `encode_downlink`, `encode_uplink`,
`read_exact_downlink` and `read_exact_uplink` run its copy of the per-frame work for unsigned
packets (byte- and bit-identical, checked by tests/test_link_codec.py); whatever it declines
(signing, NaN that could meet another NaN, values the Python code would raise on, anything
but the usual datagram) goes through the Python code below. `NATIVE_ERROR` says why the
extension is not in use.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from math import asin, atan2, cos, sin, sqrt
from typing import NamedTuple

import numpy as np

from harness.core import native
from harness.link import mavlink2 as wire

#: Measurement vector order (same as `harness.aircraft.sim.SENSOR_FIELDS`).
MEASUREMENT_FIELDS: tuple[str, ...] = (
    "t", "p", "q", "r", "alpha", "beta", "V", "u", "v", "w",
    "phi", "theta", "psi", "ax", "ay", "az", "h",
)
N_MEASUREMENTS = len(MEASUREMENT_FIELDS)
N_SURFACES = 16
N_PILOT = 3

AIRCRAFT_SYSTEM_ID, AIRCRAFT_COMPONENT_ID = 1, 1  # the aircraft (MAV_COMP_ID_AUTOPILOT1)
GROUND_SYSTEM_ID, GROUND_COMPONENT_ID = 254, 191  # the ground control-law computer

#: (lat, lon) in degE7 sent in HIL_STATE_QUATERNION: the sim's initial position
#: (harness.aircraft.sim).
NOMINAL_ORIGIN: tuple[int, int] = (370_870_000, -763_813_000)
_LAT, _LON = NOMINAL_ORIGIN

LOCKSTEP_FLAG = 1  # HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
HIL_MODE = 128 | 32  # MAV_MODE_FLAG_SAFETY_ARMED | MAV_MODE_FLAG_HIL_ENABLED
PILOT_TYPE_MASK = 64 | 128  # ignore thrust and attitude: body rates only
HIL_SENSOR_FIELDS_UPDATED = 0b1_1110_0011_1111  # acc, gyro, abs/diff pressure, alt, temp

_RAD2DEG = 180.0 / math.pi
_DEG2RAD = math.pi / 180.0
_G = 9.80665
_POSITION_XY = 0.0  # LOCAL_POSITION_NED x, y (m): the sim has no horizontal position
_F5 = struct.Struct("<5f")
_MG_PER_MS2 = 1000.0 / _G


def _isa(h: float) -> tuple[float, float, float]:
    """ISA troposphere at altitude h (m, clamped to -1..20 km): pressure (Pa), density, T (K)."""
    if h != h:
        h = 0.0
    elif h > 20_000.0:
        h = 20_000.0
    elif h < -1_000.0:
        h = -1_000.0
    temp = 288.15 - 0.0065 * h
    pressure = 101_325.0 * (temp / 288.15) ** 5.255877
    return pressure, pressure / (287.05287 * temp), temp


def _int_field(x: float, lo: int, hi: int) -> int:
    """Round to an integer field, saturating at its range (NaN -> 0)."""
    if x != x:
        return 0
    if x >= hi:
        return hi
    if x <= lo:
        return lo
    return round(x)


def _clamp16(x: float) -> int:
    return _int_field(x, -32768, 32767)


def _uint16(x: float) -> int:
    return _int_field(x, 0, 65535)


def _int32(x: float) -> int:
    return _int_field(x, -(2**31), 2**31 - 1)


def _euler_to_quaternion(phi: float, theta: float, psi: float) -> tuple[float, ...]:
    """3-2-1 Euler angles (rad) -> quaternion (w, x, y, z), body to NED."""
    half = 0.5 * phi
    cr, sr = cos(half), sin(half)
    half = 0.5 * theta
    cp, sp = cos(half), sin(half)
    half = 0.5 * psi
    cy, sy = cos(half), sin(half)
    crcp, srsp, srcp, crsp = cr * cp, sr * sp, sr * cp, cr * sp
    return (crcp * cy + srsp * sy, srcp * cy - crsp * sy,
            crsp * cy + srcp * sy, crcp * sy - srsp * cy)


def _rotation_body_to_ned(qw: float, qx: float, qy: float, qz: float) -> tuple[float, ...]:
    """Row-major 3x3 direction cosine matrix (body -> NED) of a unit quaternion."""
    xx, yy, zz, xy, xz, yz = qx * qx, qy * qy, qz * qz, qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    return (
        1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
        2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
        2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy),
    )


def _normalized(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float, float, float]:
    norm = sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    return qw / norm, qx / norm, qy / norm, qz / norm


class DownlinkFrame(NamedTuple):
    """What the ground receives for frame k: sim time (us), measurement (17,), pilot rates (3,)."""

    time_usec: int
    measurement: np.ndarray
    pilot_rates: np.ndarray


class UplinkFrame(NamedTuple):
    """Surface commands (16,) in radians for the frame at `time_usec`."""

    time_usec: int
    surfaces: np.ndarray


def _pack_saturating(packer: wire.Packer, spec: wire.MessageSpec, *values: object) -> bytes:
    """Pack; a float beyond float32's range is sent as +-inf (IEEE conversion) instead of
    raising, so a diverging run is recorded rather than crashing the link."""
    try:
        return packer.pack(spec, *values)
    except OverflowError:
        with np.errstate(over="ignore"):
            fixed = [float(np.float32(v)) if isinstance(v, float) else v for v in values]
        return packer.pack(spec, *fixed)


#: The messages of a downlink datagram, in this order.
DOWNLINK: tuple[wire.MessageSpec, ...] = (
    wire.HIL_SENSOR, wire.HIL_STATE_QUATERNION, wire.AOA_SSA, wire.LOCAL_POSITION_NED,
    wire.SET_ATTITUDE_TARGET,
)
_DOWNLINK_LIST = list(DOWNLINK)


def encode_downlink(packer: wire.Packer, time_usec: int, y: np.ndarray, pilot: np.ndarray) -> bytes:
    """`encode_downlink_py`, through the C fast path when it takes the frame."""
    if _native is not None:
        data = _native.encode_downlink(packer, time_usec, y, pilot)
        if data is not None:
            return data
    return encode_downlink_py(packer, time_usec, y, pilot)


def encode_downlink_py(
    packer: wire.Packer, time_usec: int, y: np.ndarray, pilot: np.ndarray
) -> bytes:
    """One datagram with HIL_SENSOR, HIL_STATE_QUATERNION, AOA_SSA, LOCAL_POSITION_NED and
    SET_ATTITUDE_TARGET.

    `y` is the measurement in `MEASUREMENT_FIELDS` order (y[0] is ignored, `time_usec` is the
    frame time); `pilot` is the pilot's (p, q, r) rate command in rad/s.
    """
    try:  # fast path: plain rounding; struct refuses anything out of a field's range
        values = _downlink_messages(round, round, round, time_usec, y, pilot)
        return packer.pack_many(zip(DOWNLINK, values, strict=True))
    except (OverflowError, ValueError, struct.error):  # inf, NaN, out of range: saturate
        values = _downlink_messages(_int32, _clamp16, _uint16, time_usec, y, pilot)
        return b"".join(_pack_saturating(packer, spec, *v)
                        for spec, v in zip(DOWNLINK, values, strict=True))


def _downlink_messages(
    i32: Callable[[float], int], i16: Callable[[float], int], u16: Callable[[float], int],
    time_usec: int, y, pilot,
) -> tuple[tuple, ...]:
    """Wire values of the `DOWNLINK` messages of a frame; i32/i16/u16 make the integer fields."""
    (_, p, q, r, alpha, beta, vt, u, v, w, phi, theta, psi, ax, ay, az, h) = (
        y.tolist() if isinstance(y, np.ndarray) else [float(x) for x in y]
    )
    quat = _euler_to_quaternion(phi, theta, psi)
    # what the ground will have: float32 altitude and quaternion
    h32, qw, qx, qy, qz = _F5.unpack(_F5.pack(h, *quat))
    pressure, rho, temp = _isa(h32)  # the ground decodes V with the same density
    c0, c1, c2, c3, c4, c5, c6, c7, c8 = _rotation_body_to_ned(*_normalized(qw, qx, qy, qz))
    vn = c0 * u + c1 * v + c2 * w
    ve = c3 * u + c4 * v + c5 * w
    vd = c6 * u + c7 * v + c8 * w
    t_ms = (time_usec // 1000) & 0xFFFFFFFF
    pc = pilot.tolist() if isinstance(pilot, np.ndarray) else [float(x) for x in pilot]
    return (
        (time_usec, ax, ay, az, p, q, r, 0.0, 0.0, 0.0, pressure * 0.01,
         0.005 * rho * vt * vt, h, temp - 273.15, HIL_SENSOR_FIELDS_UPDATED, 0),
        (time_usec, *quat, p, q, r, _LAT, _LON, i32(h * 1000.0),
         i16(vn * 100.0), i16(ve * 100.0), i16(vd * 100.0), u16(vt * sqrt(rho / 1.225) * 100.0),
         u16(vt * 100.0), i16(ax * _MG_PER_MS2), i16(ay * _MG_PER_MS2), i16(az * _MG_PER_MS2)),
        (time_usec, alpha * _RAD2DEG, beta * _RAD2DEG),
        (t_ms, _POSITION_XY, _POSITION_XY, -h, vn, ve, vd),
        (t_ms, 1.0, 0.0, 0.0, 0.0, pc[0], pc[1], pc[2], 0.0,
         GROUND_SYSTEM_ID, GROUND_COMPONENT_ID, PILOT_TYPE_MASK),
    )


def decode_downlink(
    sensor: tuple, state: tuple, air: tuple, velocity: tuple, pilot: tuple
) -> DownlinkFrame:
    """Rebuild a `DownlinkFrame` from the wire values of its five messages (see module doc)."""
    time_usec, ax, ay, az, p, q, r = sensor[:7]
    qbar_hpa, h = sensor[11], sensor[12]
    vt2 = 200.0 * qbar_hpa / _isa(h)[1]
    vt = sqrt(vt2) if vt2 > 0.0 else 0.0  # 0 for NaN too
    qw, qx, qy, qz = _normalized(*state[1:5])
    phi = atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    s = 2 * (qw * qy - qz * qx)
    theta = asin(-1.0 if s <= -1.0 else s if s < 1.0 else 1.0)  # NaN -> 1
    psi = atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    c0, c1, c2, c3, c4, c5, c6, c7, c8 = _rotation_body_to_ned(qw, qx, qy, qz)
    vn, ve, vd = velocity[4:7]
    y = np.array((
        time_usec * 1e-6, p, q, r, air[1] * _DEG2RAD, air[2] * _DEG2RAD, vt,
        c0 * vn + c3 * ve + c6 * vd, c1 * vn + c4 * ve + c7 * vd, c2 * vn + c5 * ve + c8 * vd,
        phi, theta, psi, ax, ay, az, h,
    ))
    return DownlinkFrame(time_usec, y, np.array(pilot[5:8]))


def encode_uplink(packer: wire.Packer, time_usec: int, surfaces: np.ndarray) -> bytes:
    """`encode_uplink_py`, through the C fast path when it takes the commands."""
    if _native is not None:
        data = _native.encode_uplink(packer, time_usec, surfaces)
        if data is not None:
            return data
    return encode_uplink_py(packer, time_usec, surfaces)


def encode_uplink_py(packer: wire.Packer, time_usec: int, surfaces: np.ndarray) -> bytes:
    """One datagram with HIL_ACTUATOR_CONTROLS for the frame at `time_usec`."""
    if len(surfaces) != N_SURFACES:
        raise ValueError(f"expected {N_SURFACES} surface commands, got {len(surfaces)}")
    values = surfaces.tolist() if isinstance(surfaces, np.ndarray) else list(surfaces)
    try:
        return packer.pack_many(
            ((wire.HIL_ACTUATOR_CONTROLS, (time_usec, LOCKSTEP_FLAG, *values, HIL_MODE)),))
    except OverflowError:
        return _pack_saturating(
            packer, wire.HIL_ACTUATOR_CONTROLS, time_usec, LOCKSTEP_FLAG, *values, HIL_MODE
        )


def decode_uplink(values: tuple) -> UplinkFrame:
    """`UplinkFrame` from HIL_ACTUATOR_CONTROLS wire values."""
    return UplinkFrame(values[0], np.array(values[2:2 + N_SURFACES]))


_UPLINK = (wire.HIL_ACTUATOR_CONTROLS,)


def read_exact_downlink(
    parser: wire.Parser, assembler: FrameAssembler, datagram: bytes
) -> list[DownlinkFrame] | None:
    """Fast path for the usual downlink datagram (exactly the `DOWNLINK` messages, unsigned):
    `assembler.add_frame(parser.parse_exact(datagram, DOWNLINK))`, or None, counting nothing
    (then `parser.parse` decides). The C fast path first, when it takes the datagram."""
    if _native is not None:
        frame = _native.decode_downlink(parser, datagram)
        if frame is not None:
            return [frame]
    values = parser.parse_exact(datagram, DOWNLINK)
    return None if values is None else assembler.add_frame(values)


def read_exact_uplink(parser: wire.Parser, datagram: bytes) -> list[UplinkFrame] | None:
    """Fast path for the usual uplink datagram (one unsigned HIL_ACTUATOR_CONTROLS):
    `[decode_uplink(v) for v in parser.parse_exact(datagram, (HIL_ACTUATOR_CONTROLS,))]`, or
    None, counting nothing. The C fast path first, when it takes the datagram."""
    if _native is not None:
        frame = _native.decode_uplink(parser, datagram)
        if frame is not None:
            return [frame]
    values = parser.parse_exact(datagram, _UPLINK)
    return None if values is None else [decode_uplink(v) for v in values]


class FrameAssembler:
    """Collects the five downlink messages of a frame on the ground side.

    Parts are kept per frame time (those stamped in ms matched on the frame time in ms) for
    the last `depth` frames; a frame is yielded once all five parts of the same time are in,
    so reordered or duplicated packets can never mix two frames.
    """

    _BY_USEC = DOWNLINK[:3]
    _BY_MS = DOWNLINK[3:]

    def __init__(self, depth: int = 4) -> None:
        self._depth = depth
        self._parts: dict[tuple[int, int], tuple] = {}  # (msgid, time key) -> values
        self._usec_ids = {s.msgid for s in self._BY_USEC}
        self._ms_ids = {s.msgid for s in self._BY_MS}

    def add_datagram(self, messages: list[wire.Message]) -> list[DownlinkFrame]:
        """Frames completed by the messages of one datagram."""
        if [m.spec for m in messages] == _DOWNLINK_LIST:
            return self.add_frame([m.values for m in messages])
        return [f for m in messages if (f := self.add(m)) is not None]

    def add_frame(self, values: Sequence[tuple]) -> list[DownlinkFrame]:
        """Frames completed by the wire values of one datagram of the `DOWNLINK` messages in
        order (`mavlink2.Parser.parse_exact`); fast path: all five are of one frame."""
        sensor, state, air, velocity, pilot = values
        t = sensor[0]
        t_ms = (t // 1000) & 0xFFFFFFFF
        if state[0] == t and air[0] == t and velocity[0] == t_ms and pilot[0] == t_ms:
            return [decode_downlink(sensor, state, air, velocity, pilot)]
        return [f for spec, v in zip(DOWNLINK, values, strict=True)
                if (f := self._add(spec.msgid, v)) is not None]

    def add(self, message: wire.Message) -> DownlinkFrame | None:
        return self._add(message.spec.msgid, message.values)

    def _add(self, msgid: int, values: tuple) -> DownlinkFrame | None:
        if msgid in self._usec_ids:
            t = values[0]
        elif msgid in self._ms_ids:
            t = next((key for (mid, key) in self._parts
                      if mid == wire.HIL_SENSOR.msgid and (key // 1000) & 0xFFFFFFFF == values[0]),
                     None)
        else:
            return None
        self._parts[(msgid, values[0])] = values
        while len(self._parts) > 5 * self._depth:
            del self._parts[next(iter(self._parts))]
        if t is None:
            return None
        t_ms = (t // 1000) & 0xFFFFFFFF
        keys = [(s.msgid, t) for s in self._BY_USEC] + [(s.msgid, t_ms) for s in self._BY_MS]
        parts = self._parts
        if not all(k in parts for k in keys):
            return None
        found = [parts.pop(k) for k in keys]
        return decode_downlink(*found)


def _load_native():
    """The C fast path `harness.link._wire`, initialised from this module's definitions."""
    _wire, why = native.load("harness.link._wire")
    if _wire is None:
        return None, why
    try:
        _wire.init(
            (*DOWNLINK, wire.HIL_ACTUATOR_CONTROLS), DownlinkFrame, UplinkFrame, np.empty,
            (_LAT, _LON, GROUND_SYSTEM_ID, GROUND_COMPONENT_ID, PILOT_TYPE_MASK,
             HIL_SENSOR_FIELDS_UPDATED, LOCKSTEP_FLAG, HIL_MODE),
            (_RAD2DEG, _DEG2RAD, _MG_PER_MS2, _POSITION_XY),
        )
    except (TypeError, ValueError) as exc:  # e.g. pymavlink changed a message layout
        return None, f"harness.link._wire refused the message specs: {exc}"
    return _wire, ""


_native, NATIVE_ERROR = _load_native()
#: True when the C fast path is in use (see the module docstring).
NATIVE: bool = _native is not None
