"""`harness run`: fly test cards once per controller over the link, report, judge."""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from harness import jsonio, progress, record, report
from harness.cards import load_cards
from harness.closed_loop import COMPLETED
from harness.commands import positive_int
from harness.errors import HarnessError
from harness.ground import parse_ground
from harness.interrupt import Interrupted, StopOnSignals
from harness.link.gcs import DEFAULT_URL, endpoint, parse_gcs_urls
from harness.runner import TRANSPORTS, run_cards


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "run", help="fly test cards (files or folders) once per controller and report",
        description="Each card is flown once per controller, the law in a ground process "
                    "over MAVLink lockstep (UDP on loopback by default); cards run in parallel. "
                    "Writes RESULTS/<card>/<controller>/ (time history, manifest, .tlog) and the "
                    "reports (summary.md/.csv, report.html, results.json) and prints the summary. "
                    "A previous result set in the results folder is replaced; a folder in use "
                    "by another run, or holding other files, is refused. "
                    "Exit 0 when every run completed, 1 when one departed (knock-it-off), "
                    "diverged (non-finite state or commands), lost its link, aborted or its law "
                    "failed (law-fault: raised, wrong shape or non-finite output; one line names "
                    "them and the law; everything is saved), 2 on bad input (a bad card, a law "
                    "name that cannot be loaded) or an unusable results folder or disk, 130 on "
                    "SIGINT/SIGTERM (the runs in flight are recorded with the verdict "
                    "'interrupted', no reports are written).")
    p.add_argument("cards", nargs="+", type=Path, help="card files or folders of cards")
    p.add_argument("--results", type=Path, default=Path("results"),
                   help="result folder (default ./results)")
    p.add_argument("--transport", choices=TRANSPORTS, default="udp",
                   help="udp: ground subprocess over loopback UDP; in_process: same codec and "
                        "protocol without sockets")
    p.add_argument("--jobs", type=positive_int, default=None,
                   help="cards flown at once (default: cores)")
    p.add_argument("--telemetry", metavar="URL", action="append", default=None,
                   help="a ground station the runs are published to while they fly (HEARTBEAT, "
                        "ATTITUDE, GPS_RAW_INT, ...; run i of the suite is MAVLink system i); "
                        "repeatable, one per ground station; pymavlink's forms udpout:HOST:PORT "
                        "(or udp:, as MAVProxy's --out), udpin:HOST:PORT, tcp:HOST:PORT, "
                        f"tcpin:HOST:PORT; default {DEFAULT_URL}, where MAVProxy and "
                        "QGroundControl listen")
    p.add_argument("--no-telemetry", action="store_true",
                   help="publish nothing (each run's link.tlog still records the telemetry)")
    p.add_argument("--law", action="append", default=[], metavar="RUN=LAW",
                   help="fly LAW (an entry point of airstar_harness.laws or module:factory) as "
                        "controller RUN of every card: replaces that controller's law (and its "
                        "gains) or adds the controller; repeatable")
    p.add_argument("--ground", default=None, metavar="attach:udp:HOST:PORT|launch:CMD",
                   help="fly every run against your ground program (any implementation of "
                        "docs/link-protocol.md, e.g. the C ground in ground_c/) instead of "
                        "`harness ground`: one already listening at HOST:PORT, or CMD launched "
                        "per run with {design} {law} {params} filled in")
    progress.add_option(p)
    p.add_argument("--json", action="store_true",
                   help="print one JSON object {cards: [{id, runs: {controller: {verdict, "
                        "metrics}}}]} (rates in deg/s) instead of the table")
    p.set_defaults(func=_run)


def parse_law_overrides(items: list[str]) -> dict[str, str]:
    """``RUN=LAW`` options -> {RUN: LAW}, each part validated (one-line errors)."""
    from harness.inputfiles import check_law_name

    out: dict[str, str] = {}
    for item in items:
        run, sep, law = item.partition("=")
        if not sep or not re.fullmatch(r"[a-z][a-z0-9_]{0,63}", run):
            raise HarnessError(f"bad --law {item[:80]!r}: expected RUN=LAW with RUN a run name "
                               f"(lower-case letters, digits, _)")
        if run in out:
            raise HarnessError(f"--law gives run {run!r} twice")
        out[run] = check_law_name(law)
    return out


def _telemetry(args: argparse.Namespace) -> tuple | None:
    """The ground stations of --telemetry/--no-telemetry, checked before anything flies."""
    if args.no_telemetry:
        if args.telemetry:
            raise HarnessError("--telemetry and --no-telemetry contradict each other")
        return None
    urls = parse_gcs_urls(args.telemetry or [DEFAULT_URL])
    single = [u.text for u in urls if u.scheme != "udpout"]
    if single and args.jobs not in (None, 1):
        raise HarnessError(f"--telemetry {single[0]} is one connection to one ground station: "
                           f"it needs --jobs 1 (runs in parallel cannot share it)")
    if single:
        args.jobs = 1  # the runs fly one after the other in this process, on that connection
    for url in urls:  # opened now, kept for every run: a dead ground station is bad input
        endpoint(url)
    return urls


def _law_fault(results: Path, card_id: str, run: str) -> str:
    """' (why)' for a run that ended with a law fault: the one line naming the law."""
    from harness import record

    manifest = json.loads((record.run_dir(results, card_id, run) / record.MANIFEST_FILE)
                          .read_text())
    return f" ({manifest['verdict_detail']})" if manifest["verdict"] == "law-fault" else ""


def _run(args: argparse.Namespace) -> int:
    ground = None if args.ground is None else parse_ground(args.ground)
    if ground is not None and args.transport != "udp":
        raise HarnessError("--ground needs --transport udp (a ground program is reached over UDP)")
    overrides = parse_law_overrides(args.law)
    for card in load_cards(args.cards):  # a bad card or law before the results folder is touched
        card.with_laws(overrides)
    telemetry = _telemetry(args)
    with StopOnSignals(force_second=True), record.ResultSetFolder(args.results):
        try:
            results = run_cards(args.cards, args.results, args.transport, args.jobs, telemetry,
                                progress=not args.no_progress, laws=overrides, ground=ground)
        except Interrupted as exc:  # report what was flown in full; the rest stays recorded
            if not exc.finished:
                raise
            report.write_reports(exc.finished, args.results)
            raise Interrupted(f"{exc}; the reports (results.json) hold the "
                              f"{len(exc.finished)} card(s) flown in full") from None
        written = report.write_reports(results, args.results)
    if args.json:
        jsonio.dump(report.results_to_json(results), sys.stdout)
        print()
    else:
        sys.stdout.write(report.summary_markdown(results))
        print(f"\nreports: {written[1]} (HTML), {written[0]} (Markdown); runs in {args.results}/")
        sys.stdout.flush()
    ended = [f"{r.card_id}/{name} {run['verdict']}{_law_fault(args.results, r.card_id, name)}"
             for r in results for name, run in r.runs.items() if run.get("verdict") != COMPLETED]
    if ended:  # a departure is an outcome a user must not miss: exit 1, everything is saved
        raise HarnessError(f"{len(ended)} run(s) did not complete: {', '.join(ended)} "
                           f"(details in each run's manifest.json)", exit_code=1)
    broken = [f"{r.card_id}: {c['expr']} ({c['error']})" for r in results
              for c in r.criteria if c.get("error")]
    if broken:  # not a finding but a criterion that cannot judge these runs
        raise HarnessError(f"{len(broken)} pass criteria could not be evaluated: "
                           f"{'; '.join(broken)}", exit_code=1)
    return 0
