"""Benchmark: the same Monte Carlo campaign on 1 and on 2 local Dask workers, in one run.

    PYTHONPATH=$PWD python benchmarks/bench_campaign.py [--runs 200] [--controller baseline]

The card is test_cards/examples/short_doublet.yaml (4 s of flight, its own dispersions),
flown with one controller so every task is one 4 s flight. Each leg gets a fresh campaign
folder and a fresh LocalCluster (processes, one thread each); the wall time of a leg is
from the first submission to the last result stored (cluster start-up is printed apart).
Prints both legs and the speed-up (goal >= 1.7x on 2 cores), with the CPU time the workers
used (cores they kept busy) and the load average, since the machine may be shared.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from harness.campaign import close_client, make_client, run_campaign
from harness.cards import load_card
from harness.paths import REPO_ROOT
from harness.runner import prepare_condition

CARD = REPO_ROOT / "test_cards" / "examples" / "short_doublet.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--controller", default="baseline")
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    args = ap.parse_args()
    card = load_card(CARD)
    card = card.model_copy(update={"controllers": [c for c in card.controllers
                                                   if c.name == args.controller]})
    cond = prepare_condition(card)
    print(f"card {card.id} ({card.duration_s:g} s), controller {args.controller}, "
          f"{args.runs} runs, seed {args.seed}, {os.cpu_count()} cores")
    walls: dict[int, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in (int(w) for w in args.workers.split(",")):
            t0 = time.perf_counter()
            client = make_client(n)
            client.wait_for_workers(n)
            start_s = time.perf_counter() - t0
            try:
                cpu0 = sum(client.run(time.process_time).values())
                t1 = time.perf_counter()
                out = run_campaign(card, cond, card.dispersions, args.seed, args.runs,
                                   Path(tmp) / f"w{n}", client, progress=False)
                walls[n] = time.perf_counter() - t1
                cpu = sum(client.run(time.process_time).values()) - cpu0
            finally:
                close_client(client)
            failed = int((out.rows["verdict"] != "completed").sum())
            load = os.getloadavg()[0]
            print(f"{n} worker(s): {walls[n]:7.1f} s wall for {out.flown} runs "
                  f"({walls[n] / max(out.flown, 1) * n:.3f} s per run per worker; worker CPU "
                  f"{cpu:.1f} s = {cpu / walls[n]:.2f} cores busy; cluster start "
                  f"{start_s:.1f} s; 1-min load after {load:.2f}; {failed} not completed, "
                  f"{len(out.errors)} errors)")
    if 1 in walls and 2 in walls:
        print(f"speed-up 2 vs 1 worker: {walls[1] / walls[2]:.2f}x (goal >= 1.7x)")


if __name__ == "__main__":
    main()
