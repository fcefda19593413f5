"""Sans-IO codec of the control link: frames <-> MAVLink 2 messages; defines the wire precision.

Downlink (aircraft -> ground), one datagram per frame k, keyed on the frame time ``time_usec``:

==================  ==========================================  ============================
measurement         MAVLink field                               wire precision
==================  ==========================================  ============================
t                   every message's ``time_usec``               1 us (integer)
p, q, r             HIL_SENSOR.x/y/zgyro (rad/s)                float32
ax, ay, az          HIL_SENSOR.x/y/zacc (m/s^2, body)           float32
h                   HIL_SENSOR.pressure_alt (m)                 float32
alpha, beta         AOA_SSA.AOA / SSA (deg; ardupilotmega)      float32 of the value in deg
phi, theta, psi     HIL_STATE_QUATERNION.attitude_quaternion    float32 quaternion (3-2-1)
V                   HIL_STATE_QUATERNION.true_airspeed (cm/s)   0.01 m/s (uint16)
u, v, w             HIL_STATE_QUATERNION.vx/vy/vz (NED, cm/s)   ~0.01 m/s (int16 cm/s NED,
                    rotated back to body axes on the ground      rotated with the wire
                    with the wire quaternion                     quaternion)
pilot p,q,r cmd     SET_ATTITUDE_TARGET.body_roll/pitch/        float32; ``time_boot_ms`` =
                    yaw_rate (rad/s), type_mask ignores          frame time in ms (frames
                    attitude and thrust                          must be >= 1 ms apart)
==================  ==========================================  ============================

HIL_SENSOR also carries ISA static/dynamic pressure and temperature at h (informative, for
ground stations and .tlogs; the ground does not decode them), HIL_STATE_QUATERNION the
accelerations in mG, the altitude in mm and a fixed nominal position (the sim has no
latitude/longitude; `NOMINAL_ORIGIN` is the sim's initial position).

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
from dataclasses import dataclass
from functools import partial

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


@dataclass(frozen=True)
class DownlinkFrame:
    """What the ground receives for frame k: sim time (us), measurement (17,), pilot rates (3,)."""

    time_usec: int
    measurement: np.ndarray
    pilot_rates: np.ndarray


@dataclass(frozen=True)
class UplinkFrame:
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
    """One datagram with HIL_SENSOR, HIL_STATE_QUATERNION, AOA_SSA and SET_ATTITUDE_TARGET.

    `y` is the measurement in `MEASUREMENT_FIELDS` order (y[0] is ignored, `time_usec` is the
    frame time); `pilot` is the pilot's (p, q, r) rate command in rad/s.
    """
    try:  # fast path: plain rounding; struct refuses anything out of a field's range
        return _encode_downlink(packer.pack, round, round, round, time_usec, y, pilot)
    except (OverflowError, ValueError, struct.error):  # inf, NaN, out of range: saturate
        return _encode_downlink(partial(_pack_saturating, packer), _int32, _clamp16, _uint16,
                                time_usec, y, pilot)


def _encode_downlink(
    pack: Callable[..., bytes], i32: Callable[[float], int], i16: Callable[[float], int],
    u16: Callable[[float], int], time_usec: int, y, pilot,
) -> bytes:
    (_, p, q, r, alpha, beta, vt, u, v, w, phi, theta, psi, ax, ay, az, h) = (
        y.tolist() if isinstance(y, np.ndarray) else [float(x) for x in y]
    )
    pressure, rho, temp = _isa(h)
    sensor = pack(
        wire.HIL_SENSOR, time_usec, ax, ay, az, p, q, r, 0.0, 0.0, 0.0,
        pressure * 0.01, 0.005 * rho * vt * vt, h, temp - 273.15, HIL_SENSOR_FIELDS_UPDATED, 0,
    )
    qw, qx, qy, qz = _euler_to_quaternion(phi, theta, psi)
    c = _rotation_body_to_ned(qw, qx, qy, qz)
    vn = c[0] * u + c[1] * v + c[2] * w
    ve = c[3] * u + c[4] * v + c[5] * w
    vd = c[6] * u + c[7] * v + c[8] * w
    cas = vt * math.sqrt(rho / 1.225)
    state = pack(
        wire.HIL_STATE_QUATERNION, time_usec, qw, qx, qy, qz, p, q, r,
        NOMINAL_ORIGIN[0], NOMINAL_ORIGIN[1], i32(h * 1000.0),
        i16(vn * 100.0), i16(ve * 100.0), i16(vd * 100.0), u16(cas * 100.0), u16(vt * 100.0),
        i16(ax * _MG_PER_MS2), i16(ay * _MG_PER_MS2), i16(az * _MG_PER_MS2),
    )
    air = pack(wire.AOA_SSA, time_usec, alpha * _RAD2DEG, beta * _RAD2DEG)
    pc = pilot.tolist() if isinstance(pilot, np.ndarray) else [float(x) for x in pilot]
    pilot_msg = pack(
        wire.SET_ATTITUDE_TARGET, (time_usec // 1000) & 0xFFFFFFFF, 1.0, 0.0, 0.0, 0.0,
        pc[0], pc[1], pc[2], 0.0,
        GROUND_SYSTEM_ID, GROUND_COMPONENT_ID, PILOT_TYPE_MASK,
    )
    return sensor + state + air + pilot_msg


def decode_downlink(
    sensor: tuple, state: tuple, air: tuple, pilot: tuple
) -> DownlinkFrame:
    """Rebuild a `DownlinkFrame` from the wire values of its four messages (see module doc)."""
    time_usec = sensor[0]
    _, ax, ay, az, p, q, r = sensor[:7]
    h = sensor[12]
    qw, qx, qy, qz = state[1:5]
    norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw, qx, qy, qz = qw / norm, qx / norm, qy / norm, qz / norm
    phi = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    theta = math.asin(max(-1.0, min(1.0, 2 * (qw * qy - qz * qx))))
    psi = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    c = _rotation_body_to_ned(qw, qx, qy, qz)
    vn, ve, vd = state[11] * 0.01, state[12] * 0.01, state[13] * 0.01
    u = c[0] * vn + c[3] * ve + c[6] * vd
    v = c[1] * vn + c[4] * ve + c[7] * vd
    w = c[2] * vn + c[5] * ve + c[8] * vd
    y = np.array((
        time_usec * 1e-6, p, q, r, air[1] * _DEG2RAD, air[2] * _DEG2RAD, state[15] * 0.01,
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
    """Collects the four downlink messages of a frame on the ground side.

    Parts are kept per frame time (the pilot's message per ms of frame time) for the last
    `depth` frame times; a frame is yielded once all four parts of the same time are in, so
    reordered or duplicated packets can never mix two frames.
    """

    _HIL = (wire.HIL_SENSOR.msgid, wire.HIL_STATE_QUATERNION.msgid, wire.AOA_SSA.msgid)
    _PILOT = wire.SET_ATTITUDE_TARGET.msgid

    def __init__(self, depth: int = 4) -> None:
        self._depth = depth
        self._parts: dict[int, dict[int, tuple]] = {}  # time_usec -> msgid -> values
        self._pilot: dict[int, tuple] = {}  # time_boot_ms -> values

    def add_datagram(self, messages: list[wire.Message]) -> list[DownlinkFrame]:
        """Frames completed by the messages of one datagram (fast path: one whole frame)."""
        if len(messages) == 4:
            sensor, state, air, pilot = messages
            if (sensor.spec is wire.HIL_SENSOR and state.spec is wire.HIL_STATE_QUATERNION
                    and air.spec is wire.AOA_SSA and pilot.spec is wire.SET_ATTITUDE_TARGET):
                t = sensor.values[0]
                if (state.values[0] == t and air.values[0] == t
                        and pilot.values[0] == (t // 1000) & 0xFFFFFFFF):
                    return [decode_downlink(sensor.values, state.values, air.values,
                                            pilot.values)]
        return [f for m in messages if (f := self.add(m)) is not None]

    def add(self, message: wire.Message) -> DownlinkFrame | None:
        msgid = message.spec.msgid
        values = message.values
        if msgid == self._PILOT:
            key_ms = values[0]
            self._pilot[key_ms] = values
            if len(self._pilot) > self._depth:
                del self._pilot[next(iter(self._pilot))]
            t = next((t for t in self._parts if (t // 1000) & 0xFFFFFFFF == key_ms), None)
            if t is None:
                return None
        elif msgid in self._HIL:
            t = values[0]
            parts = self._parts.get(t)
            if parts is None:
                parts = self._parts[t] = {}
                if len(self._parts) > self._depth:
                    del self._parts[next(iter(self._parts))]
            parts[msgid] = values
        else:
            return None
        parts = self._parts[t]
        pilot = self._pilot.get((t // 1000) & 0xFFFFFFFF)
        if len(parts) < 3 or pilot is None:
            return None
        del self._parts[t]
        del self._pilot[(t // 1000) & 0xFFFFFFFF]
        return decode_downlink(
            parts[wire.HIL_SENSOR.msgid], parts[wire.HIL_STATE_QUATERNION.msgid],
            parts[wire.AOA_SSA.msgid], pilot,
        )
