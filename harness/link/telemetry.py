"""Ground-station telemetry: what MAVProxy, QGroundControl or MAVSDK show while a run flies.

Sent to every ground station of `harness run --telemetry URL` (repeatable; pymavlink's URL
forms, `harness.link.gcs`; default udpout:127.0.0.1:14550, `--no-telemetry` for none) as
system `system_id` / component 1, paced by SIM time (whatever the speed-up of the run):
HEARTBEAT, SYS_STATUS, HOME_POSITION and EXTENDED_SYS_STATE at 1 Hz; ATTITUDE, VFR_HUD,
GLOBAL_POSITION_INT and GPS_RAW_INT at `rate_hz` (>= 10 Hz); STATUSTEXT for card events;
NAMED_VALUE_FLOAT for the in-flight margin estimates (`harness.flight.in_flight_margins`).
The same packets go into the run's link.tlog (sim-time stamps), so MAVLink log tools see a
flying vehicle. Packets are framed with `mavlink2.Packer` (byte-identical to pymavlink).

Mode convention: ArduPlane's. HEARTBEAT says MAV_TYPE_FIXED_WING and
MAV_AUTOPILOT_ARDUPILOTMEGA, base mode armed + manual input + HIL + custom mode, custom_mode
4 = ACRO: the fixed-wing rate mode (the pilot's stick commands body rates, as on the AirSTAR
cards) in the one mode table that QGroundControl, MAVProxy, pymavlink and MAVSDK all decode
for a fixed wing from the HEARTBEAT alone (MAVSDK reads a GENERIC autopilot's custom mode
as PX4's packed main/sub mode, where 4 is no mode: "UNKNOWN"). System status ACTIVE while
the run flies, CRITICAL if it departed.

Position: dead-reckoned from `codec.NOMINAL_ORIGIN` with the sim's NED velocity (the sim
flies no latitude/longitude); GPS_RAW_INT reports it as a 3D fix (accuracy and satellites
unknown, as MAVLink allows), HOME_POSITION is where the run started, EXTENDED_SYS_STATE says
in the air (a card starts and ends airborne). SYS_STATUS: what the sim gives the law is
present, enabled and healthy (3D gyro and accelerometer, heading standing for the
magnetometer, static and differential pressure, the emulated GPS, the attitude solution, the
surface outputs, pre-arm checks); the RC receiver (the ground station's stick, `pilot`) is
present only on a piloted run and healthy only while its stick is live; nothing else is
present. Every other health bit is set: a clear one reports a fault (MAVProxy announces
"fence breach" for a clear geofence bit, present or not). Battery unknown.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from harness.link import codec
from harness.link import mavlink2 as wire
from harness.link.gcs import DEFAULT_URL, GcsEndpoint, GcsUrl, endpoint

DEFAULT_TELEMETRY: tuple[GcsUrl, ...] = (GcsUrl("udpout", "127.0.0.1", 14550, DEFAULT_URL),)
MAV_TYPE_FIXED_WING = 1
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_HIL_ENABLED = 32
MAV_MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MAV_MODE_FLAG_SAFETY_ARMED = 128
BASE_MODE = (MAV_MODE_FLAG_SAFETY_ARMED | MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
             | MAV_MODE_FLAG_HIL_ENABLED | MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
CUSTOM_MODE_ACRO = 4  # ArduPlane's mode table: body-rate commands from the pilot
MAV_STATE_ACTIVE = 4
MAV_STATE_CRITICAL = 5
MAV_LANDED_STATE_IN_AIR = 2
GPS_FIX_TYPE_3D_FIX = 3
# MAV_SYS_STATUS bits of what the sim provides: 3D gyro 1, 3D accel 2, 3D mag 4 (psi),
# absolute pressure 8 (h), differential pressure 16 (V), GPS 32, motor outputs 0x8000,
# AHRS 0x200000 (phi, theta, psi), pre-arm check 0x10000000
SENSORS_PRESENT = 0b11_1111 | 0x8000 | 0x200000 | 0x10000000
SENSOR_RC_RECEIVER = 0x10000
MAV_SEVERITY = {"emergency": 0, "alert": 1, "critical": 2, "error": 3, "warning": 4,
                "notice": 5, "info": 6, "debug": 7}

_ATTITUDE = wire.spec_of("ATTITUDE")
_VFR_HUD = wire.spec_of("VFR_HUD")
_GLOBAL_POSITION_INT = wire.spec_of("GLOBAL_POSITION_INT")
_GPS_RAW_INT = wire.spec_of("GPS_RAW_INT")
_HOME_POSITION = wire.spec_of("HOME_POSITION")
_EXTENDED_SYS_STATE = wire.spec_of("EXTENDED_SYS_STATE")
_SYS_STATUS = wire.spec_of("SYS_STATUS")
_STATUSTEXT = wire.STATUSTEXT
_NAMED_VALUE_FLOAT = wire.spec_of("NAMED_VALUE_FLOAT")
NAME_CHARS = 10  # NAMED_VALUE_FLOAT.name
_EARTH_RADIUS_M = 6_378_137.0
_UNKNOWN_U16 = 65535
_I = {name: i for i, name in enumerate(codec.MEASUREMENT_FIELDS)}


class GroundStationTelemetry:
    """Publishes the aircraft's state to ground stations; call `frame` once per sim frame.

    endpoints: the ground stations (`harness.link.gcs`), () for none. record(packet,
    sim_time_usec): also called with every packet (the run's .tlog), or None. piloted: the
    run takes a stick from the first ground station (SYS_STATUS then has an RC receiver,
    healthy while `stick_live`).
    """

    def __init__(
        self, dt: float, endpoints: Sequence[GcsUrl] = DEFAULT_TELEMETRY,
        rate_hz: float = 10.0, system_id: int = codec.AIRCRAFT_SYSTEM_ID,
        record: Callable[[bytes, int], None] | None = None, piloted: bool = False,
    ) -> None:
        if not rate_hz >= 10.0:
            raise ValueError(f"ground-station telemetry must run at >= 10 Hz, got {rate_hz}")
        if not 1 <= system_id <= 255:
            raise ValueError(f"MAVLink system id must be in 1..255, got {system_id}")
        self.every = max(1, int(math.floor(1.0 / (rate_hz * dt) + 1e-9)))
        self.heartbeat_every = max(1, int(round(1.0 / dt)))  # 1 Hz of sim time
        self.dt = dt
        self.system_id = system_id
        self._record = record
        self.links: list[GcsEndpoint] = [endpoint(url) for url in endpoints]
        self._packer = wire.Packer(system_id, codec.AIRCRAFT_COMPONENT_ID)
        self._lat = codec.NOMINAL_ORIGIN[0] * 1e-7
        self._lon = codec.NOMINAL_ORIGIN[1] * 1e-7
        self._h0: float | None = None
        self._k = 0
        self._t_usec = 0
        self.state = MAV_STATE_ACTIVE
        self.piloted = piloted
        self.stick_live = False

    def _send(self, packet: bytes) -> None:
        if self._record is not None:
            self._record(packet, self._t_usec)
        for link in self.links:
            link.send(packet)

    def sys_status(self) -> None:
        """SYS_STATUS: the sensors the sim provides (and the stick of a piloted run)."""
        present = SENSORS_PRESENT | (SENSOR_RC_RECEIVER if self.piloted else 0)
        healthy = 0xFFFFFFFF & ~(0 if self.piloted and self.stick_live else SENSOR_RC_RECEIVER)
        self._send(self._packer.pack(_SYS_STATUS, present, present, healthy, 0, _UNKNOWN_U16,
                                     -1, 0, 0, 0, 0, 0, 0, -1, 0, 0, 0))

    def heartbeat(self) -> None:
        """HEARTBEAT, SYS_STATUS, HOME_POSITION and EXTENDED_SYS_STATE (sent at 1 Hz by
        `frame`; call it for a state change)."""
        pk = self._packer.pack
        self._send(pk(wire.HEARTBEAT, CUSTOM_MODE_ACRO, MAV_TYPE_FIXED_WING,
                      MAV_AUTOPILOT_ARDUPILOTMEGA, BASE_MODE, self.state, 3))
        self.sys_status()
        if self._h0 is not None:
            lat0, lon0 = codec.NOMINAL_ORIGIN
            self._send(pk(_HOME_POSITION, lat0, lon0, int(round(self._h0 * 1000)),
                          0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, self._t_usec))
        self._send(pk(_EXTENDED_SYS_STATE, 0, MAV_LANDED_STATE_IN_AIR))

    def frame(self, y: np.ndarray, throttle: float) -> None:
        """Measurement y (17,) (y[0]: sim time, s) of this frame; sends what is due."""
        k = self._k
        self._k += 1
        self._t_usec = int(round(float(y[0]) * 1e6)) if math.isfinite(y[0]) else self._t_usec
        if self._h0 is None and math.isfinite(y[_I["h"]]):
            self._h0 = float(y[_I["h"]])  # home: where the run started
        if k % self.heartbeat_every == 0:
            self.heartbeat()
        if k % self.every:
            return
        if not np.all(np.isfinite(y)):
            self.status("aircraft state is not finite", "critical")
            return
        phi, theta, psi = (float(y[_I[n]]) for n in ("phi", "theta", "psi"))
        u, v, w = (float(y[_I[n]]) for n in ("u", "v", "w"))
        qw, qx, qy, qz = codec._euler_to_quaternion(phi, theta, psi)
        c = codec._rotation_body_to_ned(qw, qx, qy, qz)
        vn, ve, vd = (c[3 * i] * u + c[3 * i + 1] * v + c[3 * i + 2] * w for i in range(3))
        t_ms = (self._t_usec // 1000) & 0xFFFFFFFF
        h = float(y[_I["h"]])
        heading_cdeg = int(round(math.degrees(psi) * 100)) % 36000  # MAVLink: 0..359.99 deg
        ground_speed = math.hypot(vn, ve)
        course_cdeg = int(round(math.degrees(math.atan2(ve, vn)) * 100)) % 36000
        lat, lon, alt_mm = int(round(self._lat * 1e7)), int(round(self._lon * 1e7)), int(
            round(h * 1000))
        pk = self._packer.pack
        # ATTITUDE.yaw in (-pi, pi] as MAVLink specifies (the recorded psi is unwrapped)
        yaw = math.atan2(math.sin(psi), math.cos(psi))
        self._send(pk(_ATTITUDE, t_ms, phi, theta, yaw, float(y[1]), float(y[2]), float(y[3])))
        self._send(pk(_VFR_HUD, float(y[_I["V"]]), ground_speed, h, -vd,
                      heading_cdeg // 100, max(0, min(100, int(round(throttle * 100))))))
        self._send(pk(_GLOBAL_POSITION_INT, t_ms, lat, lon, alt_mm,
                      int(round((h - self._h0) * 1000)), codec._clamp16(vn * 100),
                      codec._clamp16(ve * 100), codec._clamp16(vd * 100), heading_cdeg))
        # GPS_RAW_INT: eph, epv unknown (UINT16_MAX), satellites unknown (UINT8_MAX)
        self._send(pk(_GPS_RAW_INT, self._t_usec, lat, lon, alt_mm, _UNKNOWN_U16,
                      _UNKNOWN_U16, min(_UNKNOWN_U16 - 1, int(round(ground_speed * 100))),
                      course_cdeg, GPS_FIX_TYPE_3D_FIX, 255, 0, 0, 0, 0, 0, 0))
        span = self.every * self.dt  # dead reckoning to the next telemetry period
        self._lat += math.degrees(vn * span / _EARTH_RADIUS_M)
        self._lon += math.degrees(
            ve * span / (_EARTH_RADIUS_M * math.cos(math.radians(self._lat)))
        )

    def status(self, text: str, severity: str = "info") -> None:
        """A card event as STATUSTEXT (truncated to MAVLink's 50 characters)."""
        raw = text.encode("ascii", "replace")[:50]
        self._send(self._packer.pack(_STATUSTEXT, MAV_SEVERITY[severity], raw, 0, 0))

    def named_values(self, values: dict[str, float], time_s: float) -> None:
        """One NAMED_VALUE_FLOAT per (name <= 10 characters, value) (float32 on the wire),
        ``time_boot_ms`` = `time_s` (sim time the values are of)."""
        t_ms = int(round(time_s * 1e3)) & 0xFFFFFFFF
        for name, value in values.items():
            raw = name.encode("ascii")
            if len(raw) > NAME_CHARS:
                raise ValueError(f"NAMED_VALUE_FLOAT name {name!r} is over {NAME_CHARS} chars")
            self._send(self._packer.pack(_NAMED_VALUE_FLOAT, t_ms, float(value), raw))

    def close(self) -> None:
        """Stop publishing (the endpoints stay open for the process's next run)."""
        self.links = []
