"""Who may talk on the link (issue 24, items 1, 2, 4, 6 and 10; docs/link-protocol.md): real
`harness ground` processes and loopback sockets, the stand-in plant and law of
tests/link_support.py (no JSBSim), forged traffic from other ports.

* the aircraft hears only its ground (its socket is connected): forged commands (see
  test_link_udp.py) and forged law faults from another port are never seen;
* a session belongs to the address that started it: a start from another port while it
  flies is answered TEMPORARILY_REJECTED and changes nothing; a second aircraft on the same
  ground ends `aborted` with one line saying the ground is busy; once the first closes (or
  has been silent for SESSION_HOLD_S) the ground is free;
* a signing key mismatch is reported as one, whichever side has which key;
* a launched ground that exits after its banner ends the run `aborted` with its last stderr
  line (one behind a wrapper is stopped with its process group: test_c_ground.py).
"""

from __future__ import annotations

import os
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20.ardupilotmega import (  # the standard's numbers, not the harness's
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_TEMPORARILY_REJECTED,
    MAV_SEVERITY_CRITICAL,
)

from harness.flight.closed_loop import fly
from harness.flight.control_link import LinkOptions
from harness.ground.process import GroundProcess
from harness.link import codec
from harness.link import mavlink2 as wire
from harness.link.lockstep import GroundProtocol
from tests.link_support import (
    DT,
    LAW,
    Flood,
    StandInPlant,
    acks_in,
    doublet,
    session_start,
    write_design,
)

N = 200  # 1 s of sim time


@pytest.fixture(scope="module")
def design(tmp_path_factory) -> Path:
    return write_design(tmp_path_factory.mktemp("peers"))


def _fly(design: Path, n: int = N, on_frame=None, **link):
    plant = StandInPlant()
    return fly(plant, plant.frame(), n, DT, LAW, design, pilot=doublet, on_frame=on_frame,
               link=LinkOptions(telemetry=None, **link))


@pytest.fixture(scope="module")
def reference(design):
    result = _fly(design)
    assert result.completed
    return result


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_forged_law_fault_from_another_port_is_never_seen(design, reference):
    """Issue 24.1: a STATUSTEXT 'law fault' from 'system 254' flooded at the aircraft's
    port from another port does not end a healthy run."""
    ground = GroundProcess(LAW, design)
    aircraft = ("127.0.0.1", _free_port())
    packer = wire.Packer(codec.GROUND_SYSTEM_ID, codec.GROUND_COMPONENT_ID)
    forged = Flood(aircraft, lambda: packer.pack(wire.STATUSTEXT, MAV_SEVERITY_CRITICAL,
                                                 b"attacker says the law failed", 7, 0))
    sent = []

    def slowly(k, t, y):  # 0.5 ms a frame or more: the flood overlaps the whole run
        time.sleep(0.0005)
        sent.append(forged.sent)

    try:
        result = _fly(design, on_frame=slowly, transport="udp", attach=ground.address,
                      local=aircraft)
    finally:
        forged.stop()
        ground.terminate()
    assert result.completed, result.verdict
    assert sent[-1] - sent[0] > 20  # forged datagrams arrived while it flew
    assert np.array_equal(result.measurements, reference.measurements)


def test_a_session_start_from_another_port_cannot_take_over_a_flying_run(design, reference):
    """Issue 24.2: while a run flies, session starts with another id from another port are
    answered TEMPORARILY_REJECTED (never accepted, the law is not reset) and the run is
    bit-identical to the in-process one; once it has closed, the ground is free again."""
    ground = GroundProcess(LAW, design, extra_args=("--keep-serving",))
    attackers = []

    def attack(k, t, y):  # once the run's session has started
        if k == 5:
            attackers.append(Flood(ground.address, lambda: session_start(4242, wire.Packer(1, 1))))
        time.sleep(0.0005)  # a run of 0.1 s or more: the attack has time to be answered

    try:
        result = _fly(design, on_frame=attack, transport="udp", attach=ground.address)
    finally:
        for attacker in attackers:
            attacker.stop()
        ground.terminate()
    acks = acks_in(attackers[0].replies)
    assert result.completed, result.verdict
    assert np.array_equal(result.measurements, reference.measurements)
    assert np.array_equal(result.surfaces, reference.surfaces)
    assert acks.count((MAV_RESULT_TEMPORARILY_REJECTED, 4242)) > 20
    # an accepting ack can only come after the run closed its session (it was flooding on)
    first = acks.index((MAV_RESULT_ACCEPTED, 4242)) if (MAV_RESULT_ACCEPTED, 4242) in acks \
        else len(acks)
    assert set(acks[:first]) == {(MAV_RESULT_TEMPORARILY_REJECTED, 4242)}


