"""Benchmark: how fast a card flies against the bare closed loop, how much of a campaign's
wall time goes into flying, and the 1 -> 2 worker speed-up, in one run; optionally `harness
run test_cards/airstar` before and after a change.

    PYTHONPATH=$PWD python benchmarks/bench_campaign.py [--runs 20] [--workers 1,2]
        [--controller baseline] [--bare-seconds 60] [--without-model] [--worker-profiler]
        [--serial] [--paired N]
        [--airstar-baseline REV]

The card is test_cards/examples/short_doublet.yaml (4 s = 800 frames, its own dispersions),
flown with one controller so every task is one 4 s flight. First, in this process, best of
--repeat each, interleaved:

- the bare closed loop of `harness bench` (`harness.bench.link`: JSBSim and the law
  in-process through the codec, rate doublets, no card) with the card's law and design,
  --bare-seconds long (60 s, `harness bench`'s default), frames per second;
- the reference: the card flown in-process (`harness.flight.runner.fly_once`: the aircraft
  set-up with its compiled plan, and the closed loop through the codec), frames per second,
  each sample as many flights back to back as make the bare loop's frames (15 at 60 s), so
  that both samples are exposed alike to the VM's changes of speed.

Both fly as a campaign worker does, with the native thread pools at one thread
(`harness.core.threads.one_core`; `--threads` leaves them as they start).

    flight ratio = reference frames/s / bare closed loop frames/s     (goal >= 0.8)

(best of each; also printed: the median and range of the ratio sample by sample, each card
sample against the bare sample just before it, which the VM's drifts in speed move less).

Then per worker count, a fresh campaign folder and a fresh LocalCluster:

    efficiency = frames flown / bare closed loop frames per second / campaign wall time
                                                                      (goal >= 0.7 on 1)

with the wall time from the cluster start to the last result stored (the cluster's shutdown
is printed apart); the same ratio against the reference is printed too (1.0 would be a
campaign that only flies the card, n.00 on n workers). A second line splits the cluster
start (importing distributed, importing its dashboard's bokeh, starting the cluster) and
gives the worker time per run against the card's in-process flight, and the efficiency with
the start left out (the 1-worker leg's thread flies the JSBSim instance that the condition's
trim hands it, as in `harness campaign`). The CPU efficiency is that ratio in CPU seconds
(the reference's, and the campaign processes' from the first submission), which other users
of a shared machine do not move; "cores busy" is the campaign's CPU time over its time. The
speed-up is the ratio of the 1- and 2-worker campaign times (cluster start excluded). The
machine may be shared: the load average is printed, and first how steady its speed is
(`machine_steadiness`: the fastest and the median time of one fixed chunk of Python work
over 2 s; on this VM they differ by up to 1.85x, so a best-of reference sample runs at the
machine's fast moments while a campaign of many seconds runs at its typical speed). For a
figure that the machine's speed does not move, count the instructions of the two flights and
of the campaign: `benchmarks/flight_instructions.py`.

`--serial` first flies the campaign's runs one after the other in this process, without Dask
(`serial_leg`: `fly_run` and the campaign's store): its efficiency is what no scheduler can
exceed with this card flight. Each campaign leg then also prints its bound: the serial runs'
time plus that leg's cluster start, and nothing else.

`--paired N` flies N campaign runs without Dask, each right after a bare-loop flight of its
frames (`paired_runs`), and prints the ratio pair by pair: the efficiency against a reference
measured at the runs' own moment of the machine's speed, beside the fastest bare flight over
the median run (what a best-of reference gives).

`--worker-profiler` flies the 1-worker campaign once more with Dask's worker profiler on
(`make_client(worker_profiler=True)`) and prints both campaign times.

`--without-model` also prints the flight ratio of the card calm, and calm with no sensor
noise or bias, no faults and no loop latencies (`without_model`): what is left there is what
a card flight costs besides its model (set-up, recording, limit checks, ring buffers).

`--airstar-baseline REV` also times `harness run test_cards/airstar` (the six AirSTAR cards
over UDP, one process per core) on the commit REV (exported with `git archive` to a scratch
folder, with this tree's built C codec when its source is unchanged) and on this tree, one
after the other, and prints both wall times, their ratio and the largest change of any
metric between the two result sets.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from harness.aircraft.sim import T2Sim
from harness.campaigns.campaign import run_campaign
from harness.campaigns.cluster import close_client, make_client
from harness.cards.loading import load_card
from harness.core.paths import REPO_ROOT
from harness.core.threads import one_core
from harness.flight import design_cache
from harness.flight.condition import controller_design, prepare_condition
from harness.flight.runner import fly_once

CARD = REPO_ROOT / "test_cards" / "examples" / "short_doublet.yaml"
WIRE_C = "harness/link/_wire.c"


def frames_flown(rows) -> int:
    """Frames a campaign's result rows flew (each run: its flown seconds at 200 Hz plus the
    first frame)."""
    return int(round(rows["flown_s"].sum() / 0.005)) + len(rows)


def _card_flight(card, cond, spec, design):
    """One in-process flight of the card: (frames, wall s, CPU s)."""
    t0, c0 = time.perf_counter(), time.process_time()
    _, flight = fly_once(card, cond, spec, design, "in_process")
    return len(flight.t), time.perf_counter() - t0, time.process_time() - c0


def _bare_flight(cond, law: str, design, frames: int):
    """One flight of `harness bench`'s bare closed loop (in-process leg) with `law` on
    `design`: (frames, wall s, CPU s). Setup (sim, hosted law) not timed, as there."""
    from harness.aircraft.sim import FRAME_DT, T2Sim
    from harness.bench.link import rate_doublets
    from harness.flight.closed_loop import LinkOptions, fly
    from harness.ground.process import hosted_law

    tp = cond.trim
    plant = T2Sim()
    y0 = plant.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    hosted = hosted_law(law, design, {})
    t0, c0 = time.perf_counter(), time.process_time()
    result = fly(plant, y0, frames, FRAME_DT, law, None, pilot=rate_doublets,
                 throttle=tp.throttle, initial_surfaces=tp.surfaces_rad,
                 link=LinkOptions(telemetry=None), hosted=hosted)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if not result.completed:
        raise SystemExit(f"bare closed loop did not complete: {result.verdict}")
    return frames, wall, cpu


def _card_flights(card, cond, spec, design, n: int):
    """`n` in-process flights of the card back to back: (frames, wall s, CPU s) of all."""
    totals = [0, 0.0, 0.0]
    for _ in range(n):
        for i, v in enumerate(_card_flight(card, cond, spec, design)):
            totals[i] += v
    return tuple(totals)


def reference_fps(card, cond, repeat: int, bare_seconds: float) -> dict:
    """Frames per second (wall and CPU of this process) of the card flown in-process and of
    the bare closed loop with its law, each the best of `repeat` samples (interleaved; one
    warm-up sample of each first). A card sample is as many flights back to back as fly
    the bare sample's frames: when the machine's speed varies within a sample's length, the
    best of short samples is faster than the best of long ones (one-flight card samples
    printed 0.98 in a run where these print 0.60-0.89, README)."""
    spec = card.controllers[0]
    design = controller_design(cond, spec)
    bare_frames = int(round(bare_seconds / 0.005))
    flights = max(1, round(bare_frames / int(round(card.duration_s / 0.005))))
    best = {"card": (0.0, 0.0), "bare": (0.0, 0.0)}
    pairs = []  # card / bare frames per CPU second of the samples taken one after the other
    for i in range(repeat + 1):  # the first flights warm the caches up
        rates = {}
        for key, run in (("bare", lambda: _bare_flight(cond, spec.law, design, bare_frames)),
                         ("card", lambda: _card_flights(card, cond, spec, design, flights))):
            frames, wall, cpu = run()
            rates[key] = frames / cpu
            if i:
                best[key] = (max(best[key][0], frames / wall), max(best[key][1], frames / cpu))
        if i:
            pairs.append(rates["card"] / rates["bare"])
    return {"card_fps": best["card"][0], "card_cpu_fps": best["card"][1],
            "bare_fps": best["bare"][0], "bare_cpu_fps": best["bare"][1],
            "paired": sorted(pairs), "bare_frames": bare_frames, "card_flights": flights,
            "law": spec.law}


def machine_steadiness(seconds: float = 2.0) -> tuple[float, float]:
    """(fastest, median) time in ms of one fixed chunk of pure-Python work repeated for
    `seconds`: on a steady machine the two are close; where they are not, a best-of sample
    measures the machine's fast moments and a campaign its typical speed."""
    def chunk() -> int:
        total = 0
        for i in range(20_000):
            total += i * i
        return total

    times = []
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        t0 = time.perf_counter()
        chunk()
        times.append(time.perf_counter() - t0)
    return 1e3 * min(times), 1e3 * statistics.median(times)


