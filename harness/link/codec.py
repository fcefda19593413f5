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
`NOMINAL_ORIGIN` is its initial position); LOCAL_POSITION_NED's x, y (NaN: unknown) and
z = -h.

The pilot's rate command is sent with the frame because the director (test card) runs on the
aircraft side; the pilot sits at the ground station, so the command is taken at frame k and
does not pass through the downlink latency FIFO unless a card says so.

Uplink (ground -> aircraft): HIL_ACTUATOR_CONTROLS with ``time_usec`` echoing the frame,
``flags`` = HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP, ``controls[16]`` = the 16 surface segments
of `harness.sim.SEGMENTS` in RADIANS (float32; not MAVLink's normalised -1..1), ``mode`` =
armed + HIL. Throttle is not commanded by the ground laws; it stays on the aircraft side.

Both an in-process run and a link run pass through this codec, so both see the same precision.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from harness.link import mavlink2 as wire

#: Measurement vector order (same as `harness.sim.SENSOR_FIELDS`).
MEASUREMENT_FIELDS: tuple[str, ...] = (
    "t", "p", "q", "r", "alpha", "beta", "V", "u", "v", "w",
    "phi", "theta", "psi", "ax", "ay", "az", "h",
)
N_MEASUREMENTS = len(MEASUREMENT_FIELDS)
N_SURFACES = 16
N_PILOT = 3

AIRCRAFT_SYSTEM_ID, AIRCRAFT_COMPONENT_ID = 1, 1  # the aircraft (MAV_COMP_ID_AUTOPILOT1)
GROUND_SYSTEM_ID, GROUND_COMPONENT_ID = 254, 191  # the ground control-law computer

#: (lat, lon) in degE7 sent in HIL_STATE_QUATERNION: the sim's initial position (harness.sim).
NOMINAL_ORIGIN: tuple[int, int] = (370_870_000, -763_813_000)

LOCKSTEP_FLAG = 1  # HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
HIL_MODE = 128 | 32  # MAV_MODE_FLAG_SAFETY_ARMED | MAV_MODE_FLAG_HIL_ENABLED
PILOT_TYPE_MASK = 64 | 128  # ignore thrust and attitude: body rates only
HIL_SENSOR_FIELDS_UPDATED = 0b1_1110_0011_1111  # acc, gyro, abs/diff pressure, alt, temp

_RAD2DEG = 180.0 / math.pi
_DEG2RAD = math.pi / 180.0
_G = 9.80665
_NAN = float("nan")
_F5 = struct.Struct("<5f")
_MG_PER_MS2 = 1000.0 / _G


def _isa(h: float) -> tuple[float, float, float]:
    """ISA troposphere at altitude h (m, clamped to -1..20 km): pressure (Pa), density, T (K)."""
    h = min(20_000.0, max(-1_000.0, h)) if h == h else 0.0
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
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def _rotation_body_to_ned(qw: float, qx: float, qy: float, qz: float) -> tuple[float, ...]:
    """Row-major 3x3 direction cosine matrix (body -> NED) of a unit quaternion."""
    return (
        1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy),
        2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx),
        2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy),
    )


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


def encode_downlink(packer: wire.Packer, time_usec: int, y: np.ndarray, pilot: np.ndarray) -> bytes:
    """One datagram with HIL_SENSOR, HIL_STATE_QUATERNION, AOA_SSA, LOCAL_POSITION_NED and
    SET_ATTITUDE_TARGET.

    `y` is the measurement in `MEASUREMENT_FIELDS` order (y[0] is ignored, `time_usec` is the
    frame time); `pilot` is the pilot's (p, q, r) rate command in rad/s.
    """
    try:  # fast path: plain rounding; struct refuses anything out of a field's range
        return packer.pack_many(_downlink_messages(round, round, round, time_usec, y, pilot))
    except (OverflowError, ValueError, struct.error):  # inf, NaN, out of range: saturate
        items = _downlink_messages(_int32, _clamp16, _uint16, time_usec, y, pilot)
        return b"".join(_pack_saturating(packer, spec, *values) for spec, values in items)


