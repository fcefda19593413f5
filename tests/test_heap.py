"""The cyclic garbage collector around the frame loops (harness.core.heap): off while a flight
flies, back as it was after, counted across nested and threaded flights; and a flight leaves
no garbage in cycles that grows with its frames, the premise of flying with it off."""

from __future__ import annotations

import gc
import threading

import pytest

from harness.core import heap
from harness.flight.closed_loop import fly
from harness.flight.control_link import LinkOptions
from tests.link_support import DT, LAW, StandInPlant, doublet, write_design


@pytest.fixture(autouse=True)
def _collector_on():
    was = gc.isenabled()
    gc.enable()
    yield
    if not was:
        gc.disable()


def test_collector_paused_restores_what_it_found():
    with heap.collector_paused():
        assert not gc.isenabled()
        with heap.collector_paused():
            assert not gc.isenabled()
        assert not gc.isenabled(), "the inner block must not switch it on under the outer"
    assert gc.isenabled()
    gc.disable()
    with heap.collector_paused():
        pass
    assert not gc.isenabled(), "a collector the caller had off stays off"


def test_collector_paused_overlapping_threads_end_with_it_on():
    inside, leave = threading.Event(), threading.Event()

    def other():
        with heap.collector_paused():
            inside.set()
            leave.wait(10)

    thread = threading.Thread(target=other)
    with heap.collector_paused():
        thread.start()
        inside.wait(10)
    assert not gc.isenabled(), "the other thread's flight is still flying"
    leave.set()
    thread.join(10)
    assert gc.isenabled()


def _fly(tmp_path, frames: int, on_frame=None, transport: str = "in_process"):
    plant = StandInPlant()
    return fly(plant, plant.frame(), frames, DT, LAW, write_design(tmp_path), pilot=doublet,
               link=LinkOptions(transport=transport, telemetry=None), on_frame=on_frame)


def test_a_flight_flies_with_the_collector_off_and_switches_it_back_on(tmp_path):
    seen = []
    _fly(tmp_path, 20, on_frame=lambda k, t, y: seen.append(gc.isenabled()))
    assert seen and not any(seen)
    assert gc.isenabled()


@pytest.mark.parametrize("transport", ["in_process", "udp"])
def test_a_flight_leaves_no_cyclic_garbage_that_grows_with_its_frames(tmp_path, transport):
    counts = []
    for frames in (50, 400):
        gc.collect()
        gc.disable()
        try:
            _fly(tmp_path, frames, transport=transport)
            counts.append(gc.collect())
        finally:
            gc.enable()
    assert counts[1] <= counts[0] <= 50, counts


def test_freeze_loaded_freezes_once_per_process():
    heap.freeze_loaded()
    assert heap._frozen and gc.get_freeze_count() > 0
    before = gc.get_freeze_count()
    junk = [[i] for i in range(1000)]  # tracked objects made after the freeze
    heap.freeze_loaded()
    assert gc.get_freeze_count() == before
    del junk
