"""Ground-station telemetry: what MAVProxy or QGroundControl show while a run flies.

Sent fire-and-forget over UDP (default udp:127.0.0.1:14550; `harness run --telemetry URL`,
`--no-telemetry`) as system `system_id` / component 1, paced by SIM time (whatever the
speed-up of the run): HEARTBEAT and SYS_STATUS at 1 Hz, ATTITUDE, VFR_HUD and
GLOBAL_POSITION_INT (dead-reckoned from the nominal origin, the sim has no position) at
`rate_hz` (>= 10 Hz), STATUSTEXT for card events. The same packets go into the run's
link.tlog (sim-time stamps), so MAVLink log tools see a flying vehicle. Packets are framed
with `mavlink2.Packer` (byte-identical to pymavlink).

HEARTBEAT: MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_GENERIC, base mode armed + manual input + HIL
+ custom mode; custom_mode 4 (ACRO in the fixed-wing mode table ground stations use: the pilot
commands body rates, as on the AirSTAR cards); system status ACTIVE while the run flies, then
CRITICAL if it departed. SYS_STATUS: the gyro, accelerometer, magnetometer and static pressure
present, enabled and healthy; every other health bit set (no fault to report, e.g. no geofence
breach); battery unknown.
"""

from __future__ import annotations

import math
import socket
from collections.abc import Callable

import numpy as np

from harness.link import codec
from harness.link import mavlink2 as wire

DEFAULT_ENDPOINT = ("127.0.0.1", 14550)
MAV_TYPE_FIXED_WING = 1
MAV_AUTOPILOT_GENERIC = 0
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_HIL_ENABLED = 32
MAV_MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MAV_MODE_FLAG_SAFETY_ARMED = 128
BASE_MODE = (MAV_MODE_FLAG_SAFETY_ARMED | MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
             | MAV_MODE_FLAG_HIL_ENABLED | MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
CUSTOM_MODE_ACRO = 4  # fixed-wing (ArduPlane) mode table: body-rate commands from the pilot
MAV_STATE_ACTIVE = 4
MAV_STATE_CRITICAL = 5
SENSORS_PRESENT = 0b1111  # MAV_SYS_STATUS_SENSOR 3D gyro, 3D accel, 3D mag, absolute pressure
SENSORS_HEALTHY = 0xFFFFFFFF  # a clear health bit means a fault (MAVProxy: "fence breach")
MAV_SEVERITY = {"emergency": 0, "alert": 1, "critical": 2, "error": 3, "warning": 4,
                "notice": 5, "info": 6, "debug": 7}

_ATTITUDE = wire.spec_of("ATTITUDE")
_VFR_HUD = wire.spec_of("VFR_HUD")
_GLOBAL_POSITION_INT = wire.spec_of("GLOBAL_POSITION_INT")
_SYS_STATUS = wire.spec_of("SYS_STATUS")
_STATUSTEXT = wire.STATUSTEXT
_EARTH_RADIUS_M = 6_378_137.0
_I = {name: i for i, name in enumerate(codec.MEASUREMENT_FIELDS)}


def parse_telemetry_url(text: str) -> tuple[str, int]:
    """``udp:HOST:PORT`` of a ground station -> (IPv4 address, port); HarnessError if bad."""
    from harness.errors import HarnessError
    from harness.link.transport import parse_udp_endpoint

    host, port = parse_udp_endpoint(text)
    if port == 0:
        raise HarnessError(f"bad telemetry URL {text!r}: port 0 cannot be sent to")
    try:
        address = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)[0][4][0]
    except (OSError, UnicodeError) as exc:
        raise HarnessError(f"bad telemetry URL {text!r}: {exc}") from None
    return address, port


