"""Where a link frame's time goes: per-frame CPU time of each part (process time, best of 7
repeats, so other load on the machine inflates it least), and the bare in-process loop with
JSBSim's step timed inside it (against the step alone: what the two cost each other); then,
in wall time, a bare UDP round trip between two processes and the bare loop over UDP strict
to a `harness ground` process with the step timed inside it. The codec rows run the C fast
path when it is built (`benchmarks/bench_link_codec.py` compares it with the Python code).

Run: PYTHONPATH=$PWD python benchmarks/bench_link_parts.py [--law dfmrac_alr]
"""

from __future__ import annotations

import argparse
import io
import json
import os
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from harness.aircraft.sim import FRAME_DT, T2Sim
from harness.aircraft.trim import trim
from harness.link import codec
from harness.link import mavlink2 as wire
from harness.link.lockstep import AircraftProtocol, GroundProtocol
from harness.link.lockstep_io import LocalGround, LockstepClient


def best_us(fn, number: int = 4000) -> float:
    runs = timeit.repeat(fn, number=number, repeat=7, timer=time.process_time)
    return min(runs) / number * 1e6


class _TimedPlant:
    """A plant that adds up the time (`clock`: process time by default) of its `step`:
    `inner` (a T2Sim), or with None the first frame again (the loop without JSBSim)."""

    def __init__(self, inner, frame, clock=time.process_time) -> None:
        self.inner, self.frame, self.spent, self.clock = inner, frame, 0.0, clock

    def step(self, surfaces, throttle):
        if self.inner is None:
            return self.frame
        t0 = self.clock()
        y = self.inner.step(surfaces, throttle)
        self.spent += self.clock() - t0
        return y


def udp_round_trip_us(n: int = 20_000) -> float:
    """Wall time of a UDP round trip between this process and a forked one through
    `UdpTransport` (both ends spinning), a 270-byte datagram out and 60 bytes back: the
    hand-over a strict lockstep frame pays twice, without any work on either side."""
    from harness.link.transport import UdpTransport

    server = UdpTransport()
    pid = os.fork()
    if pid == 0:  # the echo: until told to stop, or silent for 2 s
        try:
            while (datagram := server.recv(2.0)) not in (None, b"stop"):
                server.send(datagram[:60])
        finally:
            os._exit(0)
    client = UdpTransport(remote=server.local_address)
    try:
        message = bytes(270)
        for i in range(200 + n):
            if i == 200:
                t0 = time.perf_counter()
            client.send(message)
            if client.recv(1.0) is None:
                raise SystemExit("bench_link_parts: the UDP echo did not answer")
        return (time.perf_counter() - t0) / n * 1e6
    finally:
        client.send(b"stop")
        os.waitpid(pid, 0)


def loop_rows(tp, law: str, frames: int = 2000) -> list[tuple[str, float]]:
    """The bare in-process loop (`harness.flight.closed_loop.fly`, no telemetry) per frame,
    JSBSim's step inside it, and the loop with a plant that does not step: what the loop's
    Python costs, and what JSBSim and it cost each other (caches) when they alternate."""
    from harness.bench.link import rate_doublets, t2_design
    from harness.flight.closed_loop import fly
    from harness.flight.control_link import LinkOptions
    from harness.ground.process import host_law

    design_path = Path(tempfile.mkdtemp(prefix="bench-link-parts-")) / "design.json"
    design_path.write_text(json.dumps(t2_design(tp)))
    hosted = host_law(law, design_path)
    best: dict[str, float] = {}
    for _ in range(7):
        for name, jsbsim in (("loop", True), ("null", False)):
            sim = T2Sim()
            y0 = sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
            plant = _TimedPlant(sim if jsbsim else None, y0)
            t0 = time.process_time()
            fly(plant, y0, frames, FRAME_DT, law, design_path, pilot=rate_doublets,
                throttle=tp.throttle, initial_surfaces=tp.surfaces_rad,
                link=LinkOptions(telemetry=None), hosted=hosted)
            spent = (time.process_time() - t0) / frames * 1e6
            best[name] = min(best.get(name, spent), spent)
            if jsbsim:
                step = plant.spent / frames * 1e6
                best["step"] = min(best.get("step", step), step)
    return [(f"bare in-process loop, {law}: a frame", best["loop"]),
            ("  of which JSBSim's step (T2Sim.step inside the loop)", best["step"]),
            ("  the same loop, a plant that does not step", best["null"])]


