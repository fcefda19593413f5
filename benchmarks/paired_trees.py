"""Two source trees against each other on one frame leg, sample by sample: each sample a fresh
process of one tree (``PYTHONPATH=TREE``), the trees alternating A B A B ..., so a drift of
the machine's speed (this VM's 2x swings between its fast and slow state) moves both. Prints
each tree's median [min, max] and the median of the pair-by-pair ratios A / B.

    python benchmarks/paired_trees.py TREE_A TREE_B [--leg loop|card] [--pairs 8]

Legs (each one sample of the `harness bench` leg of that name, in the tree's own code):
``loop``: the bare in-process loop over raw JSBSim (`Bench.loop_fps` / `Bench.raw_fps`, 10 s of
flight, the median of 3); ``card``: `short-doublet` flown in-process with its adaptive
controller over raw JSBSim and over the bare loop (medians of 5 interleaved flights of the
three, as `harness bench card`). A tree needs its C extensions built in place.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

SAMPLES = {
    "loop": """
import json, statistics
from harness.bench.frames import Bench
from harness.flight.control_link import LinkOptions
from harness.ground.process import host_law
b = Bench.make(10.0)
hosted = host_law(b.law, b.design_path)
ratios = []
for _ in range(3):
    raw = b.raw_fps()
    ratios.append(b.loop_fps(LinkOptions(telemetry=None), hosted) / raw)
print(json.dumps({"loop / raw": statistics.median(ratios)}))
""",
    "card": """
import json, statistics, time
from harness.bench.frames import SHORT_DOUBLET, Bench
from harness.cards.loading import load_card
from harness.flight.condition import controller_design, prepare_condition
from harness.flight.control_link import LinkOptions
from harness.flight.runner import fly_once
from harness.ground.process import host_law
card = load_card(SHORT_DOUBLET)
spec = next(c for c in card.controllers if c.law == "dfmrac_alr")
cond = prepare_condition(card)
design = controller_design(cond, spec)
frames = int(round(card.duration_s / 0.005))
b = Bench.make(card.duration_s)
hosted = host_law(b.law, b.design_path)
fly_once(card, cond, spec, design, "in_process")
raws, loops, cards = [], [], []
for _ in range(5):
    raws.append(b.raw_fps(frames))
    loops.append(b.loop_fps(LinkOptions(telemetry=None), hosted))
    t0 = time.perf_counter()
    _, flight = fly_once(card, cond, spec, design, "in_process")
    cards.append(len(flight.t) / (time.perf_counter() - t0))
raw, loop, fps = (statistics.median(v) for v in (raws, loops, cards))
print(json.dumps({"card / raw": fps / raw, "card / bare loop": fps / loop,
                  "bare loop / raw": loop / raw}))
""",
}


def sample(tree: Path, leg: str) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run([sys.executable, "-c", SAMPLES[leg]], env=env, cwd=tree,
                          capture_output=True, text=True)
    if done.returncode != 0:
        tail = (done.stderr.strip().splitlines() or ["(nothing on stderr)"])[-1]
        sys.exit(f"paired_trees: a {leg} sample of {tree} exited {done.returncode}: {tail}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("tree_a", type=Path)
    ap.add_argument("tree_b", type=Path)
    ap.add_argument("--leg", choices=sorted(SAMPLES), default="loop")
    ap.add_argument("--pairs", type=int, default=8)
    args = ap.parse_args()
    if args.pairs < 1:
        sys.exit(f"paired_trees: --pairs must be >= 1, got {args.pairs}")
    for tree in (args.tree_a, args.tree_b):
        if not (tree / "harness" / "__init__.py").is_file():
            sys.exit(f"paired_trees: {tree} is not a source tree of the harness")
    pairs = [(sample(args.tree_a, args.leg), sample(args.tree_b, args.leg))
             for _ in range(args.pairs)]
    for key in pairs[0][0]:
        a, b = ([p[i][key] for p in pairs] for i in (0, 1))
        ratio = statistics.median(x / y for x, y in zip(a, b, strict=True))
        print(f"{key}: A {statistics.median(a):.3f} [{min(a):.3f}, {max(a):.3f}], "
              f"B {statistics.median(b):.3f} [{min(b):.3f}, {max(b):.3f}], "
              f"A / B paired {ratio:.3f} ({args.pairs} pairs)")


if __name__ == "__main__":
    main()
