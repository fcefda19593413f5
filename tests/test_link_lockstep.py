"""Lockstep protocol without sockets: exactly-once law steps, recovery of packet faults,
pipelining equals an explicit one-frame uplink delay."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import TypeAdapter

from harness.cards.faults import Fault
from harness.flight.closed_loop import fly
from harness.flight.control_link import LinkOptions
from harness.flight.link_faults import compile_link_faults
from harness.flight.plan import first_frame_at
from harness.ground.process import HostedLaw
from harness.link.declaration import LawDeclaration
from harness.link.impair import PacketFaults
from harness.link.lockstep import AircraftProtocol, GroundProtocol, LinkLost
from harness.link.lockstep_io import LocalGround, LockstepClient
from tests.link_support import DT, LAW, RateLaw, StandInPlant, doublet, write_design

N = 400
FAULTS_DOWN = PacketFaults(loss=0.05, duplication=0.02, reorder=0.02, seed=11)
FAULTS_UP = PacketFaults(loss=0.05, duplication=0.02, reorder=0.02, seed=12)


class CountingLaw(RateLaw):
    def __init__(self) -> None:
        super().__init__(0.4, 1.5, DT)
        self.calls: list[float] = []

    def update(self, t, y, cmd):
        self.calls.append(t)
        return super().update(t, y, cmd)


def _hosted(law: CountingLaw) -> HostedLaw:
    return HostedLaw(LAW, lambda f: law.update(f.time_usec * 1e-6, f.measurement,
                                                f.pilot_rates), law.reset,
                     LawDeclaration.of(LAW, b"a counting law's design", None))


def _link_faults(*faults, seed=3):
    """A card's link faults compiled for this loop's N frames."""
    return compile_link_faults(TypeAdapter(list[Fault]).validate_python(list(faults)), N,
                               lambda t: first_frame_at(t, DT), seed, DT)


def _fly(tmp_path, link=None, link_faults=None, law=None):
    plant = StandInPlant()
    law = law or CountingLaw()
    return fly(plant, plant.frame(), N, DT, LAW, write_design(tmp_path), pilot=doublet,
               link=link or LinkOptions(), link_faults=link_faults, hosted=_hosted(law)), law


def test_in_process_run_is_deterministic_and_steps_the_law_once_per_frame(tmp_path):
    a, law_a = _fly(tmp_path)
    b, _ = _fly(tmp_path)
    assert a.completed and len(a.t) == N
    assert np.array_equal(a.measurements, b.measurements)
    assert law_a.calls == [k * 5000 * 1e-6 for k in range(N)]
    assert np.abs(a.measurements[:, 1]).max() > 0.1  # the doublet was flown


def test_packet_faults_both_ways_are_recovered_bit_identically(tmp_path):
    clean, _ = _fly(tmp_path)
    faulty, law = _fly(tmp_path, LinkOptions(downlink_faults=FAULTS_DOWN, uplink_faults=FAULTS_UP))
    assert faulty.completed
    assert np.array_equal(clean.measurements, faulty.measurements)
    assert np.array_equal(clean.surfaces, faulty.surfaces)
    assert len(law.calls) == N  # retransmissions never stepped the law twice
    f = faulty.link["faults"]
    assert f["downlink_lost"] > 5 and f["uplink_lost"] > 5 and f["downlink_duplicated"] > 0
    assert faulty.link["aircraft"]["retransmissions"] > 10
    assert faulty.link["ground"]["answered_again"] > 0


def test_pipelining_is_a_one_frame_uplink_delay(tmp_path):
    piped, _ = _fly(tmp_path, LinkOptions(pipeline=True))
    delayed, _ = _fly(tmp_path, link_faults=_link_faults(
        {"kind": "link", "direction": "uplink", "start_s": 0.0, "delay_s": DT}))
    strict, _ = _fly(tmp_path)
    assert np.array_equal(piped.measurements, delayed.measurements)
    assert not np.array_equal(piped.measurements, strict.measurements)
    faulty, _ = _fly(tmp_path, LinkOptions(pipeline=True, downlink_faults=FAULTS_DOWN,
                                           uplink_faults=FAULTS_UP))
    assert np.array_equal(piped.measurements, faulty.measurements)


def test_link_faults_change_the_run_deterministically(tmp_path):
    faults = _link_faults(
        {"kind": "link", "direction": "uplink", "start_s": 0.2, "delay_s": 0.0125,
         "reorder": 0.1, "loss": 0.05},
        {"kind": "link", "direction": "downlink", "start_s": 0.5, "loss": 0.1,
         "duplicate": 0.1})
    a, law = _fly(tmp_path, link_faults=faults)
    b, _ = _fly(tmp_path, link_faults=faults)
    clean, _ = _fly(tmp_path)
    assert np.array_equal(a.measurements, b.measurements)
    assert not np.array_equal(a.measurements, clean.measurements)
    assert len(law.calls) == N  # a duplicate is answered from the cache, not stepped again
    assert a.link["duplicated"]["downlink"] == int(faults.downlink.duplicated.sum()) > 0
    assert a.link["ground"]["answered_again"] == a.link["duplicated"]["downlink"]


def test_ground_ignores_frames_out_of_order_and_answers_repeats_from_cache():
    law = CountingLaw()
    ground = GroundProtocol(_hosted(law).step, law.reset)
    aircraft = AircraftProtocol(5000, session=77)
    assert ground.handle(aircraft.hello())
    y, pilot = StandInPlant().frame(), np.zeros(3)
    assert ground.handle(aircraft.frame(5000, y, pilot)) == []  # frame 1 before frame 0
    assert len(ground.handle(aircraft.frame(0, y, pilot))) == 1
    assert len(ground.handle(aircraft.frame(0, y, pilot))) == 1  # repeat: from the cache
    assert len(ground.handle(aircraft.frame(5000, y, pilot))) == 1
    assert law.calls == [0.0, 0.005]
    assert ground.stats.answered_again == 1 and ground.stats.ignored == 1
    ground.handle(aircraft.hello())  # duplicate hello of the same session: no reset
    assert law.calls == [0.0, 0.005] and ground.stats.frames == 2
    ground.handle(aircraft.goodbye())
    assert ground.closed
    second = AircraftProtocol(5000, session=78)
    assert ground.handle(second.hello())  # the next run
    assert ground.handle(aircraft.hello()) == []  # a late hello of the first run: ignored
    assert ground.session == 78


def test_silent_ground_ends_with_link_lost():
    class Deaf(LocalGround):
        def send(self, datagram: bytes) -> None:
            pass

    law = CountingLaw()
    client = LockstepClient(Deaf(GroundProtocol(_hosted(law).step, law.reset)),
                            AircraftProtocol(5000), timeout_s=0.1)
    with pytest.raises(LinkLost, match="link lost at t=0.000 s"):
        client.connect()


def test_a_plant_error_ends_the_run_and_keeps_what_was_flown(tmp_path):
    from harness.core.errors import HarnessError

    class Stalling(StandInPlant):
        def step(self, surfaces, throttle):
            if self.t >= 0.5 - 1e-9:
                raise HarnessError("JSBSim stopped at t=0.500 s")
            return super().step(surfaces, throttle)

    plant = Stalling()
    out = tmp_path / "run"
    result = fly(plant, plant.frame(), N, DT, LAW, write_design(tmp_path), pilot=doublet,
                 out_dir=out)
    assert result.verdict == "aborted at t=0.500 s: JSBSim stopped at t=0.500 s"
    assert len(result.t) == 100 and (out / "time_history.parquet").exists()


def test_a_malformed_session_start_is_ignored_not_fatal():
    """Hostile COMMAND_LONG starts (NaN, out-of-range ids or periods) get no answer and do not
    disturb the ground (docs/link-protocol.md, Sequencing 1)."""
    from harness.link import codec
    from harness.link import mavlink2 as wire
    from harness.link.lockstep import MAV_CMD_START_LOCKSTEP, GroundProtocol

    ground = GroundProtocol(lambda frame: np.zeros(16), lambda: None)
    packer = wire.Packer(codec.AIRCRAFT_SYSTEM_ID, codec.AIRCRAFT_COMPONENT_ID)
    nan = float("nan")
    for params in ((nan, 5000.0, 0.0), (1.0, nan, 0.0), (0.0, 5000.0, 0.0),
                   (1.0, 10.0, 0.0), (1.0, 5000.0, -1.0), (2.0**25, 5000.0, 0.0)):
        hello = packer.pack(wire.COMMAND_LONG, *params, 0.0, 0.0, 0.0, 0.0,
                            MAV_CMD_START_LOCKSTEP, codec.GROUND_SYSTEM_ID,
                            codec.GROUND_COMPONENT_ID, 0)
        assert ground.handle(hello) == [] and ground.session is None
