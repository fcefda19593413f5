"""Monte Carlo campaigns of a card, on Dask or in the caller's thread: plan, fly, store
resumably, summarise.

A campaign is (card, dispersions, seed); run i draws its values (`harness.cards.dispersions`) and
flies every controller of the card on them, one task per (run, controller), in-process
transport (the same codec as the link, no sockets; one JSBSim per worker process, reset to
the model as loaded between runs, one thread per worker since JSBSim is not thread-safe). The
trim and design are done once, on the client, and shipped to the workers; a controller's
gains are applied once per worker (`harness.flight.design_cache`).

A campaign keeps its result rows and, only with `histories`, each run's record. Runs are
flown unrecorded (`harness.flight.runner.fly_unrecorded`): no Parquet, tlog or manifest is written
and thrown away, and the in-process replay of the law (which checks that a stored record is
what the law computed) is skipped; with `histories` every run is recorded under
DIR/histories/ with that check, as `harness run` does.

Layout of a campaign folder::

    DIR/.campaign-lock            the lock of the campaign flying into DIR (its pid)
    DIR/campaign.json             what the campaign is (card hash, seed, dispersions)
    DIR/runs/<run>-<ctrl>.json    one result per (run, controller), written atomically by
                                  the client as its task completes
    DIR/runs.parquet              one row per (run, controller) of every result
    DIR/summary.md, summary.csv   percentiles of each metric per controller, failure rates
    DIR/summary.png               the metrics' distributions per controller
    DIR/.scratch/                 the workers' scratch folders (Dask's spill space, a UDP
                                  run's design file), cleared when a campaign starts
    DIR/histories/<run>/<card-id>/<ctrl>/   with `histories` only: the run's record

Re-running the same campaign skips the results already on disk; a campaign folder holding a
different campaign (card, seed or dispersions) is refused. A worker that dies loses only the
task it was running, which the scheduler re-runs (`allowed-failures`) and `retries` repeat.
A killed campaign leaves nothing outside DIR; a corrupt campaign.json or run file is a
one-line error naming it. A scheduler that disappears ends the call: the tasks it had not
completed are neither stored nor failed (`CampaignOutcome.not_flown`), and a rerun flies
them; a --scheduler that does not speak within SCHEDULER_ANSWER_S of being connected to is
refused (`harness.campaigns.cluster`). Without a client (`harness campaign --workers 1`) the
runs fly one after the other in the command's thread, without Dask (`fly_in_thread`).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import shutil
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from harness.campaigns.cluster import scheduler_lost
from harness.cards.dispersions import (
    Dispersions,
    dispersed_card,
    run_seed,
    sample,
)
from harness.core import interrupt, jsonio
from harness.core.columns import unit_in_name, write_parquet
from harness.core.errors import HarnessError
from harness.core.files import FolderLock, atomic_path, os_error, write_text
from harness.core.heap import freeze_loaded
from harness.core.inputfiles import read_json_file
from harness.core.progress import bar as progress_bar
from harness.core.threads import one_core
from harness.flight.condition import dispersed_condition
from harness.flight.metrics import metric_unit

MAIN_METRICS: tuple[str, ...] = (
    "rms_error.p", "rms_error.q", "rms_error.r",
    "peak_error.p", "peak_error.q", "peak_error.r",
    "final_rms_error.p", "final_rms_error.q", "final_rms_error.r",
    "flown_s",
)
PERCENTILES: tuple[int, ...] = (5, 50, 95)
SPEC_FILE = "campaign.json"
RUNS_DIR = "runs"
SCRATCH_DIR = ".scratch"
DATASET_FILE = "runs.parquet"
HISTORIES_DIR = "histories"
LOCK_FILE = ".campaign-lock"


def campaign_lock(folder: str | Path) -> FolderLock:
    """``with campaign_lock(DIR):`` the campaign folder held by this process alone (a second
    campaign into it is refused with "in use by pid N"); take it before the folder is read
    or its scratch cleared."""
    return FolderLock(folder, LOCK_FILE, "campaign folder", "--out")


@dataclass(frozen=True)
class RunTask:
    """One (run, controller) of a campaign: its seed and dispersed values."""

    index: int
    controller: str
    seed: int
    values: dict[str, float]

    @property
    def key(self) -> str:
        return f"{self.index:05d}-{self.controller}"


def plan(card, dispersions: Dispersions, seed: int, n_runs: int) -> list[RunTask]:
    """Every (run, controller) of runs 0..n_runs-1, run-major."""
    out = []
    for i in range(n_runs):
        values = sample(dispersions, seed, i)
        s = run_seed(seed, i)
        out += [RunTask(i, c, s, values) for c in card.controller_names]
    return out


def fly_run(card, cond, dispersions: Dispersions, task: RunTask,
            transport: str = "in_process", scratch_dir: str | None = None,
            histories: str | Path | None = None) -> dict:
    """Fly one task (in a worker); its result row (verdict, dispersed values, main metrics).

    Unrecorded (`harness.flight.runner.fly_unrecorded`; what it writes goes to a temporary folder
    in `scratch_dir`, default the system's) unless `histories` is a folder: then the run's
    record (Parquet, tlog, manifest, with the replay check) goes to
    `histories/<run>/<card-id>/<controller>/`.
    """
    from harness.flight.metrics import flatten
    from harness.flight.runner import fly_controller, fly_unrecorded

    run_card = dispersed_card(card, dispersions, task.values, task.seed)
    run_cond = dispersed_condition(cond, task.values)
    spec = next(c for c in run_card.controllers if c.name == task.controller)
    if scratch_dir is not None:
        Path(scratch_dir).mkdir(parents=True, exist_ok=True)
    if histories is None:
        metrics, _ = fly_unrecorded(run_card, run_cond, spec, transport, scratch_dir=scratch_dir)
    else:
        metrics = fly_controller(run_card, run_cond, spec,
                                 Path(histories) / f"{task.index:05d}", transport,
                                 telemetry=None)
    freeze_loaded()  # this worker's imports are done after its first run
    flat = flatten(metrics)
    row: dict = {"run": task.index, "run_id": task.key, "seed": task.seed,
                 "controller": task.controller, "verdict": metrics["verdict"]}
    row.update({f"d.{k}": v for k, v in task.values.items()})
    row.update({m: flat.get(m) for m in MAIN_METRICS})
    return row


class CampaignStore:
    """A campaign folder: its identity, and the results written atomically, keyed by run."""

    def __init__(self, folder: str | Path, identity: dict) -> None:
        self.folder = Path(folder)
        self.runs = self.folder / RUNS_DIR
        self.scratch = self.folder / SCRATCH_DIR
        spec_path = self.folder / SPEC_FILE
        text = jsonio.dumps(identity, indent=1, sort_keys=True) + "\n"
        try:
            if spec_path.exists():
                if read_json_file(spec_path, "campaign file") != json.loads(text):
                    raise HarnessError(f"{self.folder} holds another campaign (card, seed or "
                                       f"dispersions differ); choose another --out")
            else:
                foreign = sorted(p.name for p in self.folder.iterdir()
                                 if p.name not in (LOCK_FILE, SCRATCH_DIR)) \
                    if self.folder.is_dir() else []
                if foreign:  # e.g. a `harness run` result set: its reports would be replaced
                    (self.folder / LOCK_FILE).unlink(missing_ok=True)  # ours: leave no trace
                    raise HarnessError(f"{self.folder} holds files that are not of a campaign "
                                       f"or study ({', '.join(foreign[:3])}"
                                       f"{', ...' if len(foreign) > 3 else ''}); choose an "
                                       f"empty or new --out")
                self.runs.mkdir(parents=True, exist_ok=True)
                write_text(spec_path, text)
            self.runs.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise os_error(self.runs, exc, "create") from None

    def clear_scratch(self) -> None:
        """Remove what killed workers of an earlier call left in the scratch folder."""
        shutil.rmtree(self.scratch, ignore_errors=True)

    def path(self, key: str) -> Path:
        return self.runs / f"{key}.json"

    def done(self) -> set[str]:
        """Keys of the results on disk (each checked: `read`)."""
        keys = {p.stem for p in self.runs.glob("*.json")}
        for key in keys:
            self.read(key)
        return keys

    def read(self, key: str) -> dict:
        """The stored result `key`; a corrupt one is a one-line HarnessError naming it."""
        row = read_json_file(self.path(key), "campaign run file", non_finite=True)
        if not isinstance(row, dict) or row.get("run_id") != key or not all(
                isinstance(row.get(f), str) for f in ("controller", "verdict")):
            raise HarnessError(f"campaign run file {self.path(key)} is not a result of run "
                               f"{key}; delete it to fly that run again")
        return row

    def write(self, row: dict) -> None:
        write_text(self.path(row["run_id"]), jsonio.dumps(row, sort_keys=True) + "\n")

    def rows(self, keys: Iterable[str]) -> pd.DataFrame:
        """The stored results of `keys`, in that order."""
        return pd.DataFrame([self.read(k) for k in keys])


def identity(card, dispersions: Dispersions, seed: int, transport: str) -> dict:
    """What makes two campaigns the same (the run count is not: a campaign can grow)."""
    return {"card_id": card.id, "card_sha256": card.sha256, "seed": seed,
            "dispersions": dispersions.model_dump(mode="json"), "transport": transport,
            "controllers": list(card.controller_names)}


@dataclass(frozen=True)
class CampaignOutcome:
    """What one call flew: counts, the errors of tasks that failed, and the result rows
    (every result stored, this call's and earlier ones'). `not_flown`: tasks left unflown
    because the scheduler disappeared (`lost`, its address), neither stored nor failed: a
    rerun flies them."""

    flown: int
    skipped: int
    errors: dict[str, str]
    rows: pd.DataFrame
    not_flown: int = 0
    lost: str | None = None

    @property
    def runs_held(self) -> int:
        """Distinct runs (of every controller or not) in `rows`."""
        return int(self.rows["run"].nunique()) if len(self.rows) else 0


def fly_in_thread(card, cond, dispersions: Dispersions, task: RunTask, transport: str,
                  scratch_dir: str, histories: str | None) -> dict:
    """`fly_run` in the campaign's own thread. A stop signal (`harness.core.interrupt`'s
    KeyboardInterrupt) that lands inside the flight ends the run with the verdict
    "interrupted" (recorded, with `histories`, and raised as `interrupt.Interrupted`), as a
    flight does; here it ends the campaign instead (KeyboardInterrupt): that run is not
    stored, and a re-run flies it."""
    from harness.flight.runner import INTERRUPTED

    try:
        row = fly_run(card, cond, dispersions, task, transport, scratch_dir, histories)
    except interrupt.Interrupted:
        raise KeyboardInterrupt from None
    if row["verdict"] == INTERRUPTED:
        raise KeyboardInterrupt
    return row


def run_campaign(card, cond, dispersions: Dispersions, seed: int, n_runs: int, folder: Path,
                 client, transport: str = "in_process", progress: bool = True,
                 on_result: Callable[[dict], None] | None = None,
                 retries: int = 2, histories: bool = False) -> CampaignOutcome:
    """Fly the missing tasks of runs 0..n_runs-1 on `client`; store each result as it lands.

    `cond` is `harness.flight.condition.prepare_condition(card)`; `on_result(row)` is called after
    each result is stored (the tests use it to kill a worker mid-campaign). `histories`
    also records every run under `folder`/histories (a folder the workers must share).
    `client` None flies the runs one after the other in this thread, without Dask
    (`fly_in_thread`).
    """
    store = CampaignStore(folder, identity(card, dispersions, seed, transport))
    tasks = plan(card, dispersions, seed, n_runs)
    done = store.done()
    todo = [t for t in tasks if t.key not in done]
    errors: dict[str, str] = {}
    stored = set(done)
    lost: str | None = None
    scratch = str(store.scratch.resolve())
    hist_dir = str(Path(folder).resolve() / HISTORIES_DIR) if histories else None

    def keep(row: dict) -> None:  # a run's result, stored as it lands
        store.write(row)
        stored.add(row["run_id"])
        if on_result is not None:
            on_result(row)

    if todo and client is None:
        one_core()  # as a worker's thread flies (`make_client`): one native thread per pool
        with progress_bar(len(todo), card.id, progress) as bar:
            for task in todo:
                try:
                    row = fly_in_thread(card, cond, dispersions, task, transport, scratch,
                                        hist_dir)
                except Exception as exc:  # a harness error in one run: report, go on
                    errors[task.key] = f"{type(exc).__name__}: {exc}".splitlines()[0]
                else:
                    keep(row)
                bar.update()
    elif todo:
        from distributed import as_completed

        tag = hashlib.sha256(json.dumps(identity(card, dispersions, seed, transport),
                                        sort_keys=True).encode()).hexdigest()[:10]
        card_f, cond_f, disp_f = client.scatter([card, cond, dispersions], broadcast=True)
        futures = [client.submit(fly_run, card_f, cond_f, disp_f, t, transport, scratch,
                                 hist_dir,
                                 key=f"campaign-{tag}-{t.key}-{time.time_ns()}",
                                 retries=retries, pure=False) for t in todo]
        bar = progress_bar(len(todo), card.id, progress)
        by_key = {f.key: t for f, t in zip(futures, todo, strict=True)}
        try:
            for fut in as_completed(futures):
                task = by_key[fut.key]
                try:
                    row = fut.result()
                except Exception as exc:  # a harness error in one run: report, go on
                    if scheduler_lost(client, exc):  # the rest will not fly: not failures
                        lost = getattr(client.scheduler, "address", None) or "the scheduler"
                        break
                    errors[task.key] = f"{type(exc).__name__}: {exc}".splitlines()[0]
                else:
                    keep(row)
                bar.update()
        finally:
            bar.close()
            for fut in futures:
                with contextlib.suppress(Exception):  # a lost client cannot release
                    fut.release()
    rows = store.rows([t.key for t in tasks if t.key in stored])
    flown = len(stored - done)
    return CampaignOutcome(flown, len(tasks) - len(todo), errors, rows,
                           len(todo) - flown - len(errors), lost)


# ----- results ------------------------------------------------------------------------

def summary_table(rows: pd.DataFrame) -> pd.DataFrame:
    """Per controller and metric: n, mean, percentiles, max; and the failure rate.

    A run fails when its verdict is not 'completed' (knock-it-off, link lost, aborted). The
    metrics of failed runs are included (they cover the flown part of the run).
    """
    out = []
    for ctrl, group in rows.groupby("controller", sort=False):
        failed = float((group["verdict"] != "completed").mean())
        out.append({"controller": ctrl, "metric": "failure_rate", "n": len(group),
                    "mean": failed, **{f"p{q}": math.nan for q in PERCENTILES}, "max": math.nan})
        for m in MAIN_METRICS:
            x = pd.to_numeric(group[m], errors="coerce").dropna().to_numpy()
            pct = np.percentile(x, PERCENTILES) if x.size else [math.nan] * len(PERCENTILES)
            out.append({"controller": ctrl, "metric": m, "n": int(x.size),
                        "mean": float(x.mean()) if x.size else math.nan,
                        **{f"p{q}": float(v) for q, v in zip(PERCENTILES, pct, strict=True)},
                        "max": float(x.max()) if x.size else math.nan})
    return pd.DataFrame(out)


def summary_markdown(table: pd.DataFrame, title: str) -> str:
    """The summary table as Markdown (rates in deg/s, times in s)."""
    cols = ["controller", "metric", "n", "mean", *(f"p{q}" for q in PERCENTILES), "max"]
    lines = [f"# {title}", "", "Rates in deg/s, times in s; failure_rate = fraction of runs "
             "not completed (knock-it-off, link lost, aborted).", "",
             "| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for rec in table.to_dict("records"):
        cells = [rec["controller"], rec["metric"], str(rec["n"])]
        cells += ["" if (isinstance(rec[c], float) and math.isnan(rec[c])) else f"{rec[c]:.4g}"
                  for c in cols[3:]]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def summary_plot(rows: pd.DataFrame, path: Path, title: str) -> None:
    """Box plots of the RMS tracking errors per controller and the failure rates (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ctrls = list(dict.fromkeys(rows["controller"]))
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.6))
    for ax, axis in zip(axes[:3], ("p", "q", "r"), strict=True):
        data = [pd.to_numeric(rows.loc[rows["controller"] == c, f"rms_error.{axis}"],
                              errors="coerce").dropna().to_numpy() for c in ctrls]
        ax.boxplot(data, tick_labels=ctrls)
        ax.set_title(f"RMS {axis} error (deg/s)")
    fail = [float((rows.loc[rows["controller"] == c, "verdict"] != "completed").mean())
            for c in ctrls]
    axes[3].bar(ctrls, fail)
    axes[3].set_ylim(0, 1)
    axes[3].set_title("failure rate")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)


