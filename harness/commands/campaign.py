"""`harness sweep --delay-margin` and `harness campaign --monte-carlo`: campaigns on Dask."""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
from collections.abc import Iterator
from pathlib import Path

from harness.commands import (
    MAX_CAMPAIGN_RUNS,
    MAX_PROCESSES,
    add_key_option,
    count_up_to,
    signing_key_file,
)
from harness.core import interrupt, jsonio, progress
from harness.core.errors import HarnessError
from harness.core.files import check_apart, write_text


def _add_cluster_options(p: argparse.ArgumentParser, default_workers: str,
                         one_in_thread: bool = False) -> None:
    single = ("1 flies the runs one after the other in this process, without Dask (unless "
              "--dashboard or --scheduler)" if one_in_thread else
              "a single one runs in this process")
    p.add_argument("--workers", type=count_up_to(MAX_PROCESSES), default=None,
                   help=f"workers of the embedded Dask LocalCluster, one thread each; "
                        f"{single}, more are processes; at most {MAX_PROCESSES} (default: "
                        f"{default_workers})")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="use the Dask cluster of this scheduler instead of an embedded one "
                        "(its workers need this harness installed)")
    p.add_argument("--dashboard", action="store_true",
                   help="start the embedded cluster's Dask dashboard (on 127.0.0.1) and print "
                        "its URL; without it the cluster has none and bokeh is not imported "
                        "(about half a second of every campaign's start)")


def add_sweep_options(p: argparse.ArgumentParser) -> None:
    """The delay-margin bisection's options (`harness sweep`, `harness study`)."""
    p.add_argument("--resolution", type=float, default=0.005, help="s (default 0.005)")
    p.add_argument("--max-delay", type=float, default=0.5, help="s (default 0.5)")
    p.add_argument("--delay-from", type=float, default=1.0,
                   help="sim time the added latency starts (s, default 1.0)")
    p.add_argument("--channels", default=None,
                   help="comma-separated channels or groups (default: the card's latency "
                        "channels, else all)")


def sweep_settings(args: argparse.Namespace, card):
    """`harness.campaigns.delay_margin.SweepSettings` of `add_sweep_options`' options for `card`,
    checked (one-line HarnessError)."""
    from harness.aircraft.sim import FRAME_DT
    from harness.aircraft.surfaces import expand_channels
    from harness.campaigns.delay_margin import SweepSettings, card_latency_channels, check_sweepable

    if args.channels:
        chans = [c.strip() for c in args.channels.split(",") if c.strip()]
        try:
            expand_channels(chans)
        except ValueError as exc:
            raise HarnessError(f"--channels: {exc}") from None
        channels: str | tuple[str, ...] = tuple(chans)
    else:
        channels = card_latency_channels(card)
    if not 0 < args.max_delay <= 1.0:
        raise HarnessError(f"--max-delay must be in (0, 1] s, got {args.max_delay:g}")
    if not FRAME_DT - 1e-12 <= args.resolution <= args.max_delay:
        raise HarnessError(f"--resolution must be in [{FRAME_DT:g}, --max-delay] s (delays "
                           f"are whole frames of {FRAME_DT:g} s), got {args.resolution:g}")
    settings = SweepSettings(resolution_s=args.resolution, max_delay_s=args.max_delay,
                             from_s=args.delay_from, channels=channels)
    check_sweepable(card, settings)
    return settings


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "sweep", help="time-delay margin of each controller of a card, by bisection",
        description="Per controller, fly the card with an added input-channel latency from "
                    "--delay-from on the card's latency channels (all 16 segments if it has "
                    "none), in calm air without sensor noise, and bisect on the delay until "
                    "the largest stable and smallest unstable delays are --resolution apart. "
                    "Unstable = knocked off, or a rate-error oscillation not decaying over the "
                    "hands-off tail after the last pilot input (harness.flight.stability).")
    p.add_argument("card", type=Path)
    p.add_argument("--delay-margin", action="store_true", help="sweep the time-delay margin")
    add_sweep_options(p)
    p.add_argument("--controllers", default=None, help="comma-separated subset of the card's")
    p.add_argument("--json", action="store_true",
                   help='print {"<controller>": {"delay_margin_s": ..., ...}}')
    progress.add_option(p)
    _add_cluster_options(p, "one per controller, at most the cores")
    add_key_option(p)
    p.set_defaults(func=_sweep)

    p = subparsers.add_parser(
        "campaign", help="Monte Carlo campaign of a card on Dask (resumable)",
        description="Fly N dispersed runs of a card, every controller on each, on an "
                    "embedded Dask LocalCluster (or --scheduler; with --workers 1, one after "
                    "the other in this process, without Dask). Dispersions come from "
                    "--dispersions FILE or the card's dispersions block "
                    "(harness.cards.dispersions). "
                    "Results go to --out: one JSON per run as it lands (re-running skips "
                    "those), runs.parquet, summary.md/.csv and summary.png. A --out in use by "
                    "another campaign is refused; a --scheduler that sends nothing within 10 s "
                    "of being connected to, or that disappears, ends the campaign with one line "
                    "(exit 2): the runs stored are kept and re-running flies the rest.")
    p.add_argument("card", type=Path)
    p.add_argument("--monte-carlo", type=count_up_to(MAX_CAMPAIGN_RUNS), required=True,
                   metavar="N", help=f"runs, at most {MAX_CAMPAIGN_RUNS:,} (each flies every "
                                     f"controller of the card)")
    p.add_argument("--seed", type=int, required=True, metavar="S", help="campaign seed")
    p.add_argument("--dispersions", type=Path, default=None, metavar="FILE",
                   help="campaign file (YAML) with a dispersions block")
    p.add_argument("--out", type=Path, default=None,
                   help="campaign folder (default campaigns/<card-id>-seed<S>)")
    progress.add_option(p)
    p.add_argument("--histories", action="store_true",
                   help="also record every run (Parquet, tlog, manifest, with the in-process "
                        "replay check) under OUT/histories/ (default: result rows only; runs "
                        "are flown unrecorded)")
    _add_cluster_options(p, "the cores", one_in_thread=True)
    add_key_option(p)
    p.set_defaults(func=_campaign)

    p = subparsers.add_parser("campaign-schema", help="JSON Schema of campaign files")
    p.add_argument("-o", "--out", type=Path, default=None, help="write to a file")
    p.set_defaults(func=_schema)


