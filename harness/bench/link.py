"""`harness bench`: frames/s of the T2 three ways - raw JSBSim stepping (no controller), the
law in-process (through the codec), the law over UDP lockstep to a `harness ground` process -
and a fourth, UDP lockstep with the one-frame pipeline (a card's `link.pipeline`: the aircraft
steps while the ground computes; `--no-pipeline` skips it).

All three fly the same 60 s (default) from the same trim point; the two closed-loop legs fly
pilot rate doublets with the DF-MRAC + ALR law (`dfmrac_alr`), without ground-station
telemetry or .tlog. Setup (trim, linearization, design, starting the ground process) is not
timed. Ratios are to the raw leg.
"""

from __future__ import annotations

import argparse
import cProfile
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from harness.aircraft.sim import FRAME_DT, T2Sim
from harness.aircraft.trim import trim
from harness.core import jsonio
from harness.core.errors import HarnessError
from harness.flight.closed_loop import fly
from harness.flight.control_link import LinkOptions
from harness.ground.process import GroundProcess, host_law

BENCH_ALT_FT = 800.0
BENCH_ALPHA_DEG = 3.0


def t2_design(tp, sim: T2Sim | None = None) -> dict:
    """The AirSTAR design (plain data) at trim point `tp` (`harness design`'s recipe)."""
    from harness.flight.design import design_from_trim

    return design_from_trim(tp, sim).to_dict()


ROLL_DOUBLET_RAD_S = math.radians(10.0)
PITCH_DOUBLET_RAD_S = math.radians(5.0)


def rate_doublets(t: float) -> np.ndarray:
    """A 10 deg/s roll-rate doublet (1 s + 1 s) and a 5 deg/s pitch-rate doublet
    (0.5 s + 0.5 s), repeating every 10 s. (With 20 deg/s roll doublets the seed's DF-MRAC
    gains diverge after ~24 s on the T2, which would make the timing meaningless.)"""
    tau = t % 10.0
    a = ROLL_DOUBLET_RAD_S
    p = a if 1.0 <= tau < 2.0 else -a if 2.0 <= tau < 3.0 else 0.0
    b = PITCH_DOUBLET_RAD_S
    q = b if 5.0 <= tau < 5.5 else -b if 5.5 <= tau < 6.0 else 0.0
    return np.array([p, q, 0.0])


def _leg(label: str, frames: int, run) -> float:
    """frames/s of `run()` (a closed-loop flight that must complete without diverging)."""
    t0 = time.perf_counter()
    result = run()
    elapsed = time.perf_counter() - t0
    if result is not None:
        if not result.completed:
            raise HarnessError(f"bench leg {label} did not complete: {result.verdict}")
        if not np.all(np.isfinite(result.measurements)):
            raise HarnessError(f"bench leg {label}: the flight diverged, timing is meaningless")
    return frames / elapsed


