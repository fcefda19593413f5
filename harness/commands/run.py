"""`harness run`: fly test cards once per controller over the link, report, judge."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

from harness.campaigns.suite import run_cards
from harness.cards.criteria import FAILING, MARKS
from harness.cards.loading import load_cards
from harness.commands import MAX_PROCESSES, add_key_option, count_up_to, signing_key_file
from harness.core import jsonio, progress
from harness.core.errors import HarnessError
from harness.core.files import check_apart, write_text
from harness.core.interrupt import Interrupted, StopOnSignals
from harness.flight import pacing, record
from harness.flight.closed_loop import COMPLETED
from harness.flight.outside_view import parse_flightgear_url
from harness.flight.pilot import DEFAULT_DEADBAND, DEFAULT_MAX_RATES_DEG_S, StickScaling
from harness.flight.runner import REPLAY_MISMATCH, TRANSPORTS, LiveOptions
from harness.ground.process import parse_ground
from harness.link.gcs import DEFAULT_URL, endpoint, parse_gcs_urls
from harness.results.junit import junit_xml, run_cases
from harness.results.report_folder import write_reports
from harness.results.result_set import results_to_json
from harness.results.tables import criteria_lines, summary_markdown


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "run", help="fly test cards (files or folders) once per controller and report",
        description="Each card is flown once per controller, the law in a ground process "
                    "over MAVLink lockstep (UDP on loopback by default); cards run in parallel. "
                    "Writes RESULTS/<card>/<controller>/ (time history, manifest, .tlog) and the "
                    "reports (summary.md/.csv, report.html, results.json) and prints the summary. "
                    "A previous result set in the results folder is replaced whole: the new "
                    "set is built beside it (.NAME.*.partial) and swapped in once complete, so "
                    "an error or a full disk leaves the earlier set as it was; a folder in use "
                    "by another command, holding other files, or holding the cards, is "
                    "refused. "
                    "Below the table, as pytest -ra: each pass criterion that failed (FAIL), "
                    "failed as its card expects (XFAIL, with the card's reason) or held against "
                    "that expectation (XPASS), then a tally ('9 passed, 4 xfailed'). "
                    "Exit 0 when every run completed and no criterion failed or XPASSed; 1 when "
                    "a criterion failed or XPASSed, or a run departed (knock-it-off), diverged "
                    "(non-finite state or commands), lost its link, aborted or its law failed "
                    "(law-fault: raised, wrong shape or non-finite output) or did not reproduce "
                    "in the in-process replay (replay-mismatch: the run is kept); one line "
                    "names them and everything is saved; 2 on bad input (a bad card, a law name "
                    "that cannot be loaded) or an unusable results folder or disk; 130 on "
                    "SIGINT/SIGTERM: the runs in flight are recorded with the verdict "
                    "'interrupted', and the reports (results.json) are written for the cards "
                    "flown in full before the signal, none if there were none; into the "
                    "results folder if it held no result set, else beside it "
                    "(NAME.interrupted-TIME), the earlier set kept whole.")
    p.add_argument("cards", nargs="+", type=Path, help="card files or folders of cards")
    p.add_argument("--results", type=Path, default=Path("results"),
                   help="result folder (default ./results)")
    p.add_argument("--transport", choices=TRANSPORTS, default="udp",
                   help="udp: ground subprocess over loopback UDP; in_process: same codec and "
                        "protocol without sockets")
    p.add_argument("--jobs", type=count_up_to(MAX_PROCESSES), default=None,
                   help=f"cards flown at once, at most {MAX_PROCESSES} (default: cores)")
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
                        "with {design} {law} {params} filled in; a launched program that keeps "
                        "running after its session serves the job slot's next run with the "
                        "same command line (the design file by content), else it is launched "
                        "per run")
    p.add_argument("--ground-per-run", action="store_true",
                   help="start a `harness ground` process (or the --ground launch: program) "
                        "for every run instead of one per job slot serving its runs one after "
                        "another (each in a session of its own, on its own law, design and "
                        "declaration): a plug-in law's module-level state then lives for one "
                        "run only; about 1 s more a run")
    add_key_option(p)
    add_live_options(p)
    progress.add_option(p)
    p.add_argument("--json", action="store_true",
                   help="print one JSON object {cards: [{id, runs: {controller: {verdict, "
                        "metrics}}}]} (rates in deg/s) instead of the table")
    p.add_argument("--svg", action="store_true",
                   help="write each card's plot as SVG too (<card>/plot.svg; it takes as long "
                        "again as the PNG)")
    p.add_argument("--junit", type=Path, metavar="FILE",
                   help="also write JUnit XML: a case per run (card-id/controller: failed "
                        "unless it completed; time the wall seconds it flew, its flown sim "
                        "seconds the sim_s property) and per pass criterion (XFAIL skipped, "
                        "XPASS failed, as pytest writes them)")
    p.set_defaults(func=_run)


def _rate(text: str) -> float:
    """argparse type of --rate: a number in [pacing.MIN_RATE, pacing.MAX_RATE]."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not pacing.MIN_RATE <= value <= pacing.MAX_RATE:  # (NaN compares false)
        raise argparse.ArgumentTypeError(f"expected a number in [{pacing.MIN_RATE:g}, "
                                         f"{pacing.MAX_RATE:g}], got {text[:40]!r}")
    return value


