"""`harness run --telemetry URL`: pymavlink's URL forms, repeatable for two ground stations at
once, one-line errors for bad ones (real pymavlink ground stations, real sockets)."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from harness.core.errors import HarnessError
from harness.link.gcs import GcsEndpoint, parse_gcs_url, parse_gcs_urls, split_stream

CARD = Path(__file__).parents[1] / "test_cards" / "examples" / "short_doublet.yaml"


def _harness(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


def _free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A port nothing listens on now."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_pymavlinks_url_forms_parse():
    assert parse_gcs_url("udpout:127.0.0.1:14550").address == ("127.0.0.1", 14550)
    assert parse_gcs_url("udp:localhost:14550").scheme == "udpout"  # MAVProxy's --out udp:
    assert parse_gcs_url("udpin:0.0.0.0:14551").scheme == "udpin"
    assert parse_gcs_url("tcp:127.0.0.1:5760").scheme == "tcp"
    assert parse_gcs_url("tcpin:127.0.0.1:5760").scheme == "tcpin"


@pytest.mark.parametrize("url, says", [
    ("127.0.0.1:14550", "SCHEME:HOST:PORT"),
    ("serial:/dev/ttyUSB0:57600", "SCHEME:HOST:PORT"),
    ("udpout:127.0.0.1", "expected udpout:HOST:PORT"),
    ("udpout::14550", "expected udpout:HOST:PORT"),
    ("udpout:127.0.0.1:0", "not a port number 1-65535"),
    ("tcp:127.0.0.1:70000", "not a port number 1-65535"),
    ("udpout:127.0.0.1:1e3", "not a port number"),
    ("udpout:no such host:14550", "neither an IPv4 address nor a host name"),
    ("tcp:no.such.host.invalid:5760", "neither an IPv4 address nor a host name"),
    ("udpout:127.0.0.1:14550\x1b[2J", "not a port number"),
])
def test_bad_urls_are_one_line_errors(url, says):
    with pytest.raises(HarnessError, match="bad telemetry URL") as err:
        parse_gcs_url(url)
    assert says in str(err.value) and "\n" not in str(err.value) and "\x1b" not in str(err.value)


def test_the_same_ground_station_twice_is_refused():
    with pytest.raises(HarnessError, match="given twice"):
        parse_gcs_urls(["udpout:127.0.0.1:14550", "udp:localhost:14550"])


@pytest.mark.parametrize("args, says", [
    (["--telemetry", "tcp:127.0.0.1:{dead}"], "Connection refused"),
    (["--telemetry", "udpin:127.0.0.1:14559", "--jobs", "2"], "needs --jobs 1"),
    (["--telemetry", "tcp:127.0.0.1:5760", "--jobs", "2"], "needs --jobs 1"),
    (["--telemetry", "udpout:127.0.0.1:14550", "--no-telemetry"], "contradict"),
    (["--telemetry", "udp:nohost.invalid:14550"], "neither an IPv4 address"),
])
def test_harness_run_refuses_a_bad_ground_station_in_one_line(tmp_path, capsys, args, says):
    from harness.cli import main

    code = main(["run", str(CARD), "--results", str(tmp_path / "r"),
                 *[a.format(dead=_free_port()) for a in args]])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and says in lines[0], err
    assert "Name or service not known" not in err
    assert not (tmp_path / "r").exists()  # refused before anything is flown


def test_two_ground_stations_watch_one_run_udp_and_tcp(tmp_path):
    """One run published to a pymavlink `udpin` ground station and to a pymavlink `tcpin`
    one (what MAVProxy's --master=tcpin: is) at the same time: both see every run."""
    udp_gcs = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255)
    udp_port = udp_gcs.port.getsockname()[1]
    tcp_gcs = mavutil.mavlink_connection("tcpin:127.0.0.1:0", source_system=254)
    tcp_port = tcp_gcs.listen.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", "run", str(CARD), "--results", str(tmp_path),
         "--jobs", "1", "--telemetry", f"udpout:127.0.0.1:{udp_port}",
         "--telemetry", f"tcp:127.0.0.1:{tcp_port}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen: dict[str, set] = {"udp": set(), "tcp": set()}
    texts: dict[str, list] = {"udp": [], "tcp": []}
    deadline = time.monotonic() + 300
    quiet_since = None
    while time.monotonic() < deadline:
        got = False
        for name, gcs in (("udp", udp_gcs), ("tcp", tcp_gcs)):
            msg = gcs.recv_match(blocking=False)
            if msg is not None and msg.get_type() != "BAD_DATA":
                got = True
                seen[name].add((msg.get_srcSystem(), msg.get_type()))
                if msg.get_type() == "STATUSTEXT":
                    texts[name].append(msg.text)
        if not got:
            time.sleep(0.002)
        if proc.poll() is not None and not got:
            quiet_since = quiet_since or time.monotonic()
            if time.monotonic() - quiet_since > 1.0:
                break
        else:
            quiet_since = None
    out, err = proc.communicate(timeout=60)
    udp_gcs.close()
    tcp_gcs.close()
    assert proc.returncode == 0, err
    for name in ("udp", "tcp"):
        for system in (1, 2):  # the card's two runs
            assert {(system, "HEARTBEAT"), (system, "GPS_RAW_INT"),
                    (system, "ATTITUDE")} <= seen[name], (name, sorted(seen[name]))
        assert texts[name].count("run end: completed") == 2, (name, texts[name])