def without_model(card) -> dict[str, object]:
    """The card with its model features switched off in two steps, for `--without-model`:
    calm (no turbulence), then also no sensor noise or bias, no faults and none of AirSTAR's
    loop latencies (sensor path, uplink). What is left is the card flight's own plumbing."""
    env = card.environment
    calm = env.model_copy(update={"turbulence": env.turbulence.model_copy(
        update={"intensity": "none", "sigma_ft_s": None})})
    quiet = calm.model_copy(update={"sensors": env.sensors.model_copy(
        update={"noise_scale": 0.0, "bias_scale": 0.0})})
    no_latencies = card.latencies.model_copy(update={"sensor_path": False, "uplink": False})
    return {"calm": card.model_copy(update={"environment": calm}),
            "calm, no noise, bias, faults or loop latencies": card.model_copy(
                update={"environment": quiet, "faults": [], "latencies": no_latencies})}


def campaign_leg(card, seed: int, runs: int, workers: int, folder: Path,
                 ref_fps: float, ref_cpu_fps: float, bare_fps: float,
                 bare_cpu_fps: float, worker_profiler: bool = False) -> dict:
    """One campaign on a new cluster of `workers`: times, CPU and efficiencies.

    As `harness campaign` does, the card's condition is prepared (trimmed, with the design
    cache emptied first) just before the cluster starts, so its JSBSim instance goes to the
    1-worker leg's thread (`harness.aircraft.sim.hand_over`); the clock starts after that.
    CPU is what the campaign's processes used (client, scheduler and workers), so the CPU
    efficiency does not depend on how much of the machine other users took."""
    design_cache.clear()
    cond = prepare_condition(card)
    t0 = time.perf_counter()
    import distributed  # noqa: F401  (imported by make_client; timed apart here)
    import_s = time.perf_counter() - t0
    import distributed.dashboard.scheduler  # noqa: F401  (the dashboard's bokeh)
    dashboard_import_s = time.perf_counter() - t0 - import_s
    client = make_client(workers, worker_profiler=worker_profiler, dashboard=True)
    client.wait_for_workers(workers)
    start_s = time.perf_counter() - t0
    try:
        in_here = os.getpid() in client.run(os.getpid).values()  # a thread worker

        def cpu_now() -> float:
            return (sum(client.run(time.process_time).values())
                    + (0.0 if in_here else time.process_time()))

        cpu0 = cpu_now()
        t1 = time.perf_counter()
        from distributed import get_task_stream  # imported (and timed) above

        with get_task_stream(client) as stream:  # each run's compute time, as Dask saw it
            out = run_campaign(card, cond, card.dispersions, seed, runs, folder, client,
                               progress=False)
        fly_s = time.perf_counter() - t1
        wall_s = time.perf_counter() - t0
        cpu = cpu_now() - cpu0
    finally:
        t2 = time.perf_counter()
        close_client(client)
        close_s = time.perf_counter() - t2
    frames = frames_flown(out.rows)
    task_s = sorted(ss["stop"] - ss["start"] for task in stream.data
                    for ss in task["startstops"] if ss["action"] == "compute")
    return {"workers": workers, "flown": out.flown, "errors": len(out.errors),
            "import_s": import_s, "dashboard_import_s": dashboard_import_s,
            "per_run_s": fly_s * workers / max(len(out.rows), 1),
            "task_fastest_s": task_s[0], "task_median_s": task_s[len(task_s) // 2],
            "efficiency_after_start": frames / bare_fps / fly_s,
            "failed": int((out.rows["verdict"] != "completed").sum()), "frames": frames,
            "start_s": start_s, "fly_s": fly_s, "wall_s": wall_s, "close_s": close_s,
            "cpu_s": cpu, "fps": frames / wall_s,
            "efficiency": frames / bare_fps / wall_s,
            "cpu_efficiency": frames / bare_cpu_fps / cpu,
            "efficiency_vs_card": frames / ref_fps / wall_s,
            "cpu_efficiency_vs_card": frames / ref_cpu_fps / cpu,
            "load": os.getloadavg()[0]}


def paired_runs(card, cond, seed: int, runs: int) -> dict:
    """`runs` campaign tasks (`fly_run`, without Dask), each just after one bare-loop flight
    of the same frames: per pair, the bare flight's time over the run's. Both of a pair meet
    the same moment of the machine's speed, so their ratio is what a campaign's efficiency
    would be against a reference measured at the campaign's own speed; `best_vs_median`
    (the fastest bare flight over the median run) is what a best-of reference gives."""
    from harness.campaigns.campaign import fly_run, plan

    spec = card.controllers[0]
    design = controller_design(cond, spec)
    tasks = plan(card, card.dispersions, seed, runs + 1)
    frames = int(round(card.duration_s / 0.005))
    fly_run(card, cond, card.dispersions, tasks[0])  # warm-up
    bare, flown = [], []
    for task in tasks[1:]:
        bare.append(_bare_flight(cond, spec.law, design, frames)[1])
        t0 = time.perf_counter()
        fly_run(card, cond, card.dispersions, task)
        flown.append(time.perf_counter() - t0)
    pairs = sorted(b / f for b, f in zip(bare, flown, strict=True))
    return {"median": statistics.median(pairs), "low": pairs[0], "high": pairs[-1],
            "total": sum(bare) / sum(flown),
            "best_vs_median": min(bare) / statistics.median(flown)}


def serial_leg(card, cond, seed: int, runs: int, folder: Path, bare_fps: float) -> dict:
    """The campaign's runs flown one after the other in this thread, without Dask: `fly_run`
    and the campaign's store, as the worker and the client use them (this thread's JSBSim is
    loaded already). No scheduler makes a 1-worker campaign of this card cheaper, so its
    efficiency bounds every campaign leg's, before any cluster start."""
    from harness.campaigns.campaign import CampaignStore, fly_run, identity, plan

    t0 = time.perf_counter()
    store = CampaignStore(folder, identity(card, card.dispersions, seed, "in_process"))
    tasks = plan(card, card.dispersions, seed, runs)
    for task in tasks:
        store.write(fly_run(card, cond, card.dispersions, task))
    rows = store.rows([t.key for t in tasks])
    wall_s = time.perf_counter() - t0
    frames = frames_flown(rows)
    return {"wall_s": wall_s, "frames": frames, "efficiency": frames / bare_fps / wall_s}


def _export(rev: str, dest: Path) -> Path:
    """The tree of commit `rev` in `dest`, with this tree's C codec if its source matches."""
    dest.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(REPO_ROOT), "archive", rev],
                             check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    same = subprocess.run(["git", "-C", str(REPO_ROOT), "diff", "--quiet", rev, "--", WIRE_C])
    built = sorted((REPO_ROOT / "harness" / "link").glob("_wire*.so"))
    if same.returncode == 0 and built:
        shutil.copy2(built[0], dest / "harness" / "link" / built[0].name)
    else:
        print(f"  {rev}: C codec source differs or is not built; it runs the Python codec")
    return dest


