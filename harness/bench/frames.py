"""The frame legs of `harness bench`, each against raw JSBSim stepping measured in the same
process just before each of its samples (`raw_fps`: `T2Sim.step` with the trim surfaces, no
controller, as `harness bench`'s raw leg):

- ``jsbsim``: raw T2 steps/s, against JSBSim's bundled 737 at the same step (a check on the
  machine's speed that does not depend on the T2 model);
- ``law``: DF-MRAC + ALR's `update` alone on the measurements of a bare flight, frames/s;
- ``link``: the bare closed loop (`harness.flight.closed_loop.fly`, rate doublets, no card)
  in-process strict, over UDP strict and over UDP with the one-frame pipeline;
- ``card``: test_cards/examples/short_doublet.yaml flown in-process with its adaptive
  controller (`harness.flight.runner.fly_once`: the card's inputs, faults, sensing and
  history rows on top of the bare loop), also printed against the bare loop; a sample is
  the medians of `CARD_REPEATS` interleaved flights of each (a card is 0.1 s of CPU).
"""

from __future__ import annotations

import json
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.aircraft.sim import FRAME_DT, T2Sim
from harness.aircraft.trim import TrimPoint, trim
from harness.bench.link import BENCH_ALPHA_DEG, BENCH_ALT_FT, rate_doublets, t2_design
from harness.bench.sample import Leg, ratio_text
from harness.core import jsonio
from harness.core.errors import HarnessError
from harness.core.paths import REPO_ROOT
from harness.flight.closed_loop import fly
from harness.flight.control_link import LinkOptions

SHORT_DOUBLET = REPO_ROOT / "test_cards" / "examples" / "short_doublet.yaml"
CARD_REPEATS = 5  # flights of raw JSBSim, the bare loop and the card in one card-leg sample


@dataclass
class Bench:
    """What every frame leg shares: the trim point, its design (a file for the ground), the
    law, the frames of a sample and one T2 for the raw baseline."""

    tp: TrimPoint
    design_path: Path
    law: str
    frames: int
    sim: T2Sim

    @classmethod
    def make(cls, seconds: float, law: str = "dfmrac_alr") -> Bench:
        frames = int(round(seconds / FRAME_DT))
        if frames < 1:
            raise HarnessError(f"--seconds must give at least one frame, got {seconds:g}")
        sim = T2Sim()
        tp = trim(BENCH_ALT_FT, alpha_deg=BENCH_ALPHA_DEG, sim=sim)
        design_path = Path(tempfile.mkdtemp(prefix="harness-bench-")) / "design.json"
        design_path.write_text(jsonio.dumps(t2_design(tp, sim)))
        return cls(tp, design_path, law, frames, sim)

    def raw_fps(self, frames: int | None = None) -> float:
        """Raw JSBSim: `frames` steps of the T2 at the trim surfaces, steps/s."""
        frames = frames or self.frames
        sim, surfaces, throttle = self.sim, self.tp.surfaces_rad, self.tp.throttle
        sim.initialize(self.tp.state, surfaces, throttle)
        step = sim.step
        t0 = time.perf_counter()
        for _ in range(frames):
            step(surfaces, throttle)
        return frames / (time.perf_counter() - t0)

    def loop_fps(self, link: LinkOptions, hosted=None) -> float:
        """The bare closed loop with the law reached as `link` says, frames/s."""
        tp = self.tp
        plant = T2Sim()
        y0 = plant.initialize(tp.state, tp.surfaces_rad, tp.throttle)
        t0 = time.perf_counter()
        result = fly(plant, y0, self.frames, FRAME_DT, self.law, self.design_path,
                     pilot=rate_doublets, throttle=tp.throttle,
                     initial_surfaces=tp.surfaces_rad, link=link, hosted=hosted)
        elapsed = time.perf_counter() - t0
        if not result.completed or not np.all(np.isfinite(result.measurements)):
            raise HarnessError(f"bench loop ({link.transport}) did not fly: {result.verdict}")
        return self.frames / elapsed


def jsbsim_leg(bench: Bench, n: int) -> Leg:
    import jsbsim

    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir(), None)
    fdm.set_debug_level(0)
    fdm.load_model("737")
    fdm.set_dt(FRAME_DT)
    fdm["ic/h-sl-ft"], fdm["ic/vc-kts"], fdm["ic/gamma-deg"] = 10000.0, 250.0, 0.0
    fdm.run_ic()
    leg = Leg("jsbsim", "T2 steps/s", "JSBSim's bundled 737, raw FGFDMExec.run()",
              "T2 / 737", goal="(the machine's and the model's speed)")
    for _ in range(n):
        t0 = time.perf_counter()
        for _ in range(bench.frames):
            fdm.run()
        boeing = bench.frames / (time.perf_counter() - t0)
        t2 = bench.raw_fps()
        leg.add(t2, boeing, t2 / boeing)
    leg.extra["T2 real-time factor (median)"] = f"{np.median(leg.values) * FRAME_DT:.1f}x"
    return leg


