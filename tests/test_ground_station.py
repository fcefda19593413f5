"""What a ground station sees: a pymavlink `udpin` listener watches `harness run` fly, and
pymavlink's log tools summarise the run's link.tlog (real tools, real sockets)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from harness.cli import build_parser
from harness.flight.control_link import LinkOptions
from harness.link.gcs import parse_gcs_url
from harness.link.telemetry import CUSTOM_MODE_ACRO, DEFAULT_TELEMETRY
from tests.test_progress import terminal_pair

CARD = Path(__file__).parents[1] / "test_cards" / "examples" / "short_doublet.yaml"


def _tool(name: str, *args: str) -> subprocess.CompletedProcess:
    """A pymavlink tool as a user runs it (its script, or the module if not on PATH)."""
    out = subprocess.run([sys.executable, "-m", f"pymavlink.tools.{name}", *args],
                         capture_output=True, text=True, timeout=120)
    if out.returncode != 0 and "No module named" in out.stderr:
        out = subprocess.run([f"{name}.py", *args], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout


def _drain(fd: int, into: bytearray) -> None:
    """Read a pty master until the other side closes (a full pty would block the writer)."""
    while True:
        try:
            chunk = os.read(fd, 4096)
        except OSError:
            return
        if not chunk:
            return
        into += chunk


@pytest.fixture(scope="module")
def watched(tmp_path_factory) -> dict:
    """`harness run` of a 4 s card (two runs) while a pymavlink ground station listens; its
    stderr is a terminal (a pty), as for a user at a shell."""
    results = tmp_path_factory.mktemp("watched")
    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255)
    port = gcs.port.getsockname()[1]  # its own port: other suites use 14550 at the same time
    master, slave = terminal_pair()
    terminal = bytearray()
    reader = threading.Thread(target=_drain, args=(master, terminal), daemon=True)
    reader.start()
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", "run", str(CARD), "--results", str(results),
         "--jobs", "1", "--telemetry", f"udp:127.0.0.1:{port}"],
        stdout=subprocess.PIPE, stderr=slave, text=True)
    os.close(slave)
    seen: dict[str, list] = {}
    in_flight: set[str] = set()
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        msg = gcs.recv_match(blocking=True, timeout=0.2)
        running = proc.poll() is None
        if msg is not None:
            seen.setdefault(msg.get_type(), []).append(msg)
            if running:
                in_flight.add(msg.get_type())
        elif not running:
            break
    out, _ = proc.communicate(timeout=60)
    gcs.close()
    reader.join(10)
    os.close(master)
    assert proc.returncode == 0, terminal.decode(errors="replace")
    return {"seen": seen, "in_flight": in_flight, "results": results,
            "stderr": terminal.decode(errors="replace")}


def test_a_pymavlink_ground_station_watches_harness_run_fly(watched):
    seen = watched["seen"]
    assert {"HEARTBEAT", "ATTITUDE", "VFR_HUD", "SYS_STATUS", "GLOBAL_POSITION_INT",
            "GPS_RAW_INT", "HOME_POSITION", "EXTENDED_SYS_STATE",
            "STATUSTEXT"} <= watched["in_flight"]
    for hb in seen["HEARTBEAT"]:
        assert hb.type == mavutil.mavlink.MAV_TYPE_FIXED_WING
        assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA  # ArduPlane's modes
        assert hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        assert mavutil.mode_string_v10(hb) == "ACRO" and hb.custom_mode == CUSTOM_MODE_ACRO
        assert hb.system_status == mavutil.mavlink.MAV_STATE_ACTIVE
    m = mavutil.mavlink
    for status in seen["SYS_STATUS"]:  # what the sim provides, healthy; no stick, no fence
        provided = (m.MAV_SYS_STATUS_SENSOR_3D_GYRO | m.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                    | m.MAV_SYS_STATUS_SENSOR_GPS | m.MAV_SYS_STATUS_AHRS
                    | m.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                    | m.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE)
        assert status.onboard_control_sensors_present & provided == provided
        assert status.onboard_control_sensors_health & provided == provided
        assert status.onboard_control_sensors_health & m.MAV_SYS_STATUS_GEOFENCE  # no breach
        assert not status.onboard_control_sensors_health & m.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
        assert not status.onboard_control_sensors_present & (
            m.MAV_SYS_STATUS_GEOFENCE | m.MAV_SYS_STATUS_SENSOR_RC_RECEIVER)
    gps = [g for g in seen["GPS_RAW_INT"] if g.get_srcSystem() == 1]
    assert all(g.fix_type == m.GPS_FIX_TYPE_3D_FIX for g in gps)
    positions = [p for p in seen["GLOBAL_POSITION_INT"] if p.get_srcSystem() == 1]
    assert [(g.lat, g.lon, g.alt) for g in gps] == [(p.lat, p.lon, p.alt) for p in positions]
    home = [h for h in seen["HOME_POSITION"] if h.get_srcSystem() == 1]
    assert {(h.latitude, h.longitude, h.altitude) for h in home} == {
        (positions[0].lat, positions[0].lon, positions[0].alt)}  # where the run started
    assert {e.landed_state for e in seen["EXTENDED_SYS_STATE"]} == {m.MAV_LANDED_STATE_IN_AIR}
    # one system id per run (card order, then controller order): both runs are told apart
    assert {m.get_srcSystem() for m in seen["ATTITUDE"]} == {1, 2}
    attitude = [m for m in seen["ATTITUDE"] if m.get_srcSystem() == 1]
    assert [m.time_boot_ms for m in attitude[:3]] == [0, 100, 200]  # 10 Hz of sim time
    assert len([m for m in seen["HEARTBEAT"] if m.get_srcSystem() == 1]) == 5  # 1 Hz, 0-4 s
    texts = [m.text for m in seen["STATUSTEXT"] if m.get_srcSystem() == 2]
    assert texts[0] == "run start: law dfmrac_alr" and texts[-1] == "run end: completed"
    assert "fault cm_alpha on" in texts
    # the test conductor's calls, before the events and when they happen (harness.flight.announce)
    calls = ["pitch doublet in 0.5 s", "C_m_alpha -30 % in 1 s", "pitch doublet now",
             "fault cm_alpha on"]
    assert [t for t in texts if t in calls] == calls


def test_the_conductors_calls_of_an_airstar_card():
    from harness.cards.loading import load_card
    from harness.flight.announce import announcements
    from harness.flight.plan import first_frame_at

    card = load_card(CARD.parents[1] / "airstar" / "case4.yaml")
    assert announcements(card, lambda t: first_frame_at(t, 0.005)) == {
        0: ["C_m_alpha -50 % in 2 s", "C_l_p +0.2 in 2 s", "pitch doublet in 5 s"],
        400: ["pitch doublet in 3 s"], 1000: ["pitch doublet now"],
        1800: ["roll pulse in 5 s"], 2200: ["roll pulse in 3 s"], 2800: ["roll pulse now"]}


def test_harness_run_draws_its_progress_on_a_terminal(watched):
    assert "flying cards" in watched["stderr"] and "1/1" in watched["stderr"]


def test_mavsummarize_reports_the_flights_duration(watched):
    tlog = watched["results"] / "short-doublet" / "adaptive" / "link.tlog"
    out = _tool("mavsummarize", str(tlog))
    assert "Total time (mm:ss):   0:04" in out, out


def test_mavflighttime_reports_the_flights_duration_from_the_tlog(watched):
    tlog = watched["results"] / "short-doublet" / "adaptive" / "link.tlog"
    out = _tool("mavflighttime", str(tlog))
    assert "Total time in air: 0:04" in out, out  # the card's 4 s, from GPS_RAW_INT
    distance = float(out.split("Total distance travelled: ")[1].split()[0])
    assert 4 * 40 < distance < 4 * 60, out  # about 4 s at the trim's ~50 m/s


def test_mavflightmodes_finds_the_mode(watched):
    tlog = watched["results"] / "short-doublet" / "baseline" / "link.tlog"
    out = _tool("mavflightmodes", str(tlog))
    assert "ACRO" in out, out


def test_telemetry_goes_to_14550_by_default():
    from harness.commands.run import _telemetry

    args = build_parser().parse_args(["run", str(CARD)])
    assert not args.no_telemetry
    assert _telemetry(args) == DEFAULT_TELEMETRY == (parse_gcs_url("udp:127.0.0.1:14550"),)
    assert LinkOptions().telemetry == DEFAULT_TELEMETRY
    assert DEFAULT_TELEMETRY[0].address == ("127.0.0.1", 14550)


def _wait_bound(port: int, proc: subprocess.Popen, timeout_s: float = 120.0) -> None:
    """Until a UDP socket is bound to `port` on this host (Linux /proc/net/udp): datagrams
    sent from then on queue in its buffer, however slowly `proc` starts."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        rows = Path("/proc/net/udp").read_text().splitlines()[1:]
        if any(int(r.split()[1].split(":")[1], 16) == port for r in rows):
            return
        assert proc.poll() is None, proc.communicate()[0]
        time.sleep(0.1)
    pytest.fail(f"nothing bound UDP port {port} in {timeout_s:g} s")


