"""Report sub-commands: ``report``, ``check`` (golden, JUnit XML), ``golden-update``, ``compare``.

Goldens change only through ``harness golden-update``; ``harness check`` never writes them.
Given a results folder, ``report``, ``check`` and ``compare`` first verify every run it lists
against its manifest (`harness.results.result_set.verify_result_set`): a result set with a
run missing, truncated or altered is refused with one line (exit 2) instead of being compared.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from harness.core import jsonio
from harness.core.errors import HarnessError
from harness.core.files import FolderLock, check_apart, write_text
from harness.flight import record
from harness.results import comparison
from harness.results.golden import check_against_golden, make_golden
from harness.results.junit import junit_xml
from harness.results.report_folder import REBUILT_REPORTS, write_reports
from harness.results.result_set import (
    load_result_set,
    load_results_json,
    results_from_json,
    results_to_json,
)
from harness.results.selection import run_selector
from harness.results.tables import markdown_table, summary_markdown


def register(subparsers: argparse._SubParsersAction) -> None:
    """Register the report sub-commands."""
    p = subparsers.add_parser("report", help="rebuild reports from a saved result set")
    p.add_argument("results", type=Path, help="results folder (with results.json) or JSON file")
    p.add_argument("--out", type=Path,
                   help=f"report folder (default RESULTS/{REBUILT_REPORTS})")
    p.add_argument("--json", action="store_true", help="print the results JSON instead")
    p.add_argument("--svg", action="store_true",
                   help="write each card's plot as SVG too (<card>/plot.svg; it takes as long "
                        "again as the PNG)")
    p.set_defaults(func=_report)

    p = subparsers.add_parser(
        "check", help="compare results with a golden file; JUnit XML",
        description="A metric passes when |value - golden| <= abs + rel * |golden|, with the "
                    "tolerances stored in the golden file per metric group (defaults: rel 0.05, "
                    "abs 0.05 deg/s; recovery_time_s rel 0.1, abs 0.25 s; saturated_s and "
                    "rate_saturated_s rel 0.1, abs 0.05 s; flown_s exact); verdicts and "
                    "missing values must match exactly. The runs in both are checked; a run "
                    "only in the golden fails (not flown), a run only in the results is "
                    "skipped (not checked); --cards and -k check a subset of the golden. "
                    "JUnit times are wall seconds of the check, each run's flown sim seconds "
                    "its sim_s property. Exit 0 all pass, 1 any fail, 2 bad input.")
    p.add_argument("results", type=Path, help="results folder (results.json) or JSON file")
    p.add_argument("--golden", type=Path, required=True, help="golden JSON (golden-update)")
    p.add_argument("--junit", type=Path, help="JUnit XML path (default RESULTS/junit.xml)")
    p.add_argument("--criteria", action="store_true",
                   help="also report each card's pass criteria as test cases")
    p.add_argument("--cards", nargs="+", metavar="ID",
                   help="check only these cards (ids), in the results and the golden")
    p.add_argument("-k", dest="keyword", metavar="EXPR",
                   help="check only the runs whose card id or controller name matches EXPR, "
                        "as pytest's -k: substrings (case-insensitive) with and, or, not, "
                        "parentheses; e.g. -k 'case-4 and not baseline'")
    p.set_defaults(func=_check)

    p = subparsers.add_parser("golden-update",
                              help="write a golden file from results (the only way goldens change)")
    p.add_argument("results", type=Path,
                   help="results folder (results.json) or JSON file; or a `harness study` "
                        "folder of the AirSTAR cards: their findings per reading "
                        "(harness.research.airstar_readings)")
    p.add_argument("--golden", type=Path, required=True,
                   help="golden JSON to write (its tolerances are kept if it exists)")
    p.set_defaults(func=_golden_update)

    p = subparsers.add_parser(
        "compare", help="diff the metrics of two result sets",
        description="The runs (card/controller) only in A and only in B are listed; for the "
                    "runs in both, one row per verdict or metric that differs (with its unit "
                    "and the ratio B/A). The last line counts them: 'no differences' only "
                    "when A and B hold the same runs and none differs. Exit 0 no differences, "
                    "1 differences (0 with --exit-zero), 2 bad input.")
    p.add_argument("a", type=Path, help="result set A: results folder (results.json) or JSON file")
    p.add_argument("b", type=Path, help="result set B: results folder (results.json) or JSON file")
    p.add_argument("--histories", action="store_true",
                   help="also compare every run's time history (two results folders): its "
                        "digest of the values, so bit-identical flights show no row")
    p.add_argument("--exit-zero", action="store_true",
                   help="exit 0 even when the sets differ (a report only)")
    p.set_defaults(func=_compare)


def _report(args: argparse.Namespace) -> int:
    data, folder = load_result_set(args.results)
    results = results_from_json(data)
    if args.json:
        print(jsonio.dumps(results_to_json(results), indent=2))
        return 0
    base = args.results if args.results.is_dir() else args.results.parent
    if folder is not None:  # verified: every run is there; its history feeds the plots
        for r in results:
            manifests = {}
            for name in r.controllers:
                manifests[name], r.histories[name] = record.read_run(
                    record.run_dir(folder, r.card_id, name))
            r.identified = _identified(folder, r.card_id, manifests)
    out = args.out or base / REBUILT_REPORTS
    if out.resolve() != (base / REBUILT_REPORTS).resolve():  # its own folder in the set
        check_apart(out, [args.results], "--out", "the result set")
    with FolderLock(out, record.LOCK_FILE, "report folder", "--out"):
        write_reports(results, out, svg=args.svg)
    sys.stdout.write(summary_markdown(results))
    print(f"reports in {out}")
    return 0


# the loop plots show the response's own 1 sigma (`frequency_response`), not the margins'
# Monte-Carlo spread, which they do not use: two draws, the fewest that give a spread, for speed
PLOT_DRAWS = 2


def _identified(folder: Path, card_id: str, manifests: dict[str, dict]
                ) -> dict[str, tuple[str, bytes]]:
    """The identification figures of a card's runs flown with a plant-input excitation, for the
    report folder: each run's Bode and Nyquist plots (`harness identify` wrote them into the
    run folder, or they are computed here from its record: the same record gives the same
    plots), and one plot of the sliding-window margins of every run `harness identify
    --sliding` has read (its data file in the run folder), all runs of the card together."""
    from harness.commands.identify import (
        BODE_FILE,
        NYQUIST_FILE,
        SLIDING_DATA,
        SLIDING_FILE,
        loop_pngs,
        sliding_plot,
    )
    from harness.flight.identified_run import identify_folder

    out: dict[str, tuple[str, bytes]] = {}
    sliding: dict[str, dict] = {}
    for name, manifest in manifests.items():
        if "excitation" not in manifest:
            continue
        run = record.run_dir(folder, card_id, name)
        if (run / SLIDING_DATA).is_file():
            try:
                sliding[name] = json.loads((run / SLIDING_DATA).read_text())
            except ValueError:
                raise HarnessError(f"{run / SLIDING_DATA} is not JSON: run harness identify "
                                   f"{run} --sliding again") from None
        written = {f: run / f for f in (BODE_FILE, NYQUIST_FILE)}
        if all(p.is_file() for p in written.values()):
            pngs = {f: p.read_bytes() for f, p in written.items()}
        else:
            try:
                pngs = loop_pngs(identify_folder(run, PLOT_DRAWS))
            except HarnessError as exc:  # e.g. a run that ended before its last window
                print(f"harness report: {card_id}/{name} not identified: {exc}", file=sys.stderr)
                continue
        for f, png in pngs.items():
            kind = "Bode" if f == BODE_FILE else "Nyquist"
            out[f"{name}_{f}"] = (f"{name}: {kind} plot of the identified plant-input loops "
                                  f"beside the linear model's", png)
    if sliding:
        title = f"{card_id}: plant-input margins over sliding windows"
        try:
            png = sliding_plot(sliding, title)
        except (KeyError, TypeError, IndexError):
            raise HarnessError(f"a {SLIDING_DATA} of {card_id} is malformed: run harness "
                               f"identify RUN --sliding again") from None
        out[SLIDING_FILE] = (f"common delay margin and disk margin over sliding windows: "
                             f"{', '.join(sliding)}", png)
    return out


def _check(args: argparse.Namespace) -> int:
    results, _ = load_result_set(args.results)
    golden = load_results_json(args.golden)
    selected = run_selector(args.cards, args.keyword)
    if args.cards:
        known = {c["id"] for data in (results, golden) for c in data["cards"]}
        unknown = [c for c in args.cards if c not in known]
        if unknown:
            raise HarnessError(f"--cards: no card {', '.join(unknown)} in {args.results} or "
                               f"{args.golden}")
    sets = comparison.run_sets(results, golden, selected)
    if (args.cards or args.keyword) and not (sets.both or sets.only_a or sets.only_b):
        raise HarnessError(f"no run of {args.results} or {args.golden} is selected by "
                           + " and ".join(filter(None, [args.cards and "--cards",
                                                        args.keyword and "-k"])))
    cases = check_against_golden(results, golden, args.criteria, selected)
    base = args.results if args.results.is_dir() else args.results.parent
    junit = args.junit or base / "junit.xml"
    write_text(junit, junit_xml(cases))
    if sets.only_a:
        print(f"only in the results, not in the golden (not checked, skipped in the JUnit "
              f"XML): {', '.join(sets.only_a)}")
    if sets.only_b:
        print(f"only in the golden, not in the results (failed): {', '.join(sets.only_b)}")
    failed = [c for c in cases if c.failures]
    xfailed = [c for c in cases if c.skip_type]  # criteria expected to fail (skipped in JUnit)
    for c in xfailed:
        print(f"XFAIL {c.name}: {c.skipped}")
    for c in failed:
        print(f"FAIL {c.name}: {c.failures[0]}"
              + (f" (+{len(c.failures) - 1} more)" if len(c.failures) > 1 else ""))
    checked = [c for c in cases if not c.skipped]
    print(f"{len(checked) - len(failed)}/{len(checked)} checks pass"
          + (f", {len(xfailed)} xfailed" if xfailed else "")
          + f" ({sum(c.compared for c in cases)} metrics compared); runs: "
          f"{len(sets.both)} in both, {len(sets.only_a)} only in the results, "
          f"{len(sets.only_b)} only in the golden; JUnit XML in {junit}")
    if failed:
        # an outcome, not bad input: exit 1 with one line, without the "error:" of exit 2
        print(f"harness: {len(failed)} of {len(checked)} checks fail against {args.golden}",
              file=sys.stderr)
        return 1
    return 0


def _golden_update(args: argparse.Namespace) -> int:
    if (args.results / "criteria.json").is_file():  # a study folder: findings per reading
        check_apart(args.golden, [args.results], "--golden", "the study")
        from harness.research.airstar_readings import readings

        data = readings(args.results)
        write_text(args.golden, jsonio.dumps(data, indent=2, sort_keys=True) + "\n")
        print(f"wrote {args.golden} ({len(data['readings'])} readings)")
        return 0
    check_apart(args.golden, [args.results], "--golden", "the result set")
    results = load_result_set(args.results)[0]
    tolerances = None
    if args.golden.exists():
        tolerances = load_results_json(args.golden).get("tolerances")
    golden = make_golden(results, tolerances)
    write_text(args.golden, jsonio.dumps(golden, indent=2, sort_keys=True) + "\n")
    print(f"wrote {args.golden} ({len(golden['cards'])} cards)")
    return 0


def _compare(args: argparse.Namespace) -> int:
    (data_a, folder_a), (data_b, folder_b) = load_result_set(args.a), load_result_set(args.b)
    if args.histories and (folder_a is None or folder_b is None):
        raise HarnessError("--histories compares two results folders (their runs' records), "
                           "not JSON files")
    sets = comparison.run_sets(data_a, data_b)
    for side, runs in (("A", sets.only_a), ("B", sets.only_b)):
        if runs:
            print(f"only in {side} ({len(runs)} runs): {', '.join(runs)}")
    rows = comparison.metric_differences(data_a, data_b, sets.both)
    if rows:
        print(markdown_table(comparison.METRIC_HEADER, rows))
    differ = {f"{row[0]}/{row[1]}" for row in rows}
    history_rows = None
    if args.histories:
        history_rows = comparison.history_differences(folder_a, folder_b, sets.both)
        print(f"histories: {len(sets.both)} runs in both, {len(history_rows)} differ"
              + ("" if history_rows else " (bit-identical)"))
        if history_rows:
            print(markdown_table(comparison.HISTORY_HEADER, history_rows))
    print(comparison.summary_line(sets, len(differ),
                                  None if history_rows is None else len(history_rows)))
    different = bool(sets.only_a or sets.only_b or differ or history_rows)
    return 1 if different and not args.exit_zero else 0