def test_a_second_aircraft_on_a_busy_ground_is_refused_with_one_line(design, reference):
    """Issue 24.2, two suites on one `harness ground --keep-serving`: the second waits up to
    its link timeout, then ends `aborted` saying the ground is busy; the first flies on,
    bit-identical; after it, the ground serves the next run."""
    ground = GroundProcess(LAW, design, extra_args=("--keep-serving",))
    first: dict = {}
    in_flight = threading.Event()

    def slowly(k, t, y):  # about 1 ms a frame: the first run is still flying for a while
        time.sleep(0.001)
        if k == 50:
            in_flight.set()

    flying = threading.Thread(target=lambda: first.update(
        r=_fly(design, n=2000, on_frame=slowly, transport="udp", attach=ground.address)))
    try:
        flying.start()
        assert in_flight.wait(30.0)
        second = _fly(design, transport="udp", attach=ground.address, timeout_s=0.5)
        assert flying.is_alive()  # the refusal came while the first was flying
        flying.join()
        after = _fly(design, transport="udp", attach=ground.address)
    finally:
        flying.join()
        ground.terminate()
    assert first["r"].completed, first["r"].verdict
    assert len(second.t) == 0
    assert second.verdict.startswith("aborted at t=0.000 s: the ground is busy"), second.verdict
    assert "\n" not in second.verdict
    assert after.completed
    assert np.array_equal(after.measurements, reference.measurements)


def test_a_held_session_is_freed_by_its_close_or_its_aircraft_s_silence():
    """The takeover rule (docs/link-protocol.md): another address gets the ground only when
    the session is closed or its aircraft has been silent for the hold time."""
    now = [0.0]
    resets = []
    ground = GroundProtocol(lambda f: np.zeros(16), lambda: resets.append(now[0]),
                            clock=lambda: now[0], hold_s=1.0)
    packer = wire.Packer(1, 1)
    OK, BUSY = MAV_RESULT_ACCEPTED, MAV_RESULT_TEMPORARILY_REJECTED

    def results(session, sender):
        return [a[0] for a in acks_in(ground.handle(session_start(session, packer), sender))]

    assert results(1, "A") == [OK]
    now[0] = 0.9
    assert results(2, "B") == [BUSY]
    assert ground.peer == "A" and ground.session == 1 and len(resets) == 1
    now[0] = 1.95  # A silent for 1.95 s: B takes the ground, the law restarts
    assert results(2, "B") == [OK]
    assert ground.peer == "B" and ground.session == 2 and len(resets) == 2
    close = packer.pack(wire.HEARTBEAT, 2, 1, 8, 0, 7, 3)
    assert ground.handle(close, "A") == [] and not ground.closed  # only B closes B
    ground.handle(close, "B")
    assert ground.closed
    assert results(3, "C") == [OK]
    assert results(2, "B") == [BUSY]


@pytest.mark.parametrize("ground_law, params, other_design, says", [
    ("tests.link_support:make_failing_law", None, False,
     "hosts law 'tests.link_support:make_failing_law', not the run's "
     "'tests.link_support:make_rate_law'"),
    (LAW, {"kp": 0.5}, False, f"hosts law '{LAW}' with another parameters (sha256 "),
    (LAW, None, True, f"hosts law '{LAW}' with another design (sha256 "),
], ids=["law", "params", "design"])
def test_a_ground_hosting_another_law_aborts_the_run_before_frame_0(
        design, tmp_path, ground_law, params, other_design, says):
    """Issue 19.3 with `harness ground`: another law, other gains, another design file; the
    run is not flown and what the ground declared is kept."""
    ground_design = write_design(tmp_path, np.full(16, 0.01)) if other_design else design
    ground = GroundProcess(ground_law, ground_design, params=params)
    try:
        result = _fly(design, transport="udp", attach=ground.address)
    finally:
        ground.terminate()
    assert result.verdict.startswith(f"aborted at t=0.000 s: the ground {says}"), result.verdict
    assert result.verdict.endswith("; not flown") and "\n" not in result.verdict
    assert len(result.t) == 0
    assert result.declared["law"] == ground_law


def _key(tmp_path: Path, name: str) -> Path:
    path = tmp_path / name
    path.write_text(os.urandom(32).hex() + "\n")
    path.chmod(0o600)  # a signing key is private
    return path


@pytest.mark.parametrize("aircraft_key, ground_key, says", [
    ("a.key", "b.key", "signed with another key"),
    (None, "b.key", "refused the session start's signature"),
    ("a.key", None, "unsigned"),
], ids=["different-keys", "aircraft-unsigned", "ground-unsigned"])
def test_a_key_mismatch_is_reported_as_such(design, tmp_path, aircraft_key, ground_key, says):
    """Issue 24.4: not a plain link loss."""
    keys = {n: _key(tmp_path, n) for n in ("a.key", "b.key")}
    ground = GroundProcess(LAW, design, key_file=keys.get(ground_key))
    try:
        result = _fly(design, transport="udp", attach=ground.address, timeout_s=0.5,
                      key_file=keys.get(aircraft_key))
    finally:
        ground.terminate()
    assert result.verdict.startswith("aborted at t=0.000 s: key mismatch"), result.verdict
    assert says in result.verdict and "\n" not in result.verdict


def test_a_launched_ground_that_exits_after_its_banner_aborts_with_its_last_line(design):
    """Issue 24.10: `aborted` with the program's last stderr line, not `link-lost`."""
    launch = ("sh", "-c", "echo 'ground: law x listening on udp:127.0.0.1:9'; "
                          "echo 'no licence for this law' >&2; exit 4")
    result = _fly(design, transport="udp", launch=launch)
    assert result.verdict == ("aborted at t=0.000 s: ground process exited with code 4 "
                              "before the session started: no licence for this law")
