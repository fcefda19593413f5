"""Ground-station telemetry: what MAVProxy or QGroundControl show while a run flies.

Sent fire-and-forget over UDP (default udp:127.0.0.1:14550) as system 1 / component 1 at
`rate_hz` of SIM time (>= 10 Hz): HEARTBEAT (MAV_TYPE_FIXED_WING), ATTITUDE, VFR_HUD,
GLOBAL_POSITION_INT (dead-reckoned from the nominal origin, the sim has no position) and
SYS_STATUS every tick, STATUSTEXT for card events. Packets are framed with `mavlink2.Packer`
(byte-identical to pymavlink).
"""

from __future__ import annotations

import math
import socket

import numpy as np

from harness.link import codec
from harness.link import mavlink2 as wire

DEFAULT_ENDPOINT = ("127.0.0.1", 14550)
MAV_TYPE_FIXED_WING = 1
MAV_AUTOPILOT_GENERIC = 0
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_MODE_FLAG_HIL_ENABLED = 32
MAV_STATE_ACTIVE = 4
MAV_SEVERITY = {"emergency": 0, "alert": 1, "critical": 2, "error": 3, "warning": 4,
                "notice": 5, "info": 6, "debug": 7}

_ATTITUDE = wire.spec_of("ATTITUDE")
_VFR_HUD = wire.spec_of("VFR_HUD")
_GLOBAL_POSITION_INT = wire.spec_of("GLOBAL_POSITION_INT")
_SYS_STATUS = wire.spec_of("SYS_STATUS")
_STATUSTEXT = wire.spec_of("STATUSTEXT")
_EARTH_RADIUS_M = 6_378_137.0
_I = {name: i for i, name in enumerate(codec.MEASUREMENT_FIELDS)}


class GroundStationTelemetry:
    """Publishes the aircraft's state to a ground station; call `frame` once per sim frame."""

    def __init__(
        self, dt: float, endpoint: tuple[str, int] = DEFAULT_ENDPOINT, rate_hz: float = 10.0,
    ) -> None:
        if rate_hz < 10.0:
            raise ValueError(f"ground-station telemetry must run at >= 10 Hz, got {rate_hz}")
        self.endpoint = endpoint
        self.every = max(1, int(math.floor(1.0 / (rate_hz * dt) + 1e-9)))
        self.dt = dt
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)
        self._packer = wire.Packer(codec.AIRCRAFT_SYSTEM_ID, codec.AIRCRAFT_COMPONENT_ID)
        self._lat = codec.NOMINAL_ORIGIN[0] * 1e-7
        self._lon = codec.NOMINAL_ORIGIN[1] * 1e-7
        self._h0: float | None = None
        self._k = 0
        self.sent = 0

    def _send(self, packet: bytes) -> None:
        try:
            self._sock.sendto(packet, self.endpoint)
            self.sent += 1
        except OSError:
            pass  # nobody listening is fine

    def frame(self, y: np.ndarray, throttle: float) -> None:
        """Measurement y (17,) of this frame; sends a telemetry burst every `every` frames."""
        k = self._k
        self._k += 1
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
        t_ms = int(round(float(y[0]) * 1000.0)) & 0xFFFFFFFF
        h = float(y[_I["h"]])
        pk = self._packer.pack
        self._send(pk(wire.HEARTBEAT, 0, MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_GENERIC,
                      MAV_MODE_FLAG_SAFETY_ARMED | MAV_MODE_FLAG_HIL_ENABLED, MAV_STATE_ACTIVE, 3))
        self._send(pk(_ATTITUDE, t_ms, phi, theta, psi, float(y[1]), float(y[2]), float(y[3])))
        heading = int(round(math.degrees(psi))) % 360
        self._send(pk(_VFR_HUD, float(y[_I["V"]]), math.hypot(vn, ve), h, -vd, heading,
                      max(0, min(100, int(round(throttle * 100))))))
        self._send(pk(_GLOBAL_POSITION_INT, t_ms, int(round(self._lat * 1e7)),
                      int(round(self._lon * 1e7)), int(round(h * 1000)),
                      int(round((h - self._h0) * 1000)), codec._clamp16(vn * 100),
                      codec._clamp16(ve * 100), codec._clamp16(vd * 100),
                      int(round(math.degrees(psi) * 100)) % 36000))
        sensors = 0b1111  # gyro, accel, mag, abs pressure (MAV_SYS_STATUS_SENSOR bits 0-3)
        self._send(pk(_SYS_STATUS, sensors, sensors, sensors, 0, 0, -1, 0, 0, 0, 0, 0, 0, -1,
                      0, 0, 0))

    def status(self, text: str, severity: str = "info") -> None:
        """A card event as STATUSTEXT (truncated to MAVLink's 50 characters)."""
        raw = text.encode("ascii", "replace")[:50]
        self._send(self._packer.pack(_STATUSTEXT, MAV_SEVERITY[severity], raw, 0, 0))

    def close(self) -> None:
        self._sock.close()
