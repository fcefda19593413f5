"""The report folder of a result set: `write_reports` writes summary.md/.csv, report.html,
per card its card.md/.csv, plot.png/.svg and identification figures, and last results.json
(with its digest and the runs it does not report), each file atomically.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from harness.core import jsonio
from harness.core.errors import HarnessError
from harness.core.files import write_bytes, write_text
from harness.flight import record
from harness.results.plots import PLOT_PNG, PLOT_SVG, card_plots, html_report
from harness.results.result_set import CardResult, result_set_sha256, results_to_json
from harness.results.tables import (
    card_markdown,
    card_table,
    summary_markdown,
    summary_table,
    write_csv,
)

CARD_TABLE_MD, CARD_TABLE_CSV = "card.md", "card.csv"  # in each card's folder
REBUILT_REPORTS = "_report"  # `harness report`'s folder in a result set: not a card id


def write_reports(results: Sequence[CardResult], out_dir: str | Path,
                  title: str = "Flight test results", svg: bool = False) -> list[Path]:
    """Write summary.md/.csv, report.html, <card-id>/card.md/.csv/plot.png (plot.svg too
    with `svg`) and last results.json
    (each file atomically: a results.json on disk means a complete set of reports); return
    the paths. results.json holds its own digest (`result_set_sha256`) and names the runs
    recorded in `out_dir` that `results` does not hold (`runs_not_reported`: those of a
    card a signal cut short). No card can overwrite a report: card ids and controller names
    have no dot (`harness.core.inputfiles.CardId`), every report file's name has one."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HarnessError(f"cannot create report folder {out}: {exc.strerror}") from None
    for r in results:  # each plot rendered once, for the page and the card's folder
        card_plots(r, svg)
    md = [f"# {title}", "", summary_markdown(results)] + [card_markdown(r) for r in results]
    written = [write_text(out / "summary.md", "\n".join(md)),
               write_text(out / "report.html", html_report(results, title))]
    write_csv(out / "summary.csv", *summary_table(results))
    written.append(out / "summary.csv")
    for r in results:
        folder = out / r.card_id
        try:
            folder.mkdir(exist_ok=True)
        except OSError as exc:
            raise HarnessError(f"cannot create report folder {folder}: {exc.strerror}") from None
        written.append(write_text(folder / CARD_TABLE_MD, card_markdown(r)))
        plots = card_plots(r, svg)
        if plots is not None:  # the report's figure as files of their own
            written.append(write_bytes(folder / PLOT_PNG, plots[0]))
            if plots[1] is not None:
                written.append(write_bytes(folder / PLOT_SVG, plots[1]))
            else:  # an SVG of an earlier report would not match this PNG
                (folder / PLOT_SVG).unlink(missing_ok=True)
        written += [write_bytes(folder / name, png) for name, (_, png) in r.identified.items()]
        write_csv(folder / CARD_TABLE_CSV, *card_table(r))
        written.append(folder / CARD_TABLE_CSV)
    data = results_to_json(results)
    listed = {f"{r.card_id}/{name}" for r in results for name in r.runs}
    unreported = [run for run in record.recorded_runs(out) if run not in listed]
    if unreported:  # e.g. the runs of a card a signal cut short: declared, not dropped
        data["runs_not_reported"] = unreported
    data["sha256"] = result_set_sha256(data)
    written.append(write_text(out / "results.json", jsonio.dumps(data, indent=2) + "\n"))
    return written