def _schema(args: argparse.Namespace) -> int:
    from harness.cards.dispersions import campaign_json_schema_text

    text = campaign_json_schema_text()
    if args.out is None:
        sys.stdout.write(text)
    else:
        write_text(args.out, text)
    return 0


def _client(args: argparse.Namespace, default_workers: int, local_directory: Path | None = None,
            in_thread: bool = False):
    """The Dask client; the cluster's start-up (tens of seconds) shows as a progress step,
    then the dashboard's URL (with --dashboard or a --scheduler, unless the output is
    --json). With `in_thread`, None for one worker without --dashboard or --scheduler: the
    caller flies in its own thread, without a cluster."""
    from harness.campaigns.cluster import dashboard_link, make_client

    if in_thread and (args.workers or default_workers) == 1 and not (
            args.dashboard or args.scheduler):
        return None

    what = (f"connecting to {args.scheduler}" if args.scheduler else
            f"starting {args.workers or default_workers} Dask worker(s)")
    with progress.bar(1, what, not args.no_progress, unit="step") as step:
        client = make_client(args.workers or default_workers, args.scheduler, local_directory,
                             dashboard=args.dashboard)
        step.update()
    shown = args.dashboard or args.scheduler
    if shown and not getattr(args, "json", False):  # on stdout: stderr: one line per error
        print(f"Dask dashboard: {dashboard_link(client)}", flush=True)
    return client


