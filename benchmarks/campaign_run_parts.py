"""Where a campaign run's worker time goes, besides the flight: its parts timed apart, and the
same flight in this process's main thread against a Dask worker thread with the cluster up.

    PYTHONPATH=$PWD python benchmarks/campaign_run_parts.py [--rounds 6]

The card is `bench_campaign.py`'s (short-doublet, the baseline law). Parts (best and median
of 7, one dispersed run as `harness.campaigns.campaign.fly_run` makes it): the dispersed card
and condition, the design-cache lookup, the flight (`fly_once`), the history table, the
metrics, and the whole campaign task that does them (`fly_run`). Then `--rounds` rounds of 3
flights in the main thread and 3 as tasks of a 1-worker embedded cluster (`make_client(1)`,
as `harness campaign --workers 1`), interleaved: the median and minimum wall time, and the
median CPU time of the flying thread.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import timeit
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_campaign import CARD  # noqa: E402

from harness.campaigns.campaign import fly_run, plan
from harness.campaigns.cluster import close_client, make_client  # noqa: E402
from harness.cards.dispersions import dispersed_card  # noqa: E402
from harness.cards.loading import load_card  # noqa: E402
from harness.core.threads import one_core  # noqa: E402
from harness.flight.closed_loop import COMPLETED  # noqa: E402
from harness.flight.condition import (  # noqa: E402
    controller_design,
    dispersed_condition,  # noqa: E402
    prepare_condition,
)
from harness.flight.metrics import card_metrics  # noqa: E402
from harness.flight.runner import fly_once, history_table  # noqa: E402


def parts(card, cond) -> None:
    disp = card.dispersions
    task = plan(card, disp, 2026, 2)[1]
    run_card = dispersed_card(card, disp, task.values, task.seed)
    run_cond = dispersed_condition(cond, task.values)
    spec = run_card.controllers[0]
    design = controller_design(run_cond, spec)
    aircraft, flight = fly_once(run_card, run_cond, spec, design, "in_process")
    history = history_table(aircraft, flight, None)
    steps = {
        "dispersed card and condition": lambda: (dispersed_card(card, disp, task.values,
                                                                task.seed),
                                                 dispersed_condition(cond, task.values)),
        "design-cache lookup": lambda: controller_design(run_cond, spec),
        "flight (fly_once)": lambda: fly_once(run_card, run_cond, spec, design, "in_process"),
        "history table": lambda: history_table(aircraft, flight, None),
        "metrics": lambda: card_metrics(aircraft.plan, history, COMPLETED),
        "the whole task (fly_run)": lambda: fly_run(card, cond, disp, task),
    }
    for name, step in steps.items():
        times = timeit.repeat(step, number=1, repeat=7)
        print(f"{name:30s} {min(times) * 1e3:8.2f} ms best, {statistics.median(times) * 1e3:8.2f} "
              f"ms median of 7")


def flight_times(card, cond, spec, design) -> tuple[float, float]:
    """One in-process flight: (wall s, CPU s of the flying thread)."""
    t0, c0 = time.perf_counter(), time.thread_time()
    fly_once(card, cond, spec, design, "in_process")
    return time.perf_counter() - t0, time.thread_time() - c0


def threads(card, cond, rounds: int) -> None:
    spec = card.controllers[0]
    design = controller_design(cond, spec)
    flight_times(card, cond, spec, design)
    client = make_client(1, dashboard=False)
    try:
        client.wait_for_workers(1)
        client.submit(flight_times, card, cond, spec, design, pure=False).result()
        main, worker = [], []
        for _ in range(rounds):
            main += [flight_times(card, cond, spec, design) for _ in range(3)]
            worker += client.gather([client.submit(flight_times, card, cond, spec, design,
                                                   pure=False) for _ in range(3)])
    finally:
        close_client(client)
    for name, times in (("main thread", main), ("worker thread", worker)):
        wall = [w for w, _ in times]
        print(f"{name:14s} wall median {statistics.median(wall) * 1e3:6.1f} ms, min "
              f"{min(wall) * 1e3:6.1f} ms; thread CPU median "
              f"{statistics.median(c for _, c in times) * 1e3:6.1f} ms ({len(times)} flights)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=6)
    args = ap.parse_args()
    one_core()
    card = load_card(CARD)
    card = card.model_copy(update={"controllers": [card.controllers[0]]})
    cond = prepare_condition(card)
    parts(card, cond)
    threads(card, cond, args.rounds)


if __name__ == "__main__":
    main()