def law_leg(bench: Bench, n: int) -> Leg:
    """The law's `update` alone on the sensor frames of one bare flight."""
    from controllers import kernels
    from controllers.design import Design
    from harness.ground.laws import build_law
    from harness.ground.process import host_law
    from harness.link import codec

    hosted = host_law(bench.law, bench.design_path)
    tp = bench.tp
    plant = T2Sim()
    y0 = plant.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    flight = fly(plant, y0, bench.frames, FRAME_DT, bench.law, None, pilot=rate_doublets,
                 throttle=tp.throttle, initial_surfaces=tp.surfaces_rad,
                 link=LinkOptions(telemetry=None), hosted=hosted)
    design = Design.from_dict(json.loads(bench.design_path.read_text()))
    order = [codec.MEASUREMENT_FIELDS.index(f) for f in design.sensor_fields]
    ys = flight.measurements[:, order]
    pilot = flight.pilot
    leg = Leg("law", "law frames/s", "raw JSBSim", "law frames/s / raw JSBSim steps/s",
              baseline_unit="steps/s", goal="> 1 (cheaper than a JSBSim step)")
    for _ in range(n):
        law = build_law(bench.law, design)
        t0 = time.perf_counter()
        for k in range(len(ys)):
            law.update(k * FRAME_DT, ys[k], pilot[k])
        fps = len(ys) / (time.perf_counter() - t0)
        raw = bench.raw_fps()
        leg.add(fps, raw, fps / raw)
    leg.extra["law frame (median)"] = f"{1e6 / np.median(leg.values):.1f} us, law {bench.law}"
    leg.extra["law path"] = ("the C frame (controllers._kernels)" if kernels.KERNELS is not None
                             else f"the Python definition: {kernels.KERNELS_ERROR}")
    return leg


def link_legs(bench: Bench, n: int) -> list[Leg]:
    """The bare loop in-process strict, UDP strict, UDP pipelined; samples interleaved."""
    from harness.ground.process import GroundProcess, host_law

    hosted = host_law(bench.law, bench.design_path)
    ground = GroundProcess(bench.law, bench.design_path, extra_args=("--keep-serving",),
                           idle_timeout_s=None)  # serves every sample; silent between them
    udp = {"transport": "udp", "attach": ground.address, "telemetry": None}
    runs = {"link in-process strict": (LinkOptions(telemetry=None), hosted, ">= 0.6"),
            "link UDP strict": (LinkOptions(**udp), None, ">= 0.45"),
            "link UDP pipelined": (LinkOptions(pipeline=True, **udp), None, ">= 0.75")}
    legs = {name: Leg(name, "frames/s", "raw JSBSim", "of raw JSBSim", goal=goal)
            for name, (_, _, goal) in runs.items()}
    try:
        for _ in range(n):
            for name, (options, host, _) in runs.items():
                raw = bench.raw_fps()
                fps = bench.loop_fps(options, host)
                legs[name].add(fps, raw, fps / raw)
    finally:
        ground.terminate()
    for leg in legs.values():
        leg.extra["frame (median)"] = f"{1e6 / np.median(leg.values):.1f} us, law {bench.law}"
    return list(legs.values())


def card_leg(bench: Bench, n: int, card_path: Path = SHORT_DOUBLET) -> Leg:
    """The card flown in-process with its controller of `bench.law` (else its first), each
    sample against raw JSBSim and against the bare in-process loop of the same frames."""
    from harness.cards.loading import load_card
    from harness.flight.condition import controller_design, prepare_condition
    from harness.flight.runner import fly_once
    from harness.ground.process import host_law

    card = load_card(card_path)
    spec = next((c for c in card.controllers if c.law == bench.law), card.controllers[0])
    cond = prepare_condition(card)
    design = controller_design(cond, spec)
    card_frames = int(round(card.duration_s / FRAME_DT))
    bare = Bench(bench.tp, bench.design_path, spec.law, card_frames, bench.sim)
    hosted = host_law(spec.law, bench.design_path)
    leg = Leg("card", "frames/s", "raw JSBSim", "of raw JSBSim", goal=">= 0.5")
    of_bare = []
    fly_once(card, cond, spec, design, "in_process")  # warm-up: the card's caches

    def card_fps() -> float:
        t0 = time.perf_counter()
        _, flight = fly_once(card, cond, spec, design, "in_process")
        fps = len(flight.t) / (time.perf_counter() - t0)
        if not flight.completed:
            raise HarnessError(f"bench card {card.id} did not complete: {flight.verdict}")
        return fps

    for _ in range(n):
        # a short card: each sample the medians of CARD_REPEATS flights of the three,
        # interleaved, so that a swing of the machine's speed within the sample moves all three
        raws, loops, cards = [], [], []
        for _ in range(CARD_REPEATS):
            raws.append(bench.raw_fps(card_frames))
            loops.append(bare.loop_fps(LinkOptions(telemetry=None), hosted))
            cards.append(card_fps())
        raw, loop, fps = (float(np.median(v)) for v in (raws, loops, cards))
        leg.add(fps, raw, fps / raw)
        of_bare.append(fps / loop)
    leg.extra["of the bare in-process loop (median [min, max]; goal >= 0.8)"] = (
        ratio_text(of_bare))
    leg.extra["card"] = f"{card.id}, controller {spec.name} ({spec.law}), {card_frames} frames"
    return leg