@contextlib.contextmanager
def _quiet_distributed() -> Iterator[None]:
    """distributed's loggers silenced (below CRITICAL) in the block, then restored."""
    names = ["distributed", *(n for n in list(logging.root.manager.loggerDict)
                              if n.startswith("distributed."))]
    loggers = [logging.getLogger(n) for n in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def _sweep(args: argparse.Namespace) -> int:
    from distributed import as_completed

    from harness.campaigns.cluster import close_client
    from harness.campaigns.delay_margin import controller_margin
    from harness.cards.loading import load_card
    from harness.flight.condition import prepare_condition

    if not args.delay_margin:
        raise HarnessError("say what to sweep: --delay-margin")
    key_file = signing_key_file(args)
    card = load_card(args.card, key_file is not None).with_key(key_file)
    names = list(card.controller_names)
    if args.controllers:
        wanted = [c.strip() for c in args.controllers.split(",") if c.strip()]
        unknown = [c for c in wanted if c not in names]
        if unknown:
            raise HarnessError(f"card {card.id} has no controller {', '.join(unknown)} "
                               f"(it flies {', '.join(names)})")
        names = wanted
    settings = sweep_settings(args, card)
    channels = settings.channels
    cond = prepare_condition(card)
    client = _client(args, max(1, min(len(names), os.cpu_count() or 1)))
    try:
        futures = {n: client.submit(controller_margin, card, cond, n, settings, pure=False)
                   for n in names}
        with progress.bar(len(names), f"{card.id} delay-margin sweep", not args.no_progress,
                          unit="controller") as done:
            for _ in as_completed(list(futures.values())):
                done.update()
        results = {n: f.result() for n, f in futures.items()}
    finally:
        close_client(client)
    if args.json:
        jsonio.dump({n: r.to_dict() for n, r in results.items()}, sys.stdout)
        print()
        return 0
    chan_text = channels if isinstance(channels, str) else ",".join(channels)
    print(f"{card.id}: time-delay margin on input channels {chan_text}, added from "
          f"t = {settings.from_s:g} s, resolution {settings.resolution_s:g} s")
    print("| controller | delay margin (s) | unstable at (s) | probes |")
    print("|---|---:|---:|---:|")
    for n, r in results.items():
        margin = f"{r.delay_margin_s:.3f}" if r.stable_at_zero else "0 (unstable at 0)"
        if r.unstable_s is None:
            margin = f">= {r.delay_margin_s:.3f}"
        unstable = "-" if r.unstable_s is None else f"{r.unstable_s:.3f}"
        print(f"| {n} | {margin} | {unstable} | {len(r.probes)} |")
    return 0


def _campaign(args: argparse.Namespace) -> int:
    from harness.campaigns.campaign import campaign_lock
    from harness.cards.dispersions import check_applicable, load_campaign_file
    from harness.cards.loading import load_card

    if not 0 <= args.seed < 2**63:
        raise HarnessError(f"--seed must be in [0, 2**63), got {args.seed}")
    key_file = signing_key_file(args)
    card = load_card(args.card, key_file is not None).with_key(key_file)
    if args.dispersions is not None:
        dispersions = load_campaign_file(args.dispersions)
    elif card.dispersions is not None:
        dispersions = card.dispersions
    else:
        raise HarnessError(f"{args.card}: the card declares no dispersions; give a campaign "
                           f"file with --dispersions FILE")
    check_applicable(card, dispersions)
    folder = args.out or Path("campaigns") / f"{card.id}-seed{args.seed}"
    check_apart(folder, [args.card, *([args.dispersions] if args.dispersions else [])],
                "--out", "the campaign's input")
    with campaign_lock(folder):
        return _fly_campaign(args, card, dispersions, folder)


def _fly_campaign(args: argparse.Namespace, card, dispersions, folder: Path) -> int:
    """The campaign into `folder` (held by this process: `campaign_lock`)."""
    from harness.campaigns.campaign import (
        CampaignStore,
        RunTask,
        identity,
        run_campaign,
        write_results,
    )
    from harness.campaigns.cluster import close_client
    from harness.flight.condition import prepare_condition

    store = CampaignStore(folder, identity(card, dispersions, args.seed, "in_process"))
    store.done()  # another campaign or a corrupt run file is refused before anything starts
    store.clear_scratch()
    cond = prepare_condition(card)
    total = args.monte_carlo * len(card.controller_names)

    def stored() -> str:  # what a stop leaves: counted on disk, as a re-run will find it
        tasks = {RunTask(i, c, 0, {}).key for i in range(args.monte_carlo)
                 for c in card.controller_names}
        return (f"{len(tasks & {p.stem for p in store.runs.glob('*.json')})} of {total} "
                f"run(s) (runs x controllers) are stored in {store.runs}")

    with interrupt.RaiseOnSignals() as signals:
        try:
            client = _client(args, os.cpu_count() or 1, store.scratch / "dask", in_thread=True)
            with _quiet_distributed():  # a lost scheduler is logged as tracebacks: one line
                try:
                    outcome = run_campaign(card, cond, dispersions, args.seed,
                                           args.monte_carlo, folder, client,
                                           progress=not args.no_progress,
                                           histories=args.histories)
                except HarnessError as exc:  # e.g. a full disk while a result was stored
                    raise HarnessError(f"{exc}; {stored()}: once that is mended, re-run the "
                                       f"same command to fly the rest") from None
                finally:
                    if client is not None:
                        close_client(client)
        except KeyboardInterrupt:
            raise interrupt.Interrupted(f"campaign interrupted by {signals.name()}: "
                                        f"{stored()}; re-run the same command to fly the "
                                        f"rest") from None
    held = outcome.runs_held
    counted = f"{held} runs" if held == args.monte_carlo else f"{held} of {args.monte_carlo} runs"
    if len(outcome.rows):
        try:
            paths = write_results(outcome.rows, folder,
                                  f"Campaign {card.id}, {counted}, seed {args.seed}")
        except HarnessError as exc:
            raise HarnessError(f"{exc}; {stored()}, only the summary is missing: re-run "
                               f"the same command to write it") from None
        sys.stdout.write(paths["markdown"].read_text())
        print(f"\nflew {outcome.flown} run(s), {outcome.skipped} already complete; "
              f"dataset {paths['dataset']}, plot {paths['plot']}")
    for key, err in outcome.errors.items():
        print(f"harness: run {key} failed: {err}", file=sys.stderr)
    if outcome.lost is not None:
        raise HarnessError(f"the Dask scheduler at {outcome.lost} disappeared: "
                           f"{len(outcome.rows)} of {total} run(s) are done and stored in "
                           f"{folder} ({outcome.flown} flown now); {outcome.not_flown} never "
                           f"flew (not failures): re-run the same command to fly them")
    if outcome.errors:
        print(f"harness: {len(outcome.errors)} run(s) failed; re-run the same command to "
              f"retry them", file=sys.stderr)
        return 1
    return 0
