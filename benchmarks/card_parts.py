"""A card flight's two parts against the bare loop: the run's set-up (the card's aircraft,
its compiled plan and turbulence, the hosted law, the link options) and its frames.

`harness bench card` reports the card, set-up included, against the bare in-process loop of
the same frames. This splits that ratio: each sample flies `short-doublet` in-process with
its adaptive controller (`harness.flight.runner.fly_once`) with `closed_loop.fly` timed
inside it, then the bare loop, interleaved; it prints the medians.

Run: python benchmarks/card_parts.py [-n 15]
"""

from __future__ import annotations

import argparse
import statistics
import time

import harness.flight.runner as runner
from harness.bench.frames import SHORT_DOUBLET, Bench
from harness.cards.loading import load_card
from harness.flight.condition import controller_design, prepare_condition
from harness.flight.control_link import LinkOptions
from harness.ground.process import host_law


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("-n", type=int, default=15, help="samples (15)")
    args = ap.parse_args()
    if args.n < 1:
        ap.error(f"-n must be at least 1, got {args.n}")
    card = load_card(SHORT_DOUBLET)
    spec = next(c for c in card.controllers if c.law == "dfmrac_alr")
    cond = prepare_condition(card)
    design = controller_design(cond, spec)
    bench = Bench.make(card.duration_s, spec.law)
    hosted = host_law(spec.law, bench.design_path)
    frames_s: list[float] = []
    fly = runner.fly

    def timed_fly(*a, **k):
        t0 = time.perf_counter()
        try:
            return fly(*a, **k)
        finally:
            frames_s.append(time.perf_counter() - t0)

    runner.fly = timed_fly
    try:
        runner.fly_once(card, cond, spec, design, "in_process")  # warm-up: the card's caches
        total, flown, bare = [], [], []
        for _ in range(args.n):
            frames_s.clear()
            t0 = time.perf_counter()
            _, flight = runner.fly_once(card, cond, spec, design, "in_process")
            total.append(time.perf_counter() - t0)
            flown.append(frames_s[0])
            bare.append(bench.frames / bench.loop_fps(LinkOptions(telemetry=None), hosted))
    finally:
        runner.fly = fly
    n = len(flight.t)
    med = statistics.median
    setup = [t - f for t, f in zip(total, flown, strict=True)]
    print(f"{card.id}, {spec.name} ({spec.law}), {n} frames, median of {args.n} samples")
    print(f"  bare in-process loop        {med(bare) / n * 1e6:7.1f} us a frame")
    print(f"  card, set-up included       {med(total) / n * 1e6:7.1f} us a frame, "
          f"{med(bare) / med(total):.3f} of the bare loop")
    print(f"  card, its frames alone      {med(flown) / n * 1e6:7.1f} us a frame, "
          f"{med(bare) / med(flown):.3f} of the bare loop")
    print(f"  card set-up                 {med(setup) * 1e3:7.2f} ms a run "
          f"({med(setup) / n * 1e6:.1f} us a frame)")


if __name__ == "__main__":
    main()
