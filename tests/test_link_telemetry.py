"""Ground-station telemetry: a pymavlink ground station sees the run at >= 10 Hz of sim time."""

from __future__ import annotations

import socket

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from harness.flight.closed_loop import fly
from harness.flight.control_link import LinkOptions
from harness.link.gcs import parse_gcs_url
from harness.link.telemetry import GroundStationTelemetry
from tests.link_support import DT, LAW, StandInPlant, doublet, write_design


def test_ground_station_receives_the_run_at_10_hz_of_sim_time(tmp_path):
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.settimeout(0.5)
    plant = StandInPlant()
    result = fly(plant, plant.frame(), 400, DT, LAW, write_design(tmp_path), pilot=doublet,
                 link=LinkOptions(telemetry=(
                     parse_gcs_url("udpout:{}:{}".format(*gcs.getsockname())),)),
                 events=lambda k, t: ["doublet start"] if k == 40 else [])
    assert result.completed
    assert result.events == [(40 * DT, "doublet start")]
    mav = mavlink.MAVLink(None)
    seen: dict[str, list] = {}
    try:
        while True:
            for msg in mav.parse_buffer(gcs.recv(65535)) or []:
                seen.setdefault(msg.get_type(), []).append(msg)
    except TimeoutError:
        pass
    gcs.close()
    assert {"HEARTBEAT", "ATTITUDE", "VFR_HUD", "GLOBAL_POSITION_INT", "SYS_STATUS",
            "STATUSTEXT"} <= set(seen)
    assert seen["HEARTBEAT"][0].type == mavlink.MAV_TYPE_FIXED_WING
    assert len(seen["HEARTBEAT"]) == len(seen["SYS_STATUS"]) == 3  # 1 Hz, t = 0, 1, 2 s
    stamps = [m.time_boot_ms for m in seen["ATTITUDE"]]
    assert stamps[0] == 0 and len(stamps) == 21  # 10 Hz of sim time over 2 s, both ends
    assert set(np.diff(stamps)) == {100}
    texts = [m.text for m in seen["STATUSTEXT"]]
    assert texts[0].startswith("run start") and texts[-1] == "run end: completed"
    assert "doublet start" in texts


def test_telemetry_below_10_hz_is_refused():
    with pytest.raises(ValueError, match=">= 10 Hz"):
        GroundStationTelemetry(DT, rate_hz=5.0)