class GroundStationTelemetry:
    """Publishes the aircraft's state to a ground station; call `frame` once per sim frame.

    endpoint: (host, port) to send to, None: send nothing. record(packet, sim_time_usec):
    also called with every packet (the run's .tlog), or None.
    """

    def __init__(
        self, dt: float, endpoint: tuple[str, int] | None = DEFAULT_ENDPOINT,
        rate_hz: float = 10.0, system_id: int = codec.AIRCRAFT_SYSTEM_ID,
        record: Callable[[bytes, int], None] | None = None,
    ) -> None:
        if not rate_hz >= 10.0:
            raise ValueError(f"ground-station telemetry must run at >= 10 Hz, got {rate_hz}")
        if not 1 <= system_id <= 255:
            raise ValueError(f"MAVLink system id must be in 1..255, got {system_id}")
        self.endpoint = endpoint
        self.every = max(1, int(math.floor(1.0 / (rate_hz * dt) + 1e-9)))
        self.heartbeat_every = max(1, int(round(1.0 / dt)))  # 1 Hz of sim time
        self.dt = dt
        self.system_id = system_id
        self._record = record
        self._sock = None
        if endpoint is not None:
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._sock.setblocking(False)
        self._packer = wire.Packer(system_id, codec.AIRCRAFT_COMPONENT_ID)
        self._lat = codec.NOMINAL_ORIGIN[0] * 1e-7
        self._lon = codec.NOMINAL_ORIGIN[1] * 1e-7
        self._h0: float | None = None
        self._k = 0
        self._t_usec = 0
        self.state = MAV_STATE_ACTIVE
        self.sent = 0

    def _send(self, packet: bytes) -> None:
        if self._record is not None:
            self._record(packet, self._t_usec)
        if self._sock is None:
            return
        try:
            self._sock.sendto(packet, self.endpoint)
            self.sent += 1
        except OSError:
            pass  # nobody listening is fine

    def heartbeat(self) -> None:
        """HEARTBEAT and SYS_STATUS (sent at 1 Hz by `frame`; call it for a state change)."""
        pk = self._packer.pack
        self._send(pk(wire.HEARTBEAT, CUSTOM_MODE_ACRO, MAV_TYPE_FIXED_WING,
                      MAV_AUTOPILOT_GENERIC, BASE_MODE, self.state, 3))
        self._send(pk(_SYS_STATUS, SENSORS_PRESENT, SENSORS_PRESENT, SENSORS_HEALTHY, 0,
                      65535, -1, 0, 0, 0, 0, 0, 0, -1, 0, 0, 0))

    def frame(self, y: np.ndarray, throttle: float) -> None:
        """Measurement y (17,) (y[0]: sim time, s) of this frame; sends what is due."""
        k = self._k
        self._k += 1
        self._t_usec = int(round(float(y[0]) * 1e6)) if math.isfinite(y[0]) else self._t_usec
        if k % self.heartbeat_every == 0:
            self.heartbeat()
        if k % self.every:
            return
        if not np.all(np.isfinite(y)):
            self.status("aircraft state is not finite", "critical")
            return
        if self._h0 is None:
            self._h0 = float(y[_I["h"]])
        phi, theta, psi = (float(y[_I[n]]) for n in ("phi", "theta", "psi"))
        u, v, w = (float(y[_I[n]]) for n in ("u", "v", "w"))
        qw, qx, qy, qz = codec._euler_to_quaternion(phi, theta, psi)
        c = codec._rotation_body_to_ned(qw, qx, qy, qz)
        vn, ve, vd = (c[3 * i] * u + c[3 * i + 1] * v + c[3 * i + 2] * w for i in range(3))
        span = self.every * self.dt  # dead reckoning over one telemetry period
        self._lat += math.degrees(vn * span / _EARTH_RADIUS_M)
        self._lon += math.degrees(
            ve * span / (_EARTH_RADIUS_M * math.cos(math.radians(self._lat)))
        )
        t_ms = (self._t_usec // 1000) & 0xFFFFFFFF
        h = float(y[_I["h"]])
        heading_cdeg = int(round(math.degrees(psi) * 100)) % 36000  # MAVLink: 0..359.99 deg
        pk = self._packer.pack
        # ATTITUDE.yaw in (-pi, pi] as MAVLink specifies (the recorded psi is unwrapped)
        yaw = math.atan2(math.sin(psi), math.cos(psi))
        self._send(pk(_ATTITUDE, t_ms, phi, theta, yaw, float(y[1]), float(y[2]), float(y[3])))
        self._send(pk(_VFR_HUD, float(y[_I["V"]]), math.hypot(vn, ve), h, -vd,
                      heading_cdeg // 100, max(0, min(100, int(round(throttle * 100))))))
        self._send(pk(_GLOBAL_POSITION_INT, t_ms, int(round(self._lat * 1e7)),
                      int(round(self._lon * 1e7)), int(round(h * 1000)),
                      int(round((h - self._h0) * 1000)), codec._clamp16(vn * 100),
                      codec._clamp16(ve * 100), codec._clamp16(vd * 100), heading_cdeg))

    def status(self, text: str, severity: str = "info") -> None:
        """A card event as STATUSTEXT (truncated to MAVLink's 50 characters)."""
        raw = text.encode("ascii", "replace")[:50]
        self._send(self._packer.pack(_STATUSTEXT, MAV_SEVERITY[severity], raw, 0, 0))

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
