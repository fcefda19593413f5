"""The card flight and the bare closed loop of `bench_campaign.py`, for an instruction count.

Timing on a shared VM moves by +-15 % from one minute to the next; the number of instructions
a flight executes does not. Run each case under valgrind's callgrind and difference two runs,
so that the start-up (imports, the model load, the trim) cancels:

    valgrind --tool=callgrind --callgrind-out-file=/dev/null \\
        python benchmarks/flight_instructions.py card 0     # start-up + 1 warm-up flight
    ... card 2                                             # the same + 2 flights
    ... bare 1 800  /  ... bare 1 2400                     # 2 x (800 | 2400) bare frames
    ... raw 1 800  /  ... raw 1 2400                       # the same raw JSBSim steps
    ... campaign 0  /  ... campaign 20                     # start-up / + a 20-run campaign
    ... serial 1  /  ... serial 20                         # the runs without Dask
    ... suite 1                                            # the AirSTAR suite in one process

(each prints "Collected : N" on stderr). card: N(2) - N(0) = two in-process flights of the
800-frame `short-doublet` card (set-up included, as `bench_campaign.py` times it); plumbing:
the same with its model features off (`bench_campaign.without_model`); bare:
N(2400) - N(800) = 3,200 frames of the bare closed loop with the card's law (one warm-up and
one counted flight each, set-up cancelled); raw: the same for raw JSBSim stepping, the
frame legs' baseline (`T2Sim.step` at the trim surfaces, as `harness bench` steps it);
campaign: N(runs) - N(0) = a campaign of
`runs` runs of the card with its first controller on one worker, as `bench_campaign.py`'s
1-worker leg flies it (importing distributed and its dashboard, the embedded cluster, the
runs, the shutdown; every thread of the process is counted); serial: the same runs without
Dask (`bench_campaign.serial_leg`), so that campaign - serial is what Dask adds; suite:
`harness run test_cards/airstar` N times as one job slot flies it, in-process (start-up
included: compare trees on the same N); and

    campaign efficiency in instructions = frames flown x bare instructions a frame
                                          / the campaign's instructions

(Dask's periodic callbacks, e.g. its workers' heartbeats and memory monitor, run on a
clock: under callgrind's slowdown they fire about 50x as often per run, which counts
against the campaign.) Instructions per frame are the ratio's proxy that noise does not
move; callgrind runs Python about 50x slower (2-4 min a flight case here).
The same runs under ``valgrind --tool=cachegrind --cache-sim=yes`` difference the simulated
cache misses alike.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from harness.core.threads import ONE_CORE_ENV

# one thread per native pool from the start, as a campaign worker process has it: otherwise
# OpenBLAS starts its thread pool at numpy's import and callgrind counts what its idle
# server threads execute too
os.environ.update(ONE_CORE_ENV)
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_campaign import (  # noqa: E402
    CARD,
    _bare_flight,
    _card_flight,
    frames_flown,
    serial_leg,
    without_model,
)

from harness.cards.loading import load_card  # noqa: E402
from harness.core.threads import one_core  # noqa: E402
from harness.flight.condition import controller_design, prepare_condition  # noqa: E402


def campaign(card, cond, runs: int) -> None:
    """`runs` runs of `card` on a new 1-worker embedded cluster, into a scratch folder; prints
    the frames flown (as `bench_campaign.campaign_leg` counts them)."""
    from harness.campaigns.campaign import run_campaign
    from harness.campaigns.cluster import close_client, make_client

    with tempfile.TemporaryDirectory() as tmp:
        client = make_client(1, dashboard=False)
        try:
            out = run_campaign(card, cond, card.dispersions, 2026, runs, Path(tmp), client,
                               progress=False)
        finally:
            close_client(client)
    frames = frames_flown(out.rows)
    print(f"{out.flown} runs flown, {frames} frames, {len(out.errors)} errors")


def suite(n: int) -> None:
    """`harness run test_cards/airstar` `n` times in this process, one job, in-process
    transport, no telemetry (what one worker does, records, replay checks and plots
    included, without the sockets), into a scratch folder."""
    from harness.campaigns.suite import run_cards

    for _ in range(n):
        with tempfile.TemporaryDirectory() as tmp:
            run_cards([Path(__file__).resolve().parents[1] / "test_cards" / "airstar"], tmp,
                      transport="in_process", jobs=1, telemetry=None)


def main() -> None:
    which, n = sys.argv[1], int(sys.argv[2])
    frames = int(sys.argv[3]) if len(sys.argv) > 3 else 800
    if which not in ("card", "plumbing", "bare", "raw", "campaign", "serial", "suite"):
        raise SystemExit("usage: flight_instructions.py card|plumbing|bare|raw|campaign|"
                         "serial|suite N [FRAMES]")
    one_core()
    if which == "suite":
        suite(n)
        return
    card = load_card(CARD)
    if which in ("campaign", "serial"):
        card = card.model_copy(update={"controllers": card.controllers[:1]})
        cond = prepare_condition(card)
        if n and which == "campaign":
            campaign(card, cond, n)
        elif n:
            with tempfile.TemporaryDirectory() as tmp:
                frames = serial_leg(card, cond, 2026, n, Path(tmp), 1.0)["frames"]
            print(f"{n} runs flown without Dask, {frames} frames")
        return
    if which == "plumbing":  # the card with every model feature off (bench_campaign)
        card = list(without_model(card).values())[-1]
    cond = prepare_condition(card)
    spec = card.controllers[0]
    design = controller_design(cond, spec)
    if which == "bare":
        def flight():
            return _bare_flight(cond, spec.law, design, frames)
    elif which == "raw":
        from harness.aircraft.sim import T2Sim

        sim, tp = T2Sim(), cond.trim

        def flight():
            sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
            for _ in range(frames):
                sim.step(tp.surfaces_rad, tp.throttle)
    else:
        def flight():
            return _card_flight(card, cond, spec, design)
    flight()  # the first flight warms the caches up (and loads the worker's JSBSim)
    for _ in range(n):
        flight()


if __name__ == "__main__":
    main()
