"""The link over real loopback sockets with a real `harness ground` subprocess hosting the
DF-MRAC + ALR law (controllers registry, design from the T2 linearization), flying the T2
(JSBSim) from trim through pilot rate doublets."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from harness.aircraft.sim import FRAME_DT as DT
from harness.aircraft.sim import T2Sim
from harness.aircraft.trim import trim
from harness.core.paths import REPO_ROOT
from harness.flight.closed_loop import fly
from harness.flight.control_link import LinkOptions
from harness.ground.process import GroundProcess
from harness.link import codec
from harness.link import mavlink2 as wire
from harness.link.impair import PacketFaults
from tests.link_support import doublet, write_design

N = 300  # 1.5 s of sim time
LAW = "dfmrac_alr"


@pytest.fixture(scope="module")
def trim_point():
    return trim(800.0, alpha_deg=3.0)


class _T2:
    """A T2 at the trim point and the arguments `fly` needs for it."""

    def __init__(self, tp) -> None:
        self.plant = T2Sim()
        self.y0 = self.plant.initialize(tp.state, tp.surfaces_rad, tp.throttle)
        self.kwargs = {"throttle": tp.throttle, "initial_surfaces": tp.surfaces_rad,
                       "pilot": doublet}


@pytest.fixture(scope="module")
def t2(trim_point):
    return lambda: _T2(trim_point)


@pytest.fixture(scope="module")
def design(tmp_path_factory, trim_point):
    from harness.flight.design import design_from_trim

    path = tmp_path_factory.mktemp("design") / "design.json"
    path.write_text(design_from_trim(trim_point).to_json())
    return path


@pytest.fixture(scope="module")
def _fly(t2, design):
    def run(n=N, on_frame=None, out_dir=None, **link):
        a = t2()
        return fly(a.plant, a.y0, n, DT, LAW, design, link=LinkOptions(**link),
                   on_frame=on_frame, out_dir=out_dir, **a.kwargs)

    return run


@pytest.fixture(scope="module")
def reference(_fly):
    result = _fly()
    assert result.completed
    assert np.abs(result.measurements[:, 1]).max() > 0.05  # the roll doublet was flown
    return result


def test_udp_lockstep_is_bit_identical_to_in_process(_fly, reference):
    over_udp = _fly(transport="udp")
    assert over_udp.completed
    assert np.array_equal(over_udp.measurements, reference.measurements)
    assert np.array_equal(over_udp.surfaces, reference.surfaces)


def test_udp_with_loss_and_duplication_both_ways_is_bit_identical(_fly, reference):
    faulty = _fly(transport="udp",
                  downlink_faults=PacketFaults(loss=0.05, duplication=0.02, seed=1),
                  uplink_faults=PacketFaults(loss=0.05, duplication=0.02, seed=2))
    assert faulty.completed
    assert faulty.link["faults"]["downlink_lost"] > 3 and faulty.link["faults"]["uplink_lost"] > 3
    assert np.array_equal(faulty.measurements, reference.measurements)


def test_killing_the_ground_ends_the_run_within_3_s_with_data_on_disk(_fly, design, tmp_path):
    ground = GroundProcess(LAW, design)
    killed_at = []

    def kill_midway(k, t, y):
        if k == 150:
            os.kill(ground.pid, signal.SIGKILL)
            killed_at.append(time.monotonic())
        return None

    out = tmp_path / "run"
    result = _fly(on_frame=kill_midway, out_dir=out, transport="udp", attach=ground.address,
                  timeout_s=1.0, tlog=out / "link.tlog")
    elapsed = time.monotonic() - killed_at[0]
    ground.terminate()
    assert elapsed < 3.0
    assert result.verdict.startswith("link lost at t=0.750 s")
    assert len(result.t) == 150
    import pandas as pd

    saved = pd.read_parquet(out / "time_history.parquet")
    assert len(saved) == 150 and saved["t"].iloc[-1] == pytest.approx(149 * DT)
    assert "link lost at t=0.750 s" in (out / "flight.json").read_text()
    assert (out / "link.tlog").stat().st_size > 0


def _key_file(tmp_path):
    path = tmp_path / "link.key"
    path.write_text(os.urandom(32).hex())
    path.chmod(0o600)  # a signing key is private
    return path


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_spoofed_actuator_commands_from_another_port_are_never_flown(
        _fly, design, reference, tmp_path, signed):
    """Issue 24.1: commands for every frame flooded at the aircraft's port from another port
    never arrive (its socket is connected to the ground's address), signed link or not."""
    key_file = _key_file(tmp_path) if signed else None
    ground = GroundProcess(LAW, design, key_file=key_file)
    aircraft = ("127.0.0.1", _free_udp_port())
    stop = threading.Event()

    def spoof():  # floods the aircraft's socket with commands for every frame time
        packer = wire.Packer(codec.GROUND_SYSTEM_ID, codec.GROUND_COMPONENT_ID)
        evil = np.full(16, 0.3)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as spoofer:
            while not stop.is_set():
                for k in range(N):
                    spoofer.sendto(codec.encode_uplink(packer, k * 5000, evil), aircraft)
                time.sleep(0.001)

    thread = threading.Thread(target=spoof, daemon=True)
    thread.start()
    try:
        result = _fly(transport="udp", attach=ground.address, local=aircraft,
                      key_file=key_file)
    finally:
        stop.set()
        thread.join()
        ground.terminate()
    assert result.completed, result.verdict
    assert result.link["parser"]["unsigned"] == 0  # not even parsed: the socket drops them
    assert np.array_equal(result.measurements, reference.measurements)


def test_mavlogdump_lists_the_link_message_types(_fly, tmp_path):
    tlog = tmp_path / "run.tlog"
    result = _fly(n=40, transport="udp", tlog=tlog)
    assert result.completed
    out = subprocess.run(
        [sys.executable, "-m", "pymavlink.tools.mavlogdump", "--show-types", str(tlog)],
        capture_output=True, text=True, timeout=60,
    )
    if out.returncode != 0 and "No module named" in out.stderr:
        out = subprocess.run(["mavlogdump.py", "--show-types", str(tlog)], capture_output=True,
                             text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    for name in ("HIL_SENSOR", "HIL_STATE_QUATERNION", "AOA_SSA", "LOCAL_POSITION_NED",
                 "SET_ATTITUDE_TARGET",
                 "HIL_ACTUATOR_CONTROLS", "COMMAND_LONG", "COMMAND_ACK"):
        assert name in out.stdout, name


def test_ground_process_exits_cleanly_on_sigterm_and_sigint(design):
    for sig in (signal.SIGTERM, signal.SIGINT):
        ground = GroundProcess(LAW, design)
        ground.process.send_signal(sig)
        assert ground.wait(5.0) == 0
        ground.terminate()
        assert f"stopped by {signal.Signals(sig).name}" in ground.last_message


def test_an_attached_ground_is_reset_between_runs(_fly, design, reference):
    ground = GroundProcess(LAW, design, extra_args=("--keep-serving",))
    try:
        runs = [_fly(transport="udp", attach=ground.address) for _ in range(2)]
    finally:
        ground.terminate()
    for run in runs:
        assert run.completed
        assert np.array_equal(run.measurements, reference.measurements)


def test_ground_process_exits_when_the_link_closes(_fly, design):
    ground = GroundProcess(LAW, design)
    _fly(n=20, transport="udp", attach=ground.address)
    assert ground.wait(5.0) == 0
    ground.terminate()
    assert "link closed by the aircraft" in ground.last_message


def test_ground_cli_reports_bad_input_in_one_line(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    out = subprocess.run(
        [sys.executable, "-m", "harness.cli", "ground", "--law", LAW, "--design",
         str(tmp_path / "missing.json"), "--listen", "udp:127.0.0.1:0"],
        capture_output=True, text=True, env=env, timeout=60,
    )
    assert out.returncode == 2
    assert out.stderr.strip().startswith("harness: error: cannot read design")
    assert len(out.stderr.strip().splitlines()) == 1


def test_a_failing_ground_law_ends_the_run_with_its_one_line_reason(t2, trim_point, tmp_path):
    design = write_design(tmp_path, trim_point.surfaces_rad)
    a = t2()
    result = fly(a.plant, a.y0, N, DT, "tests.link_support:make_failing_law", design,
                 link=LinkOptions(transport="udp", timeout_s=1.0), **a.kwargs)
    assert result.verdict == ("law-fault: control law 'tests.link_support:make_failing_law' "
                              "raised at t=0.250 s: ValueError: weights are not finite")
    assert len(result.t) == 50


def test_pipelined_udp_is_bit_identical_to_pipelined_in_process(_fly):
    in_process = _fly(pipeline=True)
    over_udp = _fly(transport="udp", pipeline=True,
                    downlink_faults=PacketFaults(loss=0.05, duplication=0.02, seed=3),
                    uplink_faults=PacketFaults(loss=0.05, duplication=0.02, seed=4))
    assert in_process.completed and over_udp.completed
    assert np.array_equal(in_process.measurements, over_udp.measurements)


def test_control_link_in_a_runner_loop_matches_fly(t2, design, reference):
    from harness.flight.control_link import ControlLink

    a = t2()
    y = a.y0.as_array()
    rows = []
    with ControlLink(LAW, design, DT, LinkOptions(transport="udp"),
                     initial_surfaces=a.kwargs["initial_surfaces"]) as link:
        for k in range(N):
            rows.append(y)
            u = link(k, y, doublet(k * DT))
            y = a.plant.step(u, a.kwargs["throttle"]).as_array()
    assert np.array_equal(np.array(rows), reference.measurements)