def _max_rates(text: str) -> tuple[float, float, float]:
    """argparse type of --stick-max-rates: P,Q,R in deg/s."""
    try:
        rates = tuple(float(v) for v in text.split(","))
        return StickScaling(rates).max_rates_deg_s  # type: ignore[arg-type]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected P,Q,R: three rates in (0, 360] deg/s, "
                                         f"got {text[:40]!r}") from None


def _deadband(text: str) -> float:
    try:
        return StickScaling(deadband=float(text)).deadband
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a fraction of full stick in [0, 1), got "
                                         f"{text[:40]!r}") from None


KNOCK_OFF_ON = ("estimate", "floor")  # what --knock-off-margin-s is compared with


def _knock_off(text: str) -> float:
    """--knock-off-margin-s: a delay margin in seconds, finite and > 0."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a delay margin in seconds > 0, got "
                                         f"{text[:40]!r}")
    return value


def add_live_options(p: argparse.ArgumentParser) -> None:
    """--realtime, --rate, --pilot, --stick-max-rates, --stick-deadband, --flightgear."""
    g = p.add_argument_group("real-time and piloted runs")
    g.add_argument("--realtime", action="store_true",
                   help="release frame k at t0 + k dt / R of wall clock (same lockstep link); "
                        "each run's pacing (lateness p50/p99/max, overruns) is printed and in "
                        "its manifest; on a terminal a live display (timeline, rates against "
                        "commands, distance to the limits, link health) replaces the bar and "
                        "the cards fly one at a time; a card with an OMS excitation sends its "
                        "margins after each period (NAMED_VALUE_FLOAT) and shows them")
    g.add_argument("--rate", type=_rate, default=None, metavar="R",
                   help="with --realtime: sim seconds per wall second, in "
                        f"[{pacing.MIN_RATE:g}, {pacing.MAX_RATE:g}] (default 1; 0.5 is "
                        "half speed); a signal stops a slowly paced run within 0.05 s")
    g.add_argument("--knock-off-margin-s", type=_knock_off, default=None, metavar="S",
                   help="with --realtime, on a card with an OMS excitation: stop the run "
                        "(verdict knock-it-off:margin) when the in-flight common delay margin "
                        "falls below S seconds; each estimate is then waited for at its "
                        "period's end, so the run stops at the same frame every time")
    g.add_argument("--knock-off-on", choices=KNOCK_OFF_ON, default=None,
                   help="with --knock-off-margin-s: compare S with the margin's estimate "
                        "(default) or its floor, the smallest delay of a crossing within 2 "
                        "sigma (the conservative figure: the 'at least' of harness identify)")
    g.add_argument("--pilot", action="store_true",
                   help="fly the first --telemetry ground station's stick (MANUAL_CONTROL to "
                        "the run's system id: y roll, x pitch, r yaw rate) on top of the "
                        "card's inputs; recorded; one card at a time")
    g.add_argument("--stick-max-rates", type=_max_rates, default=DEFAULT_MAX_RATES_DEG_S,
                   metavar="P,Q,R", help="full-stick roll, pitch, yaw rates, deg/s (default "
                   f"{','.join(f'{v:g}' for v in DEFAULT_MAX_RATES_DEG_S)})")
    g.add_argument("--stick-deadband", type=_deadband, default=DEFAULT_DEADBAND,
                   metavar="FRACTION", help=f"stick deadband, fraction of full stick "
                                            f"(default {DEFAULT_DEADBAND:g})")
    g.add_argument("--flightgear", metavar="udp:HOST:PORT", default=None,
                   help="stream JSBSim's FlightGear native-FDM packet (~60 Hz of sim time) "
                        "there: fgfs --native-fdm=socket,in,60,,PORT,udp --fdm=null; one card "
                        "at a time")


def live_options(args: argparse.Namespace) -> LiveOptions:
    """The LiveOptions of the parsed --realtime/--rate/--pilot/... options."""
    if args.rate is not None and not args.realtime:
        raise HarnessError("--rate needs --realtime")
    if args.knock_off_margin_s is not None and not args.realtime:
        raise HarnessError("--knock-off-margin-s needs --realtime")
    if args.knock_off_on is not None and args.knock_off_margin_s is None:
        raise HarnessError("--knock-off-on needs --knock-off-margin-s")
    if args.pilot and args.no_telemetry:
        raise HarnessError("--pilot needs a ground station: it contradicts --no-telemetry")
    stick = (StickScaling(args.stick_max_rates, args.stick_deadband) if args.pilot else None)
    view = parse_flightgear_url(args.flightgear) if args.flightgear is not None else None
    display = args.realtime and not args.no_progress and sys.stderr.isatty()
    return LiveOptions(rate=(args.rate or 1.0) if args.realtime else None, stick=stick,
                       flightgear=view, display=display, estimate=args.realtime,
                       knock_off_margin_s=args.knock_off_margin_s,
                       knock_off_floor=args.knock_off_on == "floor")


def print_pacing(results: list, results_dir: Path, out=None) -> None:
    """Each real-time run's pacing (from its manifest); a warning for a run that could not
    keep up (its verdict stays the physics')."""
    for r in results:
        for name in r.runs:
            manifest = json.loads((record.run_dir(results_dir, r.card_id, name)
                                   / record.MANIFEST_FILE).read_text())
            stats = manifest.get("pacing")
            if stats is None:
                continue
            print(f"pacing {r.card_id}/{name}: {pacing.describe(stats)}", file=out or sys.stdout)
            if stats["overruns"]:
                print(f"harness: warning: {r.card_id}/{name} did not keep up with real time "
                      f"(R={stats['rate']:g}): {stats['overruns']} of {stats['frames']} frames "
                      f"released more than one period late", file=sys.stderr)


def parse_law_overrides(items: list[str]) -> dict[str, str]:
    """``RUN=LAW`` options -> {RUN: LAW}, each part validated (one-line errors)."""
    from harness.core.inputfiles import check_law_name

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
    from harness.flight import record

    manifest = json.loads((record.run_dir(results, card_id, run) / record.MANIFEST_FILE)
                          .read_text())
    explained = ("law-fault", REPLAY_MISMATCH)
    return f" ({manifest['verdict_detail']})" if manifest["verdict"] in explained else ""


def _run(args: argparse.Namespace) -> int:
    ground = None if args.ground is None else parse_ground(args.ground)
    if ground is not None and args.transport != "udp":
        raise HarnessError("--ground needs --transport udp (a ground program is reached over UDP)")
    overrides = parse_law_overrides(args.law)
    key_file = signing_key_file(args)
    # a bad card or law before the results folder is touched
    for card in load_cards(args.cards, key_file is not None):
        card.with_laws(overrides)
    telemetry = _telemetry(args)
    live = live_options(args)
    check_apart(args.results, args.cards, "--results", "the cards")
    with StopOnSignals(force_second=True), record.ResultSetFolder(args.results) as taken:
        try:
            results = run_cards(args.cards, taken.path, args.transport, args.jobs, telemetry,
                                progress=not (args.no_progress or live.display),
                                laws=overrides, ground=ground, key_file=key_file, live=live,
                                keep_grounds=not args.ground_per_run, svg=args.svg)
        except Interrupted as exc:  # keep what was flown; the reports for the cards in full
            if exc.finished:
                write_reports(exc.finished, taken.path, svg=args.svg)
            built = taken.path
            where = taken.keep_partial()
            kept = ("" if where == args.results else
                    f"; the earlier result set in {args.results} is kept whole")
            said = str(exc).replace(str(built), str(where))  # where it is now
            raise Interrupted(f"{said}; the runs flown are in {where}"
                              + (f", its reports (results.json) hold the "
                                 f"{len(exc.finished)} card(s) flown in full"
                                 if exc.finished else "") + kept) from None
        write_reports(results, taken.path, svg=args.svg)
        taken.publish()
    if args.junit is not None:
        write_text(args.junit, junit_xml(run_cases(results), suite="harness-run"))
    if args.json:
        jsonio.dump(results_to_json(results), sys.stdout)
        print()
        print_pacing(results, args.results, sys.stderr)
    else:
        sys.stdout.write(summary_markdown(results))
        print(f"\nreports: {args.results / 'report.html'} (HTML), "
              f"{args.results / 'summary.md'} (Markdown); runs in {args.results}/")
        print("\n".join(criteria_lines(results)))
        print_pacing(results, args.results)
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
    judged = [(r.card_id, c) for r in results for c in r.criteria]
    failing = [f"{card}: {c['expr']} ({MARKS[c['outcome']]})" for card, c in judged
               if c["outcome"] in FAILING]
    if failing:  # a finding, not bad input: one line without "error:", as `harness check`
        print(f"harness: {len(failing)} of {len(judged)} pass criteria fail: "
              f"{'; '.join(failing)}", file=sys.stderr)
        return 1
    return 0
