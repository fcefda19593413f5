"""Where a suite's CPU goes: `harness run test_cards/airstar` as one job slot flies it, in this
process, in-process transport, no telemetry (records, .tlog, replay checks and plots
included; the sockets and the ground processes are not), with the time of each part added
up around its public function.

Parts: the imports a suite's runs need; the cards' trims (`prepare_condition`); the
controllers' designs (`controller_design`); a run's set-up (`fly_once` less its frames);
its frames (`closed_loop.fly`); the replay check (`replay_law`); the run's record
(`record.write_run`) and reading it back (`record.read_run`); the card's result
(`card_result`) and plots (`card_plots`); the rest (folders, manifests, metrics). Each part is
CPU seconds of this process (`time.process_time`) and wall seconds: of the first suite (as a
fresh `harness run` flies it: its trims and designs computed, its JSBSim loaded) and the
median of `-n` suites after it (those remembered by content, `harness.flight.design_cache`);
a part inside another is counted once, in the inner one.

Run: python benchmarks/suite_parts.py [-n 3] [--cards test_cards/airstar]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

T_IMPORT = time.perf_counter(), time.process_time()

import jsbsim  # noqa: E402, F401
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot  # noqa: E402, F401
import pyarrow.parquet  # noqa: E402, F401
import scipy.linalg  # noqa: E402, F401
import scipy.optimize  # noqa: E402, F401

import harness.campaigns.suite as suite  # noqa: E402
import harness.flight.runner as runner  # noqa: E402
from harness.core.paths import REPO_ROOT  # noqa: E402
from harness.flight import record  # noqa: E402

IMPORTS = time.perf_counter() - T_IMPORT[0], time.process_time() - T_IMPORT[1]

# (module, attribute, part): the functions timed, where the suite's code looks them up
TIMED = [(suite, "prepare_condition", "trims"), (runner, "controller_design", "designs"),
         (runner, "fly_once", "run set-up"), (runner, "fly", "frames"),
         (runner, "replay_law", "replay check"), (record, "write_run", "record write"),
         (record, "read_run", "record read"), (suite, "card_result", "card result"),
         (suite, "card_plots", "plots")]


class Clock:
    """CPU and wall seconds by part, the inner part's time taken out of the outer one's."""

    def __init__(self) -> None:
        self.cpu: dict[str, float] = defaultdict(float)
        self.wall: dict[str, float] = defaultdict(float)
        self._stack: list[list[float]] = []

    def wrap(self, fn, part: str):
        def timed(*args, **kwargs):
            self._stack.append([0.0, 0.0])  # the inner parts' cpu, wall
            c0, w0 = time.process_time(), time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                cpu, wall = time.process_time() - c0, time.perf_counter() - w0
                inner_cpu, inner_wall = self._stack.pop()
                self.cpu[part] += cpu - inner_cpu
                self.wall[part] += wall - inner_wall
                if self._stack:
                    self._stack[-1][0] += cpu
                    self._stack[-1][1] += wall
        return timed


def one_suite(cards: list[Path]) -> Clock:
    clock = Clock()
    saved = [(mod, name, getattr(mod, name)) for mod, name, _ in TIMED]
    for (mod, name, part), (_, _, fn) in zip(TIMED, saved, strict=True):
        setattr(mod, name, clock.wrap(fn, part))
    try:
        with tempfile.TemporaryDirectory() as tmp:
            c0, w0 = time.process_time(), time.perf_counter()
            suite.run_cards(cards, tmp, transport="in_process", jobs=1, telemetry=None)
            total_cpu, total_wall = time.process_time() - c0, time.perf_counter() - w0
    finally:
        for mod, name, fn in saved:
            setattr(mod, name, fn)
    clock.cpu["the rest"] = total_cpu - sum(clock.cpu.values())
    clock.wall["the rest"] = total_wall - sum(clock.wall.values())
    clock.cpu["the suite"], clock.wall["the suite"] = total_cpu, total_wall
    return clock


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("-n", type=int, default=3, help="suites after the warm-up (3)")
    ap.add_argument("--cards", type=Path, action="append",
                    help="cards (default test_cards/airstar); repeatable")
    args = ap.parse_args()
    if args.n < 1:
        ap.error(f"-n must be at least 1, got {args.n}")
    cards = args.cards or [REPO_ROOT / "test_cards" / "airstar"]
    first = one_suite(cards)  # also the warm-up: the worker's JSBSim, the caches
    clocks = [one_suite(cards) for _ in range(args.n)]
    parts = [part for _, _, part in TIMED] + ["the rest", "the suite"]
    med = statistics.median
    total = med(c.cpu["the suite"] for c in clocks)
    print(f"{', '.join(map(str, cards))}: one job, in-process, median of {args.n} "
          f"(python {sys.version.split()[0]})")
    print(f"  {'part':<16} {'first: CPU s':>12} {'wall s':>7} {'later: CPU s':>12} "
          f"{'wall s':>7} {'of CPU':>7}")
    print(f"  {'imports':<16} {IMPORTS[1]:12.3f} {IMPORTS[0]:7.3f}   (once, before the first)")
    for part in parts:
        cpu, wall = med(c.cpu[part] for c in clocks), med(c.wall[part] for c in clocks)
        print(f"  {part:<16} {first.cpu[part]:12.3f} {first.wall[part]:7.3f} {cpu:12.3f} "
              f"{wall:7.3f} {cpu / total:7.1%}")


if __name__ == "__main__":
    main()
