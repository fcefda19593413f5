"""MAVSDK's view of a run (issue 19): MAVSDK 3.x with its bundled mavsdk_server listens where
`harness run --realtime` publishes, and sees a connected fixed wing in ACRO, with a GPS fix,
its position, its home and in the air, while the card flies (real tool, real sockets)."""

from __future__ import annotations

import asyncio
import socket
import sys
from pathlib import Path

import pytest

# not skipped when missing: the test extra installs it ('mavsdk>=3,<4'), and CI must run this

# one run (one vehicle: a System is the first one MAVSDK discovers) of 8 s of wall time,
# long enough for mavsdk_server to start, discover it and serve every stream
CARD = """
id: mavsdk-watch
title: "A run for MAVSDK to watch"
objective: "Fly long enough in real time for a ground station to connect and see it."
condition: {alt_ft: 800, alpha_deg: 3.0}
controllers:
  - {name: baseline, law: baseline}
duration_s: 8
inputs:
  q:
    - {kind: doublet, start_s: 2.0, width_s: 0.5, amplitude_deg_s: 5.0}
environment: {seed: 5}
"""


def _free_port(kind: int) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _first(stream, accept=lambda v: True, timeout_s: float = 20.0):
    """The first value of a MAVSDK stream that `accept` takes (the vehicle's view at that
    moment), or a failure naming what never came."""
    async def first():
        async for value in stream:
            if accept(value):
                return value
    return await asyncio.wait_for(first(), timeout_s)


async def _watch(results: Path) -> tuple[dict, int, str]:
    from mavsdk import System

    card = results.parent / "mavsdk_watch.yaml"
    card.write_text(CARD)
    port = _free_port(socket.SOCK_DGRAM)
    drone = System(port=_free_port(socket.SOCK_STREAM))  # its own gRPC port: tests run beside
    run = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "harness.cli", "run", str(card), "--results", str(results),
        "--realtime", "--no-progress", "--telemetry", f"udpout:127.0.0.1:{port}",
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE)
    seen: dict = {}
    try:
        await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{port}"), 120)
        t = drone.telemetry
        seen["connected"] = (await _first(drone.core.connection_state(),
                                          lambda s: s.is_connected)).is_connected
        names = ("flight_mode", "health", "in_air", "gps_info", "position", "home", "armed")
        values = await asyncio.gather(
            _first(t.flight_mode()),
            _first(t.health(), lambda h: h.is_global_position_ok and h.is_home_position_ok),
            _first(t.in_air()), _first(t.gps_info()), _first(t.position()), _first(t.home()),
            _first(t.armed()))
        seen.update(zip(names, values, strict=True))
        seen["running"] = run.returncode is None  # all of it seen during the run
    finally:
        out, err = await asyncio.wait_for(run.communicate(), 300)
        drone._stop_mavsdk_server()
        del drone  # now, not at interpreter exit (its __del__ imports)
    return seen, run.returncode, err.decode(errors="replace")


def test_mavsdk_sees_a_fixed_wing_in_acro_with_position_home_and_in_air(tmp_path):
    from mavsdk.telemetry import FixType, FlightMode

    seen, code, err = asyncio.run(_watch(tmp_path / "r"))
    assert code == 0, err
    assert seen["connected"] and seen["running"], seen
    assert seen["flight_mode"] == FlightMode.ACRO  # not UNKNOWN
    health = seen["health"]
    assert health.is_global_position_ok and health.is_local_position_ok
    assert health.is_home_position_ok and health.is_armable
    assert health.is_gyrometer_calibration_ok and health.is_accelerometer_calibration_ok
    assert seen["in_air"] is True and seen["armed"] is True
    assert seen["gps_info"].fix_type == FixType.FIX_3D
    home, position = seen["home"], seen["position"]
    assert home.latitude_deg == pytest.approx(37.087) and home.longitude_deg == pytest.approx(
        -76.3813)  # the nominal origin, where the run started
    assert position.absolute_altitude_m == pytest.approx(home.absolute_altitude_m, abs=30)
    assert 200 < home.absolute_altitude_m < 300  # the card's 800 ft