def _downlink_messages(
    i32: Callable[[float], int], i16: Callable[[float], int], u16: Callable[[float], int],
    time_usec: int, y, pilot,
) -> list[tuple[wire.MessageSpec, tuple]]:
    (_, p, q, r, alpha, beta, vt, u, v, w, phi, theta, psi, ax, ay, az, h) = (
        y.tolist() if isinstance(y, np.ndarray) else [float(x) for x in y]
    )
    # 3-2-1 Euler angles -> quaternion (body to NED)
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    quat = (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)
    # what the ground will have: float32 altitude and quaternion
    h32, qw, qx, qy, qz = _F5.unpack(_F5.pack(h, *quat))
    pressure, rho, temp = _isa(h32)  # the ground decodes V with the same density
    qw, qx, qy, qz = _normalized((qw, qx, qy, qz))
    c = _rotation_body_to_ned(qw, qx, qy, qz)
    vn = c[0] * u + c[1] * v + c[2] * w
    ve = c[3] * u + c[4] * v + c[5] * w
    vd = c[6] * u + c[7] * v + c[8] * w
    cas = vt * math.sqrt(rho / 1.225)
    t_ms = (time_usec // 1000) & 0xFFFFFFFF
    pc = pilot.tolist() if isinstance(pilot, np.ndarray) else [float(x) for x in pilot]
    return [
        (wire.HIL_SENSOR, (
            time_usec, ax, ay, az, p, q, r, 0.0, 0.0, 0.0, pressure * 0.01,
            0.005 * rho * vt * vt, h, temp - 273.15, HIL_SENSOR_FIELDS_UPDATED, 0)),
        (wire.HIL_STATE_QUATERNION, (
            time_usec, *quat, p, q, r, NOMINAL_ORIGIN[0], NOMINAL_ORIGIN[1], i32(h * 1000.0),
            i16(vn * 100.0), i16(ve * 100.0), i16(vd * 100.0), u16(cas * 100.0),
            u16(vt * 100.0), i16(ax * _MG_PER_MS2), i16(ay * _MG_PER_MS2),
            i16(az * _MG_PER_MS2))),
        (wire.AOA_SSA, (time_usec, alpha * _RAD2DEG, beta * _RAD2DEG)),
        (wire.LOCAL_POSITION_NED, (t_ms, _NAN, _NAN, -h, vn, ve, vd)),
        (wire.SET_ATTITUDE_TARGET, (
            t_ms, 1.0, 0.0, 0.0, 0.0, pc[0], pc[1], pc[2], 0.0,
            GROUND_SYSTEM_ID, GROUND_COMPONENT_ID, PILOT_TYPE_MASK)),
    ]


def _normalized(q: tuple[float, ...]) -> tuple[float, float, float, float]:
    qw, qx, qy, qz = q
    norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    return qw / norm, qx / norm, qy / norm, qz / norm


def decode_downlink(
    sensor: tuple, state: tuple, air: tuple, velocity: tuple, pilot: tuple
) -> DownlinkFrame:
    """Rebuild a `DownlinkFrame` from the wire values of its five messages (see module doc)."""
    time_usec, ax, ay, az, p, q, r = sensor[:7]
    qbar_hpa, h = sensor[11], sensor[12]
    rho = _isa(h)[1]
    vt = math.sqrt(max(0.0, 200.0 * qbar_hpa / rho))
    qw, qx, qy, qz = _normalized(state[1:5])
    phi = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    theta = math.asin(max(-1.0, min(1.0, 2 * (qw * qy - qz * qx))))
    psi = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    c = _rotation_body_to_ned(qw, qx, qy, qz)
    vn, ve, vd = velocity[4:7]
    u = c[0] * vn + c[3] * ve + c[6] * vd
    v = c[1] * vn + c[4] * ve + c[7] * vd
    w = c[2] * vn + c[5] * ve + c[8] * vd
    y = np.array((
        time_usec * 1e-6, p, q, r, air[1] * _DEG2RAD, air[2] * _DEG2RAD, vt,
        u, v, w, phi, theta, psi, ax, ay, az, h,
    ))
    return DownlinkFrame(time_usec, y, np.array(pilot[5:8]))


def encode_uplink(packer: wire.Packer, time_usec: int, surfaces: np.ndarray) -> bytes:
    """One datagram with HIL_ACTUATOR_CONTROLS for the frame at `time_usec`."""
    if len(surfaces) != N_SURFACES:
        raise ValueError(f"expected {N_SURFACES} surface commands, got {len(surfaces)}")
    values = surfaces.tolist() if isinstance(surfaces, np.ndarray) else list(surfaces)
    try:
        return packer.pack(wire.HIL_ACTUATOR_CONTROLS, time_usec, LOCKSTEP_FLAG, *values, HIL_MODE)
    except OverflowError:
        return _pack_saturating(
            packer, wire.HIL_ACTUATOR_CONTROLS, time_usec, LOCKSTEP_FLAG, *values, HIL_MODE
        )


def decode_uplink(values: tuple) -> UplinkFrame:
    """`UplinkFrame` from HIL_ACTUATOR_CONTROLS wire values."""
    return UplinkFrame(values[0], np.array(values[2:2 + N_SURFACES]))


class FrameAssembler:
    """Collects the five downlink messages of a frame on the ground side.

    Parts are kept per frame time (those stamped in ms matched on the frame time in ms) for
    the last `depth` frames; a frame is yielded once all five parts of the same time are in,
    so reordered or duplicated packets can never mix two frames.
    """

    _BY_USEC = (wire.HIL_SENSOR, wire.HIL_STATE_QUATERNION, wire.AOA_SSA)
    _BY_MS = (wire.LOCAL_POSITION_NED, wire.SET_ATTITUDE_TARGET)

    def __init__(self, depth: int = 4) -> None:
        self._depth = depth
        self._parts: dict[tuple[int, int], tuple] = {}  # (msgid, time key) -> values
        self._usec_ids = {s.msgid for s in self._BY_USEC}
        self._ms_ids = {s.msgid for s in self._BY_MS}

    def add_datagram(self, messages: list[wire.Message]) -> list[DownlinkFrame]:
        """Frames completed by the messages of one datagram (fast path: one whole frame)."""
        if len(messages) == 5:
            m0, m1, m2, m3, m4 = messages
            if (m0.spec is wire.HIL_SENSOR and m1.spec is wire.HIL_STATE_QUATERNION
                    and m2.spec is wire.AOA_SSA and m3.spec is wire.LOCAL_POSITION_NED
                    and m4.spec is wire.SET_ATTITUDE_TARGET):
                t = m0.values[0]
                t_ms = (t // 1000) & 0xFFFFFFFF
                if (m1.values[0] == t and m2.values[0] == t and m3.values[0] == t_ms
                        and m4.values[0] == t_ms):
                    return [decode_downlink(m0.values, m1.values, m2.values, m3.values,
                                            m4.values)]
        return [f for m in messages if (f := self.add(m)) is not None]

    def add(self, message: wire.Message) -> DownlinkFrame | None:
        msgid = message.spec.msgid
        values = message.values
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