def test_mavproxy_shows_the_vehicle_armed_in_acro_without_warnings(tmp_path):
    """MAVProxy (optional: `pip install MAVProxy`; skipped when it is not installed) watching
    `harness run` headless: it detects the vehicle, shows it armed in ACRO and the card's
    STATUSTEXT, and warns of no fence breach."""
    import importlib.util

    if importlib.util.find_spec("MAVProxy") is None:
        pytest.skip("MAVProxy is not installed")
    from MAVProxy import mavproxy

    probe = mavutil.mavlink_connection("udpin:127.0.0.1:0")
    port = probe.port.getsockname()[1]
    probe.close()  # a free port for MAVProxy to listen on
    gcs = subprocess.Popen(
        [sys.executable, mavproxy.__file__, f"--master=udpin:127.0.0.1:{port}",
         "--non-interactive", "--daemon", f"--state-basedir={tmp_path}",
         f"--logfile={tmp_path / 'mavproxy.tlog'}"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        _wait_bound(port, gcs)  # MAVProxy listening before the run starts (a run is 0.2 s)
        run = subprocess.run(
            [sys.executable, "-m", "harness.cli", "run", str(CARD), "--results",
             str(tmp_path / "r"), "--jobs", "1", "--telemetry", f"udp:127.0.0.1:{port}"],
            capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr
        time.sleep(2.0)
    finally:
        gcs.terminate()
        out, _ = gcs.communicate(timeout=30)
    for line in ("Detected vehicle 1:1", "Detected vehicle 2:1", "ARMED", "Mode ACRO",
                 "AP: pitch doublet in 0.5 s", "AP: C_m_alpha -30 % in 1 s",
                 "AP: pitch doublet now", "AP: fault cm_alpha on", "AP: run end: completed"):
        assert line in out, (line, out)
    assert "fence breach" not in out and "Mode(0x" not in out, out