def airstar_wall(tree: Path, results: Path) -> float:
    """Wall time (s) of `harness run test_cards/airstar` on the code in `tree` (its exit
    code is 1 when a card's pass criterion fails: on trees before the cards marked their
    unreproduced findings xfail, some of the seed's did)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "harness.cli", "run", "test_cards/airstar",
                           "--results", str(results)], cwd=tree, env=env,
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if done.returncode not in (0, 1) or not (results / "results.json").is_file():
        raise SystemExit(f"harness run failed in {tree}: {done.stderr.strip()[-500:]}")
    return wall


def _numbers(doc, path: str = ""):
    """(path, value) of every number in a JSON document."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _numbers(v, f"{path}/{k}")
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _numbers(v, f"{path}/{i}")
    elif isinstance(doc, (int, float)) and not isinstance(doc, bool):
        yield path, float(doc)


def largest_metric_change(a: Path, b: Path) -> tuple[float, str, int]:
    """max |a - b| over the metrics of two results.json, where, and how many differ."""
    na = dict(_numbers(json.loads((a / "results.json").read_text())))
    nb = dict(_numbers(json.loads((b / "results.json").read_text())))
    if na.keys() != nb.keys():
        return math.inf, "the result sets have different metrics", -1
    diffs = {k: abs(na[k] - nb[k]) for k in na if not (math.isnan(na[k]) and math.isnan(nb[k]))}
    worst = max(diffs, key=diffs.get)
    return diffs[worst], worst, sum(1 for d in diffs.values() if d > 0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--controller", default="baseline")
    ap.add_argument("--workers", default="1,2",
                    help="comma-separated worker counts ('' for no campaign)")
    ap.add_argument("--repeat", type=int, default=5, help="reference flights (best of)")
    ap.add_argument("--bare-seconds", type=float, default=60.0,
                    help="length of the bare closed loop flight (s; harness bench: 60)")
    ap.add_argument("--airstar-baseline", default=None, metavar="REV",
                    help="also time harness run test_cards/airstar on REV and on this tree")
    ap.add_argument("--without-model", action="store_true",
                    help="also the flight ratio of the card with its model features off "
                         "(`without_model`): how much of the gap is the card's plumbing")
    ap.add_argument("--worker-profiler", action="store_true",
                    help="also fly the 1-worker campaign with Dask's worker profiler on")
    ap.add_argument("--serial", action="store_true",
                    help="also fly the campaign's runs one after the other in this process, "
                         "without Dask (`serial_leg`): the efficiency no scheduler exceeds")
    ap.add_argument("--paired", type=int, default=0, metavar="N",
                    help="also fly N campaign runs without Dask, each right after a bare-loop "
                         "flight of its frames (`paired_runs`)")
    ap.add_argument("--threads", action="store_true",
                    help="leave the native thread pools as they start (one thread per core) "
                         "for the in-process flights; the campaign limits them anyway")
    args = ap.parse_args()
    if not args.threads:  # fly the references as a campaign worker flies: one core
        one_core()
    card = load_card(CARD)
    card = card.model_copy(update={"controllers": [c for c in card.controllers
                                                   if c.name == args.controller]})
    cond = prepare_condition(card)
    print(f"card {card.id} ({card.duration_s:g} s), controller {args.controller}, "
          f"{args.runs} runs, seed {args.seed}, {os.cpu_count()} cores, "
          f"1-min load before {os.getloadavg()[0]:.2f}")
    fastest, median = machine_steadiness()
    print(f"this machine: a fixed chunk of Python work takes {fastest:.2f} ms at fastest, "
          f"{median:.2f} ms median over 2 s ({median / fastest:.2f}x)")
    ref = reference_fps(card, cond, args.repeat, args.bare_seconds)
    bare, bare_cpu = ref["bare_fps"], ref["bare_cpu_fps"]
    print(f"bare closed loop (harness bench, law {ref['law']}, {ref['bare_frames']} frames): "
          f"{bare:.0f} frames/s ({bare_cpu:.0f} frames per CPU second), best of {args.repeat}")
    print(f"in-process card flight (fly_once): {ref['card_fps']:.0f} frames/s "
          f"({800 / ref['card_fps']:.3f} s per 800-frame run; {ref['card_cpu_fps']:.0f} frames "
          f"per CPU second), best of {args.repeat} samples of {ref['card_flights']} flights")
    paired = ref["paired"]
    print(f"flight ratio card / bare loop: {ref['card_fps'] / bare:.2f} "
          f"(CPU: {ref['card_cpu_fps'] / bare_cpu:.2f}); goal >= 0.8; sample by sample (CPU, "
          f"each card sample against the bare one before it): median "
          f"{statistics.median(paired):.2f}, {paired[0]:.2f}-{paired[-1]:.2f}")
    if args.without_model:
        for name, variant in without_model(card).items():
            r = reference_fps(variant, prepare_condition(variant), args.repeat,
                              args.bare_seconds)
            print(f"  the card {name}: {r['card_fps']:.0f} / {r['bare_fps']:.0f} frames/s = "
                  f"{r['card_fps'] / r['bare_fps']:.2f}")
    legs: dict[int, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        serial = None
        if args.serial:
            leg = serial = serial_leg(card, cond, args.seed, args.runs, Path(tmp) / "serial", bare)
            print(f"no Dask, the runs one after the other in this process: {leg['frames']} "
                  f"frames in {leg['wall_s']:.2f} s ({1e3 * leg['wall_s'] / args.runs:.0f} ms "
                  f"a run); efficiency {leg['efficiency']:.2f}, the bound of every campaign "
                  f"leg before its cluster start")
        if args.paired:
            p = paired_runs(card, cond, args.seed, args.paired)
            print(f"{args.paired} runs without Dask, each after a bare flight of its frames: "
                  f"bare / run median {p['median']:.2f} ({p['low']:.2f}-{p['high']:.2f}), "
                  f"totals {p['total']:.2f}; the fastest bare flight over the median run "
                  f"{p['best_vs_median']:.2f}")
        for n in (int(w) for w in args.workers.split(",") if w):
            leg = legs[n] = campaign_leg(card, args.seed, args.runs, n,
                                         Path(tmp) / f"w{n}", ref["card_fps"],
                                         ref["card_cpu_fps"], bare, bare_cpu)
            print(f"{n} worker(s): {leg['flown']} runs, {leg['frames']} frames; wall "
                  f"{leg['wall_s']:.1f} s = cluster start {leg['start_s']:.1f} s + campaign "
                  f"{leg['fly_s']:.1f} s (+ shutdown {leg['close_s']:.1f} s); "
                  f"{leg['fps']:.0f} frames/s; efficiency {leg['efficiency']:.2f} of the bare "
                  f"loop (goal >= 0.7 on 1; ideal {n}.00), {leg['efficiency_vs_card']:.2f} of "
                  f"the card flight; CPU {leg['cpu_s']:.1f} s = "
                  f"{leg['cpu_s'] / leg['fly_s']:.2f} cores busy, CPU efficiency "
                  f"{leg['cpu_efficiency']:.2f} ({leg['cpu_efficiency_vs_card']:.2f} of the "
                  f"card's); 1-min load after {leg['load']:.2f}; {leg['failed']} not "
                  f"completed, {leg['errors']} errors")
            print(f"  cluster start: importing distributed {leg['import_s']:.2f} s, its "
                  f"dashboard's bokeh {leg['dashboard_import_s']:.2f} s (0 once imported), "
                  f"the cluster {leg['start_s'] - leg['import_s'] - leg['dashboard_import_s']:.2f}"
                  f" s; per run {1e3 * leg['per_run_s']:.0f} ms of worker time (a run's "
                  f"compute: fastest {1e3 * leg['task_fastest_s']:.0f} ms, median "
                  f"{1e3 * leg['task_median_s']:.0f} ms) against "
                  f"{1e3 * 800 / ref['card_fps']:.0f} ms for the card's in-process flight; "
                  f"efficiency with the cluster start excluded "
                  f"{leg['efficiency_after_start']:.2f}")
            if serial is not None:
                bound = leg["frames"] / bare / (leg["start_s"] + serial["wall_s"] / n)
                print(f"  its bound (this cluster start + the serial runs' time / {n}, no other "
                      f"cost): efficiency {bound:.2f}")
    if args.worker_profiler and 1 in legs:
        with tempfile.TemporaryDirectory() as tmp:
            on = campaign_leg(card, args.seed, args.runs, 1, Path(tmp) / "p",
                              ref["card_fps"], ref["card_cpu_fps"], bare, bare_cpu,
                              worker_profiler=True)
        print(f"1 worker with Dask's worker profiler on: campaign {on['fly_s']:.2f} s against "
              f"{legs[1]['fly_s']:.2f} s with it off (the command's default)")
    t0 = time.perf_counter()
    T2Sim()
    print(f"a JSBSim load (T2Sim(), which a worker thread's first run saves when the trim "
          f"hands it its instance): {time.perf_counter() - t0:.2f} s")
    if 1 in legs and 2 in legs:
        print(f"speed-up 2 vs 1 worker: {legs[1]['fly_s'] / legs[2]['fly_s']:.2f}x "
              f"(campaign time; with the cluster start "
              f"{legs[1]['wall_s'] / legs[2]['wall_s']:.2f}x)")
    if args.airstar_baseline:
        with tempfile.TemporaryDirectory() as tmp:
            base = _export(args.airstar_baseline, Path(tmp) / "baseline")
            before = airstar_wall(base, Path(tmp) / "before")
            print(f"harness run test_cards/airstar at {args.airstar_baseline}: {before:.1f} s "
                  f"(1-min load {os.getloadavg()[0]:.2f})")
            after = airstar_wall(REPO_ROOT, Path(tmp) / "after")
            print(f"harness run test_cards/airstar on this tree: {after:.1f} s "
                  f"(1-min load {os.getloadavg()[0]:.2f}); after/before {after / before:.2f}")
            change, where, count = largest_metric_change(Path(tmp) / "before",
                                                         Path(tmp) / "after")
            print(f"largest metric change {change:.3g} ({where}); {count} value(s) differ")


if __name__ == "__main__":
    main()