def main(args: argparse.Namespace) -> int:
    frames = int(round(args.seconds / FRAME_DT))
    if frames < 1:
        raise HarnessError(f"--seconds must give at least one frame, got {args.seconds}")
    if args.repeat < 1:
        raise HarnessError(f"--repeat must be >= 1, got {args.repeat}")
    tp = trim(BENCH_ALT_FT, alpha_deg=BENCH_ALPHA_DEG)
    workdir = Path(tempfile.mkdtemp(prefix="harness-bench-"))
    design_path = workdir / "design.json"
    design_path.write_text(jsonio.dumps(t2_design(tp)))
    surfaces, throttle = tp.surfaces_rad, tp.throttle

    def raw() -> None:
        sim = T2Sim()
        sim.initialize(tp.state, surfaces, throttle)
        step = sim.step
        t0 = time.perf_counter()
        for _ in range(frames):
            step(surfaces, throttle)
        return frames / (time.perf_counter() - t0)

    def closed_loop(link: LinkOptions, hosted=None):
        plant = T2Sim()
        y0 = plant.initialize(tp.state, surfaces, throttle)
        return _leg(link.transport, frames, lambda: fly(
            plant, y0, frames, FRAME_DT, args.law, design_path, pilot=rate_doublets,
            throttle=throttle, initial_surfaces=surfaces, link=link, hosted=hosted))

    hosted = host_law(args.law, design_path)
    ground = GroundProcess(args.law, design_path, extra_args=("--keep-serving",),
                           idle_timeout_s=None)  # serves every leg; silent between them
    udp = {"transport": "udp", "attach": ground.address, "telemetry": None}
    legs = {
        "raw_steps_per_s": raw,
        "in_process_steps_per_s": lambda: closed_loop(LinkOptions(telemetry=None), hosted),
        "link_steps_per_s": lambda: closed_loop(LinkOptions(**udp)),
    }
    if args.pipeline:
        legs["link_pipelined_steps_per_s"] = lambda: closed_loop(
            LinkOptions(pipeline=True, **udp))
    runs: dict[str, list[float]] = {key: [] for key in legs}
    profiler = cProfile.Profile() if args.profile else None
    try:
        for _ in range(args.repeat):  # legs interleaved; the best of the repeats is kept
            for key, leg in legs.items():
                if profiler is not None and key == "in_process_steps_per_s":
                    profiler.enable()
                runs[key].append(leg())
                if profiler is not None:
                    profiler.disable()
    finally:
        ground.terminate()
    if profiler is not None:
        profiler.dump_stats(args.profile)
    results: dict = {key: max(rates) for key, rates in runs.items()}
    raw_fps = results["raw_steps_per_s"]
    results.update({
        "frames": frames, "law": args.law, "frame_rate_hz": 1.0 / FRAME_DT,
        "repeats": args.repeat,
        "in_process_ratio": results["in_process_steps_per_s"] / raw_fps,
        "link_ratio": results["link_steps_per_s"] / raw_fps,
        "link_real_time_factor": results["link_steps_per_s"] * FRAME_DT,
    })
    if args.pipeline:
        results["link_pipelined_ratio"] = results["link_pipelined_steps_per_s"] / raw_fps
    results["frame_us"] = frame_budget(results)
    results["paired_ratios"] = paired_ratios(runs)
    if args.json:
        print(jsonio.dumps(results))
        return 0
    print(f"T2, {args.seconds:g} s at {1 / FRAME_DT:g} Hz ({frames} frames), law {args.law}, "
          f"best of {args.repeat}")
    print(f"  raw JSBSim stepping      {raw_fps:9.0f} frames/s  "
          f"({raw_fps * FRAME_DT:6.1f}x real time)")
    for key, label in (("in_process_steps_per_s", "law in-process"),
                       ("link_steps_per_s", "law over UDP lockstep"),
                       ("link_pipelined_steps_per_s", "UDP, 1-frame pipeline")):
        if key in results:
            fps = results[key]
            print(f"  {label:24s} {fps:9.0f} frames/s  ({fps * FRAME_DT:6.1f}x real time, "
                  f"{fps / raw_fps:5.1%} of raw)")
    if args.repeat > 1:
        print(f"  ratios to raw paired within each of the {args.repeat} repeats, "
              "median [min, max]: " + ", ".join(
                  f"{key.removesuffix('_ratio')} {r['median']:.3f} [{r['min']:.3f}, "
                  f"{r['max']:.3f}]" for key, r in results["paired_ratios"].items()))
    budget = results["frame_us"]
    print(f"  per frame: JSBSim step {budget['jsbsim_step']:.1f} us, + law, codec and protocol "
          f"of both sides {budget['law_codec_protocol']:.1f} us, + UDP exchange "
          f"{budget['udp_exchange']:.1f} us"
          + (f"; pipelined period {budget['pipelined_period']:.1f} us"
             if "pipelined_period" in budget else ""))
    return 0


def paired_ratios(runs: dict[str, list[float]]) -> dict[str, dict[str, float]]:
    """Each closed-loop leg's rate over the raw leg flown just before it in the same repeat,
    as median, min and max over the repeats (a load that changes between repeats moves both
    legs of a pair alike)."""
    raw = runs["raw_steps_per_s"]
    out = {}
    for key, name in (("in_process_steps_per_s", "in_process_ratio"),
                      ("link_steps_per_s", "link_ratio"),
                      ("link_pipelined_steps_per_s", "link_pipelined_ratio")):
        if key in runs:
            ratios = [leg / r for leg, r in zip(runs[key], raw, strict=True)]
            out[name] = {"median": statistics.median(ratios), "min": min(ratios),
                         "max": max(ratios)}
    return out


def frame_budget(results: dict) -> dict[str, float]:
    """Where a frame's wall time goes (us), from the legs' rates: raw stepping; what the
    in-process run adds (law, codec, lockstep protocol, both sides serialized); what strict UDP
    adds (sockets and waking the other process); the pipelined period, which overlaps the
    aircraft's step with the ground's law."""
    raw = 1e6 / results["raw_steps_per_s"]
    in_process = 1e6 / results["in_process_steps_per_s"]
    out = {"jsbsim_step": raw, "law_codec_protocol": in_process - raw,
           "udp_exchange": 1e6 / results["link_steps_per_s"] - in_process}
    if "link_pipelined_steps_per_s" in results:
        out["pipelined_period"] = 1e6 / results["link_pipelined_steps_per_s"]
    return out
