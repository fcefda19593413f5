"""A suite of cards flown and judged: every controller of every card, then its card result.

The flights and their records are `harness.flight.runner`'s; this layer measures each run
(`card_metrics`: `harness.flight.metrics` with the card's fault onsets and thresholds, written
into the run's record as ``metrics.json``) and evaluates the card's pass criteria into a
`CardResult` (`harness.results.result_set`). Cards fly in parallel processes, one per core by
default; each job slot (a worker process, or this process when one job flies) keeps one ground
process (`harness.ground.process.GroundSlot`) for all its runs over UDP, started at its first
run: a run still has a session of its own on its own law, design and declaration, but not the
ground's start (about 1 s of imports) of its own.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.util
import os
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, wait
from pathlib import Path

import numpy as np

from harness.cards.card import Card
from harness.cards.loading import load_cards
from harness.core import interrupt
from harness.core.heap import freeze_loaded
from harness.core.threads import one_core
from harness.flight import record
from harness.flight.condition import prepare_condition
from harness.flight.runner import BATCH, LiveOptions, check_not_stopped, fly_controller
from harness.ground.kept import GroundSlot
from harness.ground.process import ExternalGround
from harness.link import codec
from harness.link.gcs import GcsUrl
from harness.link.telemetry import DEFAULT_TELEMETRY
from harness.link.transport import SPIN_ENV
from harness.results.plots import card_plots
from harness.results.result_set import CardResult, card_result


def fly_card(card: Card, results_dir: Path, transport: str = "udp",
             telemetry: tuple[GcsUrl, ...] | None = DEFAULT_TELEMETRY,
             first_system_id: int = codec.AIRCRAFT_SYSTEM_ID,
             ground: ExternalGround | None = None, live: LiveOptions = BATCH,
             kept_ground: GroundSlot | None = None) -> CardResult:
    """Every controller of one card; the card's result with its pass criteria evaluated.

    The i-th controller's run is published to `telemetry` as system first_system_id + i;
    `ground`, `live`, `kept_ground`: see `fly_controller`. The result's `wall_s` holds the
    wall seconds of each controller's flight (the card's trim, shared, not counted)."""
    check_not_stopped()
    cond = prepare_condition(card)
    runs, wall_s = {}, {}
    for i, spec in enumerate(card.controllers):
        start = time.perf_counter()
        runs[spec.name] = fly_controller(card, cond, spec, results_dir, transport, telemetry,
                                         telemetry_system_id(first_system_id + i), ground, live,
                                         kept_ground)
        wall_s[spec.name] = time.perf_counter() - start
    folders = {spec.name: record.run_dir(results_dir, card.id, spec.name)
               for spec in card.controllers}
    histories = {name: record.read_run(folder)[1] for name, folder in folders.items()}
    records = {name: record.record_sha256(folder) for name, folder in folders.items()}
    result = card_result(card, runs, histories, records)
    result.wall_s = wall_s
    return result


def telemetry_system_id(run_number: int) -> int:
    """The MAVLink system id (1..255) of the run_number-th run (1-based) of a suite."""
    return 1 + (run_number - 1) % 255


_WORKER_GROUND: GroundSlot | None = None  # a worker process's kept ground (`_start_worker`)


def _fly_card_file(path: str, results_dir: str, transport: str,
                   telemetry: tuple[GcsUrl, ...] | None, first_system_id: int,
                   laws: dict[str, str], ground: ExternalGround | None,
                   key_file: Path | None, live: LiveOptions, svg: bool) -> CardResult:
    one_core()  # a worker process flies on one core (harness.core.threads)
    with interrupt.worker_task():
        (card,) = load_cards([path], key_file is not None)
        result = fly_card(card.with_laws(laws).with_key(key_file), Path(results_dir),
                          transport, telemetry, first_system_id, ground, live, _WORKER_GROUND)
    # the plot is drawn here, in parallel with the other workers' cards, and the histories
    # (megabytes per run) stay on disk instead of being pickled back to the parent
    return _plotted(result, svg)


def _plotted(result: CardResult, svg: bool) -> CardResult:
    """`result` with its plots drawn (the SVG too with `svg`) and its histories dropped: a
    suite holds one card's histories at a time (they are on disk), whatever its size or path
    (pool or serial)."""
    card_plots(result, svg)
    result.histories = {}
    return result


def _preload() -> None:
    """Import what a suite's runs import when they first need it (JSBSim, the trim and
    linear model's SciPy, the seed's laws, the record's Parquet, the plots' matplotlib) and
    freeze it (`harness.core.heap.freeze_loaded`): once, before the worker processes are
    forked, instead of once in each, and out of every collection of theirs."""
    import jsbsim  # noqa: F401
    import matplotlib
    import pyarrow.parquet  # noqa: F401
    import scipy.linalg  # noqa: F401
    import scipy.optimize  # noqa: F401
    from PIL import PngImagePlugin  # noqa: F401

    matplotlib.use("Agg")  # as the plots do (`harness.results.plots`)
    import matplotlib.pyplot  # noqa: F401

    import controllers.baseline  # noqa: F401
    import controllers.seed_laws  # noqa: F401
    import harness.aircraft.linearize  # noqa: F401
    import harness.flight.design  # noqa: F401
    import harness.ground.laws  # noqa: F401

    freeze_loaded()


def worker_environ(jobs: int, transport: str) -> dict[str, str]:
    """Environment of the runner's `jobs` worker processes (and so of their grounds): the link
    does not busy-poll when the lockstep pairs (an aircraft and its ground: two busy
    processes each) outnumber the cores. Spinning on a shared core takes it from the very
    peer it waits for: on 2 cores with 2 jobs the AirSTAR suite used half the CPU and 0.78 x
    the wall time without it (benchmarks/bench_suite.py). A $HARNESS_LINK_SPIN_S the user
    set is kept."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if transport != "udp" or SPIN_ENV in os.environ or 2 * jobs <= (cores or 1):
        return {}
    return {SPIN_ENV: "0"}