def test_udpin_answers_the_first_sender_only_and_tcp_streams_are_cut_at_packets():
    port = _free_port(socket.SOCK_DGRAM)
    gcs_end = GcsEndpoint(parse_gcs_url(f"udpin:127.0.0.1:{port}"))
    try:
        first, second = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
        first.bind(("127.0.0.1", 0))
        second.bind(("127.0.0.1", 0))
        mav = mavlink2.MAVLink(None, srcSystem=255)
        hb = mav.heartbeat_encode(6, 8, 0, 0, 0).pack(mav)
        first.sendto(hb, ("127.0.0.1", port))
        time.sleep(0.05)
        second.sendto(hb, ("127.0.0.1", port))
        time.sleep(0.05)
        assert gcs_end.receive() == [hb]
        assert gcs_end.peer == first.getsockname() and gcs_end.foreign == 1
        gcs_end.send(b"telemetry")
        first.settimeout(1.0)
        assert first.recv(100) == b"telemetry"
    finally:
        gcs_end.close()
    buffer = bytearray(b"junk" + hb + hb[:5])
    assert split_stream(buffer) == [hb] and buffer == hb[:5]


def test_tcpin_serves_the_first_ground_station_and_takes_it_back_after_it_hangs_up():
    port = _free_port()
    vehicle = GcsEndpoint(parse_gcs_url(f"tcpin:127.0.0.1:{port}"))
    mav = mavlink2.MAVLink(None, srcSystem=1)  # MAVLink 2, as the vehicle and its sticks
    hb = mav.heartbeat_encode(1, 3, 0, 4, 4).pack(mav)
    try:
        for _ in range(2):  # a ground station, then another after the first hung up
            gcs = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255)
            deadline = time.monotonic() + 10
            msg = None
            while msg is None and time.monotonic() < deadline:
                vehicle.send(hb)
                msg = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1)
            assert msg is not None and msg.custom_mode == 4
            gcs.write(mav.manual_control_encode(1, 0, 300, 500, 0, 0).pack(mav))  # MAVLink 2
            got: list[bytes] = []
            while not got and time.monotonic() < deadline:
                got = vehicle.receive()
                time.sleep(0.01)
            assert [len(p) for p in got] == [len(mav.manual_control_encode(
                1, 0, 300, 500, 0, 0).pack(mav))], got  # one whole packet out of the stream
            gcs.close()
            time.sleep(0.1)
            vehicle.receive()  # sees the hang-up: the port is free for the next one
    finally:
        vehicle.close()