_RUN_COLUMNS = {"run": ("int", "run index"), "run_id": ("", "run key"),
                "seed": ("int", "the run's random seed"), "controller": ("", "controller name"),
                "verdict": ("", "the run's verdict")}


def _dataset_column(name: str) -> tuple[str, str] | None:
    """(unit, description) of a runs.parquet column: run keys, d.<dispersion>, metrics."""
    if name in _RUN_COLUMNS:
        return _RUN_COLUMNS[name]
    if name.startswith("d."):
        unit = unit_in_name(name)
        return (unit, f"dispersed value {name[2:]}") if unit else None
    unit = metric_unit(name)
    return (unit, f"metric {name}") if unit is not None else None


def write_results(rows: pd.DataFrame, folder: Path, title: str) -> dict[str, Path]:
    """runs.parquet, summary.md/.csv and summary.png in `folder`; their paths."""
    folder = Path(folder)
    paths = {"dataset": folder / DATASET_FILE, "markdown": folder / "summary.md",
             "csv": folder / "summary.csv", "plot": folder / "summary.png"}
    with atomic_path(paths["dataset"]) as tmp:
        write_parquet(rows, tmp, _dataset_column)
    table = summary_table(rows)
    write_text(paths["markdown"], summary_markdown(table, title))
    with atomic_path(paths["csv"]) as tmp:
        table.to_csv(tmp, index=False)
    with atomic_path(paths["plot"]) as tmp:
        summary_plot(rows, tmp, title)
    return paths