def _start_worker(stop: interrupt.StopRequest, environ: dict[str, str],
                  keep_grounds: bool) -> None:
    global _WORKER_GROUND
    os.environ.update(environ)
    interrupt.watch_parent(stop)
    if keep_grounds:  # stopped as the worker exits (and it exits itself when its stdin closes)
        _WORKER_GROUND = GroundSlot(f"of worker {os.getpid()}")
        multiprocessing.util.Finalize(_WORKER_GROUND, _WORKER_GROUND.close, exitpriority=10)


def run_cards(paths: Sequence[str | Path], results_dir: str | Path, transport: str = "udp",
              jobs: int | None = None,
              telemetry: tuple[GcsUrl, ...] | None = DEFAULT_TELEMETRY,
              progress: bool = False, laws: dict[str, str] | None = None,
              ground: ExternalGround | None = None,
              key_file: Path | None = None,
              live: LiveOptions = BATCH, keep_grounds: bool = True,
              svg: bool = False) -> list[CardResult]:
    """Fly every card under `paths` (files or folders), in parallel processes; card order.

    `laws` (RUN -> law name) replaces or adds controllers of every card (`Card.with_laws`);
    `key_file` signs every card's link with that key (`Card.with_key`; None: as each says);
    `ground` flies every run against a user's ground program: one already running (one card
    at a time, since it serves one session at a time) or one launched by each job slot and
    kept for its next run with the same command line while it keeps running
    (`GroundSlot.launched`). Otherwise over UDP each job slot keeps one `harness ground` for
    all its runs. Without `keep_grounds` either is started per run.

    Every run is published to the ground stations `telemetry` (None: off) with its own
    system id: 1, 2, ... in card order, then controller order (255 runs, then it repeats).
    `progress`: a bar of cards flown on stderr (`harness.core.progress`). `live`: real-time
    pacing, pilot and outside view (`LiveOptions`; with a stick or an outside view the
    cards fly one at a time).
    A stop request (`harness.core.interrupt`, e.g. SIGTERM inside `StopOnSignals`) ends the runs
    in flight at their next frame (recorded, verdict ``interrupted``), flies nothing more
    and raises `interrupt.Interrupted` with the cards flown in full as its `finished`; worker
    processes are stopped and joined first.
    """
    from harness.core.progress import bar

    laws = laws or {}
    one_core()  # each flight on one core; forked workers and ground processes inherit it
    cards = [c.with_laws(laws).with_key(key_file)  # all checked before anything flies
             for c in load_cards(paths, key_file is not None)]
    results_dir = Path(results_dir)
    results_dir.mkdir(parents=True, exist_ok=True)
    serial = ((ground is not None and ground.address is not None) or live.stick is not None
              or live.flightgear is not None or live.display)  # one at a time: one terminal
    jobs = 1 if serial else max(1, min(jobs or os.cpu_count() or 1, len(cards)))
    first_ids = [int(i) for i in np.cumsum([0] + [len(c.controllers) for c in cards[:-1]]) + 1]
    with bar(len(cards), "flying cards", progress, unit="card") as done:
        keep_grounds = keep_grounds and transport == "udp" and (ground is None
                                                                 or bool(ground.argv))
        _preload()
        if jobs == 1:
            results = []
            with GroundSlot("of this suite") as slot:
                for c, i in zip(cards, first_ids, strict=True):
                    try:
                        results.append(_plotted(fly_card(
                            c, results_dir, transport, telemetry, i, ground, live,
                            slot if keep_grounds else None), svg))
                    except interrupt.Interrupted as exc:
                        raise interrupt.Interrupted(str(exc), finished=results) from None
                    done.update()
            return results
        stop = interrupt.StopRequest(multiprocessing.get_context())
        with ProcessPoolExecutor(
                max_workers=jobs, initializer=_start_worker,
                initargs=(stop, worker_environ(jobs, transport), keep_grounds)) as pool:
            futures = [pool.submit(_fly_card_file, str(c.path), str(results_dir), transport,
                                   telemetry, i, laws, ground, key_file, live, svg)
                       for c, i in zip(cards, first_ids, strict=True)]
            pending = set(futures)
            try:
                while pending and interrupt.received() is None:
                    pending = wait(pending, timeout=0.2).not_done
                    done.update(len(futures) - len(pending) - done.n)
            finally:  # on a stop: nothing new starts, the runs in flight stop and are recorded
                if pending:
                    for f in futures:
                        f.cancel()
                    stop.set(interrupt.received())
                    wait(futures)
            signum = interrupt.received()
            if signum is not None:
                ended = [f for f in futures if not f.cancelled()]
                recorded = [str(f.exception()) for f in ended
                            if isinstance(f.exception(), interrupt.Interrupted)]
                raise interrupt.Interrupted(
                    "; ".join(recorded) or f"interrupted by {interrupt.signal_name(signum)}",
                    finished=[f.result() for f in ended if f.exception() is None])
            return [f.result() for f in futures]
