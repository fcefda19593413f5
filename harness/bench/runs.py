"""The legs of `harness bench` that fly whole commands' worth of runs:

- ``suite``: `harness run CARDS` (default test_cards/airstar) as a user runs it, a subprocess
  timed whole, against the ideal measured in this process just before each sample: the
  suite's frames at raw JSBSim's rate on this machine's cores (``ideal / wall``; 1 would be
  a suite that only steps JSBSim, on every core);
- ``campaign``: `harness campaign short_doublet.yaml --monte-carlo RUNS/2 --workers 1`'s
  runs (two controllers a draw), each sample in a fresh process (`campaign_sample`), flown as
  that command flies them (one after the other in its thread, no Dask) and, in alternate
  samples, on a 1-worker embedded Dask cluster (its route with --dashboard or a --scheduler;
  each of those samples pays the import of Dask as the command does, its dashboard's bokeh
  printed apart), against the
  bare in-process loop of the card's laws measured in that same process just before and
  just after the campaign (the mean of the two rates):

      efficiency = frames flown / bare loop frames/s / wall time from the campaign's start
                   (on Dask: the import of distributed and the cluster's start included) to
                   the last result stored
      per run after the first = the same from the first result stored to the last;

- ``realtime``: the pacing at R = 1 of a card flown in-process, its p99 lateness against the
  pacer alone (the same sleeps, no flight).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from harness.aircraft.sim import FRAME_DT
from harness.bench.frames import SHORT_DOUBLET, Bench
from harness.bench.sample import Leg, machine, ratio_text
from harness.core.errors import HarnessError
from harness.core.paths import REPO_ROOT

AIRSTAR = REPO_ROOT / "test_cards" / "airstar"


def frames_recorded(results: Path) -> int:
    """Frames of every run recorded under the result folder `results`."""
    import pyarrow.parquet as pq

    return sum(pq.ParquetFile(f).metadata.num_rows
               for f in results.glob("*/*/time_history.parquet"))


def _suite_wall(cards: tuple[Path, ...], extra_args: tuple[str, ...]) -> tuple[float, int]:
    """`harness run CARDS` in a subprocess: (wall s, frames recorded)."""
    with tempfile.TemporaryDirectory(prefix="harness-bench-suite-") as tmp:
        cmd = [sys.executable, "-m", "harness", "run", *map(str, cards), "--results",
               str(Path(tmp) / "results"), "--no-telemetry", *extra_args]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO_ROOT)
        wall = time.perf_counter() - t0
        if done.returncode not in (0, 1):  # 1: a criterion failed, the runs are flown
            raise HarnessError(f"bench suite: harness run exited {done.returncode}: "
                               f"{(done.stderr.strip().splitlines() or [''])[-1]}")
        return wall, frames_recorded(Path(tmp) / "results")


def suite_leg(bench: Bench, n: int, cards: tuple[Path, ...] = (AIRSTAR,)) -> Leg:
    """`harness run CARDS` (kept grounds), each sample against the ideal just measured, and
    the same suite with --ground-per-run (a ground started per run, as before issue 34)
    flown beside it, after it in even samples and before it in odd ones (a machine whose
    load drifts favours neither)."""
    cores = machine()["cores"]
    leg = Leg("suite", "s wall", f"ideal: its frames at raw JSBSim's rate on {cores} cores",
              "ideal / wall", goal="wall <= 5 s for test_cards/airstar on an idle 2-core machine")
    per_run = []
    frames = 0
    for i in range(n):
        if i % 2:
            per_run.append(_suite_wall(cards, ("--ground-per-run",))[0])
        raw = bench.raw_fps()
        wall, frames = _suite_wall(cards, ())
        ideal = frames / raw / cores
        leg.add(wall, ideal, ideal / wall)
        if not i % 2:
            per_run.append(_suite_wall(cards, ("--ground-per-run",))[0])
    leg.extra["with --ground-per-run (s wall, median [min, max])"] = (
        f"{np.median(per_run):.2f} [{min(per_run):.2f}, {max(per_run):.2f}]; kept / per-run "
        f"{np.median([k / f for k, f in zip(leg.values, per_run, strict=True)]):.3f}")
    leg.extra["suite"] = f"{' '.join(map(str, cards))}: {frames} frames"
    return leg


def campaign_sample(runs: int, card_path: Path = SHORT_DOUBLET, dask: bool = False) -> dict:
    """One campaign of `runs` runs (draws x the card's controllers) in this process, in its
    thread as `harness campaign --workers 1` flies it, or with `dask` on a new 1-worker
    embedded cluster, beside the bare in-process loop of each of the card's laws on its
    design: the figures `campaign_leg` prints. Meant for a fresh process (the imports of Dask
    are part of the cluster's start)."""
    from harness.cards.loading import load_card
    from harness.core.threads import one_core
    from harness.flight import design_cache
    from harness.flight.condition import controller_design, prepare_condition
    from harness.ground.process import hosted_law

    one_core()
    card = load_card(card_path)
    draws = max(1, runs // len(card.controllers))
    cond = prepare_condition(card)
    bench = Bench.make(card.duration_s)
    raw = bench.raw_fps(4 * bench.frames)
    loops = {}
    for spec in card.controllers:  # the bare loop of each law on the card's design
        design = controller_design(cond, spec)
        loops[spec.name] = (Bench(cond.trim, bench.design_path, spec.law, 4 * bench.frames,
                                  bench.sim), hosted_law(spec.law, design, {}))

    def bare_fps() -> dict[str, float]:
        return {name: loop.loop_fps(_in_process(), law) for name, (loop, law) in loops.items()}

    before = bare_fps()
    from harness.campaigns.campaign import run_campaign
    from harness.campaigns.cluster import close_client, make_client

    design_cache.clear()  # as `harness campaign` does: the condition just before the cluster
    cond = prepare_condition(card)
    landed: list[tuple[float, float, str]] = []  # (time, frames, controller) per result
    client = None
    with tempfile.TemporaryDirectory(prefix="harness-bench-campaign-") as tmp:
        t0 = time.perf_counter()
        if dask:
            import distributed  # noqa: F401  (make_client imports it: timed apart)
        t_import = time.perf_counter()
        if dask:
            client = make_client(1, dashboard=False)  # --workers 1 --scheduler's route
            client.wait_for_workers(1)
        t_started = time.perf_counter()
        try:
            out = run_campaign(card, cond, card.dispersions, 2026, draws, Path(tmp), client,
                               progress=False, on_result=lambda row: landed.append(
                                   (time.perf_counter(), row["flown_s"] / FRAME_DT + 1,
                                    row["controller"])))
        finally:
            t_end = time.perf_counter()
            if client is not None:
                close_client(client)
        t_closed = time.perf_counter()
    if dask:
        import distributed.dashboard.scheduler  # noqa: F401  (bokeh: what --dashboard adds)
    dashboard_s = time.perf_counter() - t_closed
    if out.errors or not landed:
        raise HarnessError(f"bench campaign: {len(out.errors)} runs failed: "
                           f"{next(iter(out.errors.values()), 'none flown')}")
    # the bare loop again after the campaign: a VM's speed drifts by up to 1.6x within a
    # minute, so the baseline is the mean rate of the two, and their ratio is printed
    after = bare_fps()
    bare = {name: 0.5 * (before[name] + after[name]) for name in before}
    bare_s = [frames / bare[ctrl] for _, frames, ctrl in landed]
    first = landed[0][0]
    return {"runs": len(landed), "frames": int(round(sum(f for _, f, _ in landed))),
            "wall_s": t_end - t0, "bare_s": float(sum(bare_s)),
            "efficiency": float(sum(bare_s)) / (landed[-1][0] - t0),
            "per_run_after_first": (float(sum(bare_s[1:])) / (landed[-1][0] - first)
                                    if len(landed) > 1 else float("nan")),
            "dask": dask,
            "start_s": {"import_distributed": t_import - t0,
                        "cluster": t_started - t_import,
                        "to_first_result": first - t0},
            "dashboard_import_s": dashboard_s,
            "shutdown_s": t_closed - t_end,
            "bare_fps": bare, "bare_drift": min(after[n] / before[n] for n in before),
            "raw_fps": raw}


def _in_process():
    from harness.flight.control_link import LinkOptions

    return LinkOptions(telemetry=None)


def campaign_leg(n: int, runs: int = 200, card_path: Path = SHORT_DOUBLET) -> Leg:
    """`n` samples of each route of a 1-worker campaign (`campaign_sample`), alternating: the
    leg's figures are the command's own route (in its thread); the Dask route's are extras."""
    leg = Leg("campaign", "s wall (campaign start to last result)",
              "the bare in-process loop's time for the same frames", "efficiency",
              baseline_unit="s", goal=">= 0.7 with the start, >= 0.8 per run after the first")
    samples: dict[bool, list[dict]] = {False: [], True: []}
    for _ in range(n):
        for dask in (False, True):
            cmd = [sys.executable, "-m", "harness.bench.runs", "campaign", str(runs),
                   str(card_path), *(["--dask"] if dask else [])]
            done = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO_ROOT)
            if done.returncode != 0:
                raise HarnessError(f"bench campaign sample exited {done.returncode}: "
                                   f"{(done.stderr.strip().splitlines() or [''])[-1]}")
            samples[dask].append(json.loads(done.stdout.strip().splitlines()[-1]))
    for s in samples[False]:
        leg.add(s["wall_s"], s["bare_s"], s["efficiency"])
    here, on_dask = samples[False], samples[True]
    leg.extra["per run after the first (median [min, max])"] = ratio_text(
        [s["per_run_after_first"] for s in here])
    drift = [s["bare_drift"] for s in here + on_dask]
    leg.extra["the bare loop after the campaign / before (min over laws; the baseline is "
              "their mean)"] = ratio_text(drift)
    leg.extra["on a 1-worker Dask cluster (--dashboard or --scheduler's route), efficiency"] = (
        f"{ratio_text([s['efficiency'] for s in on_dask])}; per run after the first "
        f"{ratio_text([s['per_run_after_first'] for s in on_dask])}")
    start = {k: float(np.median([s["start_s"][k] for s in on_dask]))
             for k in on_dask[0]["start_s"]}
    leg.extra["its start (median s)"] = ", ".join(f"{k} {v:.2f}" for k, v in start.items())
    with_dashboard = [s["bare_s"] / (s["bare_s"] / s["efficiency"] + s["dashboard_import_s"])
                      for s in on_dask]
    leg.extra["with --dashboard: bokeh's import added"] = (
        f"{ratio_text(with_dashboard)}, import "
        f"{np.median([s['dashboard_import_s'] for s in on_dask]):.2f} s")
    leg.extra["campaign"] = (f"{card_path.name}, {here[0]['runs']} runs "
                             f"({here[0]['frames']} frames), 1 worker; Dask's shutdown "
                             f"{np.median([s['shutdown_s'] for s in on_dask]):.2f} s apart")
    return leg


REALTIME_CARD = """
id: bench-realtime
title: "Real-time pacing bench: pitch and roll doublets at the AirSTAR condition"
objective: "Fly at R = 1 for the pacing percentiles."
condition: {{alt_ft: 800, alpha_deg: 3.0}}
controllers:
  - {{name: adaptive, law: dfmrac_alr}}
duration_s: {seconds}
inputs:
  q:
    - {{kind: doublet, start_s: {start}, width_s: {start}, amplitude_deg_s: 5.0}}
environment: {{seed: 1}}
"""


def realtime_leg(n: int, seconds: float) -> Leg:
    """p99 lateness (ms) of a card's frames at R = 1, in-process, against the pacer alone."""
    from harness.cards.loading import parse_card
    from harness.flight.condition import controller_design, prepare_condition
    from harness.flight.pacing import Pacer
    from harness.flight.runner import LiveOptions, fly_once

    card = parse_card(REALTIME_CARD.format(seconds=seconds, start=seconds / 4),
                      "bench-realtime.yaml")
    cond = prepare_condition(card)
    spec = card.controllers[0]
    design = controller_design(cond, spec)
    frames = int(round(seconds / FRAME_DT))
    leg = Leg("realtime", "ms p99 lateness", "the pacer alone (the same sleeps, no flight)",
              "card p99 / pacer p99", goal="p99 < 2 ms (issue 23)")
    overruns = []
    for _ in range(n):
        pacer = Pacer(FRAME_DT, 1.0)
        for k in range(frames):
            pacer.wait(k)
        alone = pacer.stats()["lateness_ms"]["p99"]
        _, flight = fly_once(card, cond, spec, design, "in_process",
                             live=LiveOptions(rate=1.0))
        if not flight.completed:
            raise HarnessError(f"bench realtime card did not complete: {flight.verdict}")
        p99 = flight.pacing["lateness_ms"]["p99"]
        overruns.append(flight.pacing["overruns"])
        leg.add(p99, alone, p99 / alone if alone > 0 else float("inf"))
    leg.extra["overruns (frames > 1 period late, median)"] = f"{np.median(overruns):g}"
    leg.extra["card"] = f"{seconds:g} s at R = 1, {frames} frames, in-process"
    return leg


if __name__ == "__main__":  # one campaign sample, in a fresh process: RUNS [CARD] [--dask]
    _, which, runs, *rest = sys.argv
    on_dask = "--dask" in rest
    card = [a for a in rest if a != "--dask"]
    if which != "campaign" or len(card) > 1:
        raise SystemExit("usage: python -m harness.bench.runs campaign RUNS [CARD] [--dask]")
    print(json.dumps(campaign_sample(int(runs), Path(card[0]) if card else SHORT_DOUBLET,
                                     on_dask)))
