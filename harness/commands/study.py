"""`harness study`: a grid over law parameters, flown over cards on the campaign machinery."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from harness.commands import add_key_option, signing_key_file
from harness.commands.campaign import (
    _add_cluster_options,
    _client,
    add_sweep_options,
    sweep_settings,
)
from harness.core import interrupt, jsonio, progress
from harness.core.errors import HarnessError
from harness.core.files import check_apart


def register(subparsers: argparse._SubParsersAction) -> None:
    from harness.campaigns.study.grid import MAX_FLIGHTS, MAX_POINTS

    p = subparsers.add_parser(
        "study", help="trade study: a grid over law parameters, flown over cards",
        description="Fly every card (files or folders) at every point of the grid of the "
                    "--vary options (their product), each controller in-process on an "
                    "embedded Dask LocalCluster (or --scheduler), and with --delay-margin "
                    "CARD the flown time-delay margin of each controller on CARD (the "
                    "bisection of `harness sweep`, its options). NAME is CONTROLLER.PARAM, "
                    "a parameter of that controller's law (its `gains`), or "
                    "CONTROLLER.learning_rate_scale: one factor on Gamma_kappa2, kappa_12 and "
                    "kappa_22 of its gain set together (1 = as they are). Results go to "
                    "--out as they land (re-running flies only what is missing; a "
                    "controller not varied is flown once per card): table.md/.csv (one row "
                    "per point), study.png and report.html (RMS error ratio to --reference "
                    "against the flown margin), study.json (the --json object). At most "
                    f"{MAX_POINTS} points and {MAX_FLIGHTS} flights (points x cards x "
                    "controllers). Exit 0 when every task ran (departures are results), "
                    "1 when a task failed, 2 on bad input (before anything flies).")
    p.add_argument("cards", nargs="+", type=Path, help="card files or folders of cards")
    p.add_argument("--vary", action="append", default=[], metavar="NAME=V1,V2,...",
                   help="a law parameter and its values; repeatable (the grid is the product)")
    p.add_argument("--reference", default="baseline",
                   help="controller the ratios are taken against (default baseline)")
    p.add_argument("--delay-margin", type=Path, default=None, metavar="CARD",
                   help="also bisect each controller's time-delay margin on CARD")
    add_sweep_options(p)
    p.add_argument("--out", type=Path, default=Path("study"),
                   help="study folder (default ./study)")
    p.add_argument("--json", action="store_true",
                   help='print {"points": [{"values", "delay_margin_s", "cards"}]} (deg/s)')
    add_key_option(p)  # the study flies in-process: checked and carried like sweep's and campaign's
    progress.add_option(p)
    _add_cluster_options(p, "the cores")
    p.set_defaults(func=_study)

    p = subparsers.add_parser(
        "readings", help="the AirSTAR findings under each reading of the delay-margin claim",
        description="From a `harness study` folder of the AirSTAR cards varying "
                    "adaptive.learning_rate_scale with --delay-margin: each card's findings "
                    "(pass criteria) at the main reading (scale 1, the flight gain set) and "
                    "at the largest scale that flies case 3 to the end with a flown margin "
                    ">= 0.12 s (harness.research.airstar_readings).")
    p.add_argument("study", type=Path, help="study folder")
    p.add_argument("--json", action="store_true", help="print the readings as JSON")
    p.set_defaults(func=_readings)


def _readings(args: argparse.Namespace) -> int:
    from harness.research.airstar_readings import markdown, readings

    data = readings(args.study)
    if args.json:
        jsonio.dump(data, sys.stdout, indent=1)
        print()
    else:
        for name, r in data["readings"].items():
            print(f"{name}: {r['description']}: scale {r['learning_rate_scale']:g}, flown "
                  f"margins {r['delay_margin_s']}")
        sys.stdout.write(markdown(data))
    return 0


def _study(args: argparse.Namespace) -> int:
    from harness.campaigns.campaign import campaign_lock
    from harness.campaigns.study.grid import check_names, grid, parse_vary
    from harness.campaigns.study.tasks import plan
    from harness.cards.loading import load_card, load_cards
    from harness.flight.condition import prepare_condition

    varies = [parse_vary(v) for v in args.vary]
    key_file = signing_key_file(args)
    cards = [c.with_key(key_file) for c in load_cards(args.cards, key_file is not None)]
    margin_card = (load_card(args.delay_margin, key_file is not None).with_key(key_file)
                   if args.delay_margin is not None else None)
    flown = cards + ([margin_card] if margin_card is not None else [])
    same_id = [c for c in cards if margin_card is not None and c.id == margin_card.id]
    if same_id and same_id[0].sha256 != margin_card.sha256:
        raise HarnessError(f"--delay-margin {args.delay_margin}: card id {margin_card.id!r} is "
                           f"also the id of another card ({same_id[0].path})")
    check_names(flown, varies, args.reference)
    points = grid(varies, len(cards) + (margin_card is not None),
                  max(len(c.controller_names) for c in flown))
    settings = sweep_settings(args, margin_card) if margin_card is not None else None
    conds = {c.id: prepare_condition(c) for c in flown}
    tasks, flights, margins = plan(cards, points, conds, margin_card, settings)
    check_apart(args.out, [*args.cards, *filter(None, [args.delay_margin])], "--out",
                "the cards")
    with campaign_lock(args.out):  # one study (or campaign) at a time into a folder
        return _fly_study(args, cards, varies, points, flights, margins, tasks)


def _fly_study(args: argparse.Namespace, cards: list, varies: list, points: list, flights,
               margins, tasks: dict) -> int:
    """The planned study into args.out (held by this process: `campaign_lock`)."""
    from harness.campaigns.campaign import CampaignStore
    from harness.campaigns.cluster import close_client
    from harness.campaigns.study.reports import assemble, write_reports
    from harness.campaigns.study.tasks import STUDY_IDENTITY, run_tasks

    try:
        store = CampaignStore(args.out, STUDY_IDENTITY)
    except OSError as exc:
        raise HarnessError(f"--out {args.out}: cannot make the study folder "
                           f"({exc.strerror or exc})") from None
    store.done()  # a corrupt result file is refused before anything flies
    store.clear_scratch()

    def stored() -> str:  # what a stop leaves: counted on disk, as a re-run will find it
        on_disk = {p.stem for p in store.runs.glob("*.json")}
        return f"{len(set(tasks) & on_disk)} of {len(tasks)} task(s) are stored in {store.runs}"

    with interrupt.RaiseOnSignals() as signals:
        try:
            client = _client(args, os.cpu_count() or 1, store.scratch / "dask")
            try:
                errors = run_tasks(tasks, store, client, not args.no_progress)
            except HarnessError as exc:  # e.g. a full disk while a result was stored
                raise HarnessError(f"{exc}; {stored()}: once that is mended, re-run the same "
                                   f"command to fly the rest") from None
            finally:
                close_client(client)
        except KeyboardInterrupt:
            raise interrupt.Interrupted(f"study interrupted by {signals.name()}: {stored()}; "
                                        f"re-run the same command to fly the rest") from None
    rows = {k: store.read(k) for k in tasks if k not in errors}
    results = assemble(points, flights, margins, rows, args.reference)
    title = f"Study: {', '.join(v.name for v in varies)} over {len(cards)} card(s)"
    command = _command_line(args)
    paths = write_reports(results, args.out, args.reference, title, command)
    if args.json:
        sys.stdout.write(paths["json"].read_text())
    else:
        sys.stdout.write(paths["markdown"].read_text())
        print(f"\n{len(tasks)} task(s); reports {paths['html']}, {paths['plot']}, "
              f"{paths['csv']}")
    for key, err in errors.items():
        print(f"harness: study task {key} failed: {err}", file=sys.stderr)
    if errors:
        raise HarnessError(f"{len(errors)} study task(s) failed; re-run the same command to "
                           f"retry them", exit_code=1)
    return 0


def _command_line(args: argparse.Namespace) -> str:
    """The study's command line, for the report (what determines its results)."""
    parts = ["harness", "study", *map(str, args.cards), *(f"--vary={v}" for v in args.vary),
             f"--reference={args.reference}"]
    if args.delay_margin is not None:
        parts += [f"--delay-margin={args.delay_margin}", f"--resolution={args.resolution:g}",
                  f"--max-delay={args.max_delay:g}", f"--delay-from={args.delay_from:g}"]
        if args.channels:
            parts.append(f"--channels={args.channels}")
    return " ".join(shlex.quote(p) for p in parts)