def udp_rows(tp, law: str, frames: int = 2000) -> list[tuple[str, float]]:
    """The bare loop over UDP strict to a `harness ground` process, in wall time (its frames
    wait for the ground), and JSBSim's step inside it; best of 5."""
    from harness.bench.link import rate_doublets, t2_design
    from harness.flight.closed_loop import fly
    from harness.flight.control_link import LinkOptions
    from harness.ground.process import GroundProcess

    design_path = Path(tempfile.mkdtemp(prefix="bench-link-parts-")) / "design.json"
    design_path.write_text(json.dumps(t2_design(tp)))
    ground = GroundProcess(law, design_path, extra_args=("--keep-serving",),
                           idle_timeout_s=None)
    frame = step = float("inf")
    try:
        for _ in range(5):
            sim = T2Sim()
            y0 = sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
            plant = _TimedPlant(sim, y0, time.perf_counter)
            t0 = time.perf_counter()
            fly(plant, y0, frames, FRAME_DT, law, design_path, pilot=rate_doublets,
                throttle=tp.throttle, initial_surfaces=tp.surfaces_rad,
                link=LinkOptions(transport="udp", attach=ground.address, telemetry=None))
            frame = min(frame, (time.perf_counter() - t0) / frames * 1e6)
            step = min(step, plant.spent / frames * 1e6)
    finally:
        ground.terminate()
    return [("UDP round trip through UdpTransport, both ends spinning (wall)",
             udp_round_trip_us()),
            (f"bare UDP strict loop, {law}: a frame (wall)", frame),
            ("  of which JSBSim's step (T2Sim.step inside the loop, wall)", step)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--law", default="dfmrac_alr")
    args = ap.parse_args()
    tp = trim(800.0, alpha_deg=3.0)
    sim = T2Sim()
    frame = sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    y, pilot, surfaces = frame.as_array(), np.array([0.1, 0.0, 0.0]), tp.surfaces_rad
    rows: list[tuple[str, float]] = []

    mav = mavlink.MAVLink(io.BytesIO(), srcSystem=1, srcComponent=1)
    msg = mavlink.MAVLink_hil_actuator_controls_message(5000, surfaces.tolist(), 160, 1)
    packet = msg.pack(mav)
    rows.append(("pymavlink: pack one HIL_ACTUATOR_CONTROLS", best_us(lambda: msg.pack(mav))))
    rows.append(("pymavlink: parse it", best_us(lambda: mav.parse_buffer(packet))))
    packer, parser = wire.Packer(1, 1), wire.Parser()
    rows.append(("harness: pack it", best_us(
        lambda: codec.encode_uplink(packer, 5000, surfaces))))
    rows.append(("harness: parse it (general parser)", best_us(lambda: parser.parse(packet))))
    rows.append(("harness: read it (the aircraft's fast path)", best_us(
        lambda: codec.read_exact_uplink(parser, packet))))

    rows.append(("aircraft: encode downlink (5 messages)", best_us(
        lambda: codec.encode_downlink(packer, 5000, y, pilot))))
    datagram = codec.encode_downlink(packer, 5000, y, pilot)
    assembler = codec.FrameAssembler()
    rows.append(("ground: read downlink frame (fast path)", best_us(
        lambda: codec.read_exact_downlink(parser, assembler, datagram))))
    rows.append(("ground: parse downlink datagram (general)", best_us(
        lambda: parser.parse(datagram))))
    messages = parser.parse(datagram)
    rows.append(("ground: assemble + decode frame (general)", best_us(
        lambda: assembler.add_datagram(messages))))

    ground = GroundProtocol(lambda f: surfaces, lambda: None)
    client = LockstepClient(LocalGround(ground), AircraftProtocol(5000, session=1))
    client.connect()
    k = [0]

    def exchange() -> None:
        client.exchange(k[0] * 5000, y, pilot)
        k[0] += 1

    rows.append(("in-process lockstep exchange, null law", best_us(exchange)))
    rows.append(("JSBSim T2 step (harness.aircraft.sim.T2Sim.step)", best_us(
        lambda: sim.step(surfaces, tp.throttle), 2000)))
    try:
        from controllers.design import Design
        from controllers.law import make_law
        from harness.bench.link import t2_design

        design = Design.from_dict(t2_design(tp, sim))
        law = make_law(args.law, design)
        rows.append((f"law {args.law}: update + segment commands", best_us(
            lambda: design.segment_commands(law.update(0.0, y, pilot)))))
        from harness.ground.process import hosted_law

        hosted = hosted_law(args.law, design.to_dict())
        downlink = codec.DownlinkFrame(5000, y, pilot)
        rows.append((f"ground: the hosted {args.law}'s step (checks and mixing in its C call)",
                     best_us(lambda: hosted.step(downlink))))
    except ImportError as exc:
        rows.append((f"law {args.law} unavailable ({exc})", float("nan")))
    rows += loop_rows(tp, args.law)
    rows += udp_rows(tp, args.law)
    width = max(len(r[0]) for r in rows)
    for label, us in rows:
        print(f"{label:{width}s} {us:8.2f} us")
    out = Path(tempfile.gettempdir()) / "bench_link_parts.json"
    out.write_text(json.dumps(dict(rows)))


if __name__ == "__main__":
    main()
