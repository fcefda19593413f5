"""Reports of a result set: per-card tables, suite summary, plots, JSON; golden checks.

A result set is a list of `CardResult` (one per card: every controller's metrics and the
pass-criteria outcomes). From it this module renders

- per card, a table with rows = metrics, columns = controllers then ratios to the first
  controller (the reference, ``baseline``): Markdown and CSV;
- a suite summary, one row per card (verdicts, RMS tracking-error ratios, criteria);
- HTML with the seed's four-panel plots (Figures 56-61: roll rate left, pitch rate right,
  one row per controller with baseline on top; command dashed red, response solid blue);
- JSON: ``{"cards": [{"id", "runs": {"<controller>": {"verdict", "metrics"}}, ...}]}``
  with rates in deg/s;

and compares a result set with a golden file within stated tolerances (JUnit XML out).
"""

from __future__ import annotations

import base64
import csv
import hashlib
import html
import io
import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import pandas as pd
from pydantic import BaseModel, ConfigDict, Field
from typing_extensions import TypeAliasType

from harness.aircraft.surfaces import SURFACE_GROUPS
from harness.cards.criteria import (
    FAILED,
    FAILING,
    MARKS,
    PASSED,
    XFAILED,
    XPASSED,
    Criterion,
    CriterionError,
    outcome,
    tally,
)
from harness.cards.metric_names import AXES, PER_AXIS_GROUPS, SURFACE_METRIC_GROUPS
from harness.core import jsonio
from harness.core.errors import HarnessError
from harness.core.files import atomic_path, write_text
from harness.core.inputfiles import CardId, ControllerName, read_json_file
from harness.flight import record
from harness.results.metrics import flatten, metric_unit

RESULTS_FORMAT = "airstar-harness-results/1"
GOLDEN_FORMAT = "airstar-harness-golden/1"
RAD2DEG = 180.0 / math.pi
CARD_TABLE_MD, CARD_TABLE_CSV = "card.md", "card.csv"  # in each card's folder
REBUILT_REPORTS = "_report"  # `harness report`'s folder in a result set: not a card id


@dataclass
class CardResult:
    """Everything reported about one card: its runs' metrics and the criteria outcomes.

    runs: {controller: metrics dict (with 'verdict')}, in the card's controller order;
    criteria: [{'expr', 'why', 'xfail', 'passed', 'outcome', 'detail'}] (`evaluate_criteria`);
    histories: optional time histories (the `harness.results.metrics` columns) for the plots, not
    serialized; records: {controller: SHA-256 of its run's record}
    (`harness.flight.record.record_sha256`), for results.json.
    """

    card_id: str
    title: str
    runs: dict[str, dict]
    criteria: list[dict] = field(default_factory=list)
    source: str = ""
    card_sha256: str = ""
    seed: int | None = None
    histories: dict[str, pd.DataFrame] = field(default_factory=dict)
    records: dict[str, str] = field(default_factory=dict)

    @property
    def controllers(self) -> tuple[str, ...]:
        return tuple(self.runs)

    @property
    def passed(self) -> bool:
        """No criterion failed or passed against its expected failure (XPASS)."""
        return not any(c["outcome"] in FAILING for c in self.criteria)


def evaluate_criteria(criteria: Sequence[Mapping], runs: Mapping[str, Mapping]) -> list[dict]:
    """[{'expr', 'why', 'xfail', 'passed', 'outcome', 'detail'}] for criteria
    [{'expr', 'why', 'xfail'}] on `runs`: `passed` whether the expression held, `outcome`
    what that means with its `xfail` mark (reason or None; `harness.cards.criteria.outcome`).

    Never raises for a criterion: one that is not valid (e.g. in an older results.json) or
    cannot be evaluated is failed, its detail says why."""
    out = []
    for c in criteria:
        try:
            res = Criterion.parse(c["expr"]).evaluate(runs)
            passed, detail, error = res.passed, res.detail, res.error
        except CriterionError as exc:
            passed, detail = False, f"not a valid criterion: {exc}"
            error = detail
        xfail = c.get("xfail")
        out.append({"expr": c["expr"], "why": c.get("why", ""), "xfail": xfail, "passed": passed,
                    "outcome": outcome(passed, xfail, error), "detail": detail,
                    **({"error": error} if error else {})})
    return out


def card_result(card, runs: Mapping[str, Mapping],
                histories: Mapping[str, pd.DataFrame] | None = None,
                records: Mapping[str, str] | None = None) -> CardResult:
    """Assemble a `CardResult` for `card` (a `harness.cards.card.Card`) and its runs' metrics
    (`records`: the digests of their run records, see `CardResult`)."""
    missing = [n for n in card.controller_names if n not in runs]
    if missing:
        raise HarnessError(f"card {card.id}: no run for controller(s) {', '.join(missing)}")
    ordered = {n: dict(runs[n]) for n in card.controller_names}
    crit = evaluate_criteria([p.model_dump(include={"expr", "why", "xfail"})
                              for p in card.pass_criteria], ordered)
    return CardResult(card.id, card.title, ordered, crit, card.source, card.sha256, card.seed,
                      dict(histories or {}), dict(records or {}))


# ----- JSON --------------------------------------------------------------------------------

def results_to_json(results: Sequence[CardResult]) -> dict:
    """The result-set JSON (the ``--json`` shape plus provenance and criteria)."""
    cards = []
    for r in results:
        runs = {}
        for name, m in r.runs.items():
            metrics = {k: v for k, v in m.items() if k != "verdict"}
            runs[name] = {"verdict": m.get("verdict"), "metrics": metrics}
            if name in r.records:
                runs[name]["record_sha256"] = r.records[name]
        cards.append({"id": r.card_id, "title": r.title, "source": r.source,
                      "card_sha256": r.card_sha256, "seed": r.seed, "runs": runs,
                      "criteria": r.criteria, "passed": r.passed})
    return jsonio.json_safe({"format": RESULTS_FORMAT, "cards": cards})


def results_from_json(data: Mapping) -> list[CardResult]:
    """Result set from its JSON; criteria are re-evaluated from their expressions."""
    try:
        out = []
        for c in data["cards"]:
            runs = {name: {"verdict": run["verdict"], **run["metrics"]}
                    for name, run in c["runs"].items()}
            crit = evaluate_criteria(c.get("criteria", []), runs)
            records = {name: run["record_sha256"] for name, run in c["runs"].items()
                       if "record_sha256" in run}
            out.append(CardResult(c["id"], c.get("title", c["id"]), runs, crit,
                                  c.get("source", ""), c.get("card_sha256", ""), c.get("seed"),
                                  records=records))
        return out
    except (KeyError, TypeError, AttributeError) as exc:
        raise HarnessError(f"not a result set: missing or malformed field {exc}") from None


class _Record(BaseModel):
    """A record of a JSON file the harness wrote: fields it does not know are ignored."""

    model_config = ConfigDict(extra="ignore", frozen=True, allow_inf_nan=False)


Metrics = TypeAliasType("Metrics", "dict[str, float | int | str | bool | None | Metrics]")


Sha256 = Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]


class RunRecord(_Record):
    verdict: str = Field(max_length=1000)
    metrics: Metrics
    record_sha256: Sha256 | None = None


class CriterionRecord(_Record):
    expr: str = Field(max_length=2000)
    why: str = ""
    xfail: str | None = Field(default=None, max_length=2000)


class CardRecord(_Record):
    id: CardId
    title: str = ""
    source: str = ""
    card_sha256: str = ""
    seed: int | None = None
    runs: dict[ControllerName, RunRecord]
    criteria: list[CriterionRecord] = []


class Tolerance(_Record):
    rel: float = Field(default=0.0, ge=0.0)
    abs: float = Field(default=0.0, ge=0.0)


class Tolerances(_Record):
    default: Tolerance = Tolerance()
    groups: dict[str, Tolerance] = {}


class ResultSetFile(_Record):
    """Schema of results.json (`results_to_json`) and of golden files (`make_golden`)."""

    format: Literal[RESULTS_FORMAT, GOLDEN_FORMAT]
    cards: list[CardRecord]
    tolerances: Tolerances | None = None
    runs_not_reported: list[str] = []
    sha256: Sha256 | None = None


def load_results_json(path: str | Path) -> dict:
    """The result-set JSON of a results folder (its results.json) or of a JSON file (a
    result set or a golden), checked against `ResultSetFile`."""
    path = Path(path)
    if path.is_dir():
        path = path / "results.json"
    return read_json_file(path, "result set", ResultSetFile)


def load_result_set(path: str | Path) -> tuple[dict, Path | None]:
    """(result-set JSON, its results folder or None): of a results folder or its
    results.json, every run it lists verified first (`verify_result_set`); any other JSON
    file is taken as it is (no run files to check)."""
    path = Path(path)
    data = load_results_json(path)
    if not (path.is_dir() or path.name == record.RESULTS_FILE):
        return data, None
    folder = path if path.is_dir() else path.parent
    own = data.get("sha256")
    if own is None or own != result_set_sha256(data):
        raise HarnessError(f"result set {folder / record.RESULTS_FILE} "
                           + ("has no digest of its own (written by an older harness, or "
                              "altered)" if own is None else
                              "does not match its digest: edited after it was written"))
    verify_result_set(folder, data)
    return data, folder


def result_set_sha256(data: Mapping) -> str:
    """SHA-256 of a result-set JSON's content (everything but its own `sha256`) as
    canonical JSON (sorted keys, no spaces): results.json keeps it, so a rewritten
    criterion, verdict, metric or a run dropped from the file is seen."""
    body = {k: v for k, v in data.items() if k != "sha256"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def verify_result_set(folder: str | Path, data: Mapping) -> None:
    """Check every run the result-set JSON `data` lists against its run folder in `folder`:
    its files against its manifest's hashes (`record.read_run`), the whole record against
    its digest in `data` (`record.record_sha256`), its verdict, metrics, card hash and seed
    against the run's own; and that `folder` holds no run `data` neither lists nor declares
    in `runs_not_reported` (a run dropped from the set). HarnessError naming the first run
    that does not match."""
    try:
        runs = [(c, name, run) for c in data["cards"] for name, run in c["runs"].items()]
        listed = {f"{c['id']}/{name}" for c, name, _ in runs}
        declared = set(data.get("runs_not_reported", []))
        for run_id in record.recorded_runs(folder):
            if run_id not in listed | declared:
                raise HarnessError(f"run {run_id} in {folder} is not in "
                                   f"{record.RESULTS_FILE}: a run was dropped from the set")
        for card, name, run in runs:
            card_id = card["id"]
            run_folder = record.run_dir(folder, str(card_id), str(name))
            if not (run_folder / record.MANIFEST_FILE).exists():  # (a FIFO: read_run says)
                raise HarnessError(f"run {card_id}/{name} of {folder} has no "
                                   f"{record.MANIFEST_FILE}: the result set is incomplete")
            manifest, _ = record.read_run(run_folder)
            if manifest.get("verdict") != run["verdict"]:
                raise HarnessError(f"run {card_id}/{name}: verdict {run['verdict']!r} in "
                                   f"{record.RESULTS_FILE}, {manifest.get('verdict')!r} in its "
                                   f"manifest")
            for key in ("card_sha256", "seed"):
                if key in card and manifest.get(key) != card[key]:
                    raise HarnessError(f"run {card_id}/{name}: {key} {manifest.get(key)!r} in "
                                       f"its manifest, {card[key]!r} in "
                                       f"{record.RESULTS_FILE}")
            digest = run.get("record_sha256")
            if digest is None:
                raise HarnessError(f"run {card_id}/{name}: {record.RESULTS_FILE} holds no "
                                   f"digest of its record (written by an older harness, or "
                                   f"altered)")
            if digest != record.record_sha256(run_folder):
                raise HarnessError(f"run {card_id}/{name}: its manifest or a file it lists "
                                   f"does not match the record digest in "
                                   f"{record.RESULTS_FILE} (altered after the run)")
            if "metrics.json" in manifest.get("files", {}):
                own = read_json_file(run_folder / "metrics.json", "run metrics", non_finite=True)
                own = jsonio.json_safe({k: v for k, v in own.items() if k != "verdict"})
                if own != run["metrics"]:
                    raise HarnessError(f"run {card_id}/{name}: metrics in "
                                       f"{record.RESULTS_FILE} differ from the run's "
                                       f"metrics.json")
    except (KeyError, TypeError, AttributeError) as exc:
        raise HarnessError(f"not a result set: missing or malformed field {exc}") from None


# ----- tables ------------------------------------------------------------------------------

def _table_paths(runs: Mapping[str, Mapping]) -> list[str]:
    """Metric rows of a card table, in a reading order; per-segment surface rows omitted."""
    seen: dict[str, None] = {}
    for m in runs.values():
        for path in flatten(m):
            parts = path.split(".")
            if parts[0] in SURFACE_METRIC_GROUPS and parts[1] not in SURFACE_GROUPS:
                continue
            seen.setdefault(path)
    order = ["verdict", "flown_s", *(f"{g}.{a}" for g in PER_AXIS_GROUPS for a in AXES)]
    head = [p for p in order if p in seen]
    return head + [p for p in seen if p not in head]


def fmt(value) -> str:
    """Table cell text: 4 significant digits, '-' for no value."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def ratio(a, b) -> float | None:
    """a / b for numbers with b != 0, else None."""
    if isinstance(a, bool) or isinstance(b, bool):
        return None
    if not isinstance(a, (int, float)) or not isinstance(b, (int, float)) or b == 0:
        return None
    if not (math.isfinite(a) and math.isfinite(b)):
        return None
    return a / b


def card_table(result: CardResult) -> tuple[list[str], list[list]]:
    """Header and rows (raw values) of a card's table: metric | unit | controllers | ratios."""
    names = result.controllers
    ref, others = names[0], names[1:]
    flat = {n: flatten(result.runs[n]) for n in names}
    header = ["metric", "unit", *names, *(f"{o}/{ref}" for o in others)]
    rows = []
    for path in _table_paths(result.runs):
        values = [flat[n].get(path) for n in names]
        if all(v is None for v in values):
            continue
        ratios = [ratio(flat[o].get(path), flat[ref].get(path)) for o in others]
        rows.append([path, metric_unit(path) or "", *values, *ratios])
    return header, rows


# Summary columns: RMS rate error against the pilot command and against the reference model.
ERROR_LABELS = {"rms": "rms_error", "rms_ref": "rms_ref_error"}


def summary_table(results: Sequence[CardResult]) -> tuple[list[str], list[list]]:
    """Header and rows of the suite summary: one row per card, the RMS rate-error ratios
    against the pilot command (``rms``) and against the reference model (``rms_ref``)."""
    controllers: list[str] = []
    pairs: list[tuple[str, str]] = []
    for r in results:
        for n in r.controllers:
            if n not in controllers:
                controllers.append(n)
        for o in r.controllers[1:]:
            if (o, r.controllers[0]) not in pairs:
                pairs.append((o, r.controllers[0]))
    header = ["card", *(f"{n} verdict" for n in controllers),
              *(f"{o}/{ref} {label} {a}" for o, ref in pairs for label in ERROR_LABELS
                for a in AXES), "criteria"]
    rows = []
    for r in results:
        row: list = [r.card_id]
        row += [r.runs[n].get("verdict") if n in r.runs else None for n in controllers]
        for o, ref in pairs:
            for metric in ERROR_LABELS.values():
                for a in AXES:
                    if o in r.runs and ref in r.runs:
                        row.append(ratio(r.runs[o].get(metric, {}).get(a),
                                         r.runs[ref].get(metric, {}).get(a)))
                    else:
                        row.append(None)
        row.append(_criteria_cell(r) if r.criteria else "none")
        rows.append(row)
    return header, rows


def _criteria_cell(r: CardResult) -> str:
    """'PASS 2/3 (1 xfailed)': the card's outcome, the criteria that held of all, and the
    expected failures (XFAIL, and XPASS, which fails the card)."""
    marked = [c["outcome"] for c in r.criteria if c["outcome"] in (XFAILED, XPASSED)]
    held = sum(c["passed"] for c in r.criteria)
    return (f"{'PASS' if r.passed else 'FAIL'} {held}/{len(r.criteria)}"
            + (f" ({tally(marked)})" if marked else ""))


def markdown_table(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    """GitHub-flavoured Markdown table; numbers right-aligned."""
    cells = [[fmt(v) for v in row] for row in rows]
    widths = [max(len(h), *(len(c[i]) for c in cells)) if cells else len(h)
              for i, h in enumerate(header)]
    numeric = [i > 0 for i in range(len(header))]  # first column labels, the rest values

    def line(items):
        return "| " + " | ".join(s.rjust(w) if num else s.ljust(w)
                                 for s, w, num in zip(items, widths, numeric, strict=True)) + " |"

    sep = "|" + "|".join(("-" * (w + 1) + ":") if num else ("-" * (w + 2))
                         for w, num in zip(widths, numeric, strict=True)) + "|"
    return "\n".join([line(header), sep, *(line(c) for c in cells)])


def write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence]) -> None:
    """CSV with raw values (empty cell for no value), written atomically."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            w.writerow(["" if v is None else v for v in row])


def card_markdown(result: CardResult) -> str:
    """A card's section: title, criteria outcomes and its metrics table."""
    lines = [f"## {result.card_id}: {result.title}", ""]
    if result.source:
        lines += [f"Source: {result.source}", ""]
    for c in result.criteria:
        lines.append(f"- **{MARKS[c['outcome']]}** `{c['expr']}` ({c['why']})"
                     f"{': ' + c['detail'] if c['detail'] else ''}{_expected(c)}")
    if result.criteria:
        lines.append("")
    lines.append(markdown_table(*card_table(result)))
    return "\n".join(lines) + "\n"


def _expected(c: Mapping) -> str:
    """'; expected to fail: REASON' for a criterion marked xfail, else ''."""
    return f"; expected to fail: {c['xfail']}" if c.get("xfail") else ""


def criteria_lines(results: Sequence[CardResult]) -> list[str]:
    """What `harness run` prints below its table, as pytest -ra does: one line per criterion
    that did not plainly pass (FAIL, XFAIL with its reason, XPASS), then the tally."""
    lines = [f"{MARKS[c['outcome']]} {r.card_id}: {c['expr']}"
             + (f": {c['xfail']}" if c["outcome"] == XFAILED else
                f" ({c['detail']}){_expected(c)}")
             for r in results for c in r.criteria if c["outcome"] != PASSED]
    return [*lines, "pass criteria: " + tally(c["outcome"] for r in results for c in r.criteria)]


INCOMPLETE_MARK = " (ko)"
INCOMPLETE_NOTE = "(ko): a run of the pair did not complete (knock-it-off); not comparable."


def _marked_summary(results: Sequence[CardResult]) -> tuple[list[str], list[list]]:
    """The summary with ratio cells marked where a run of the pair did not complete."""
    header, rows = summary_table(results)
    out = []
    for r, row in zip(results, rows, strict=True):
        row = list(row)
        for i, name in enumerate(header):
            if "/" not in name or row[i] is None:
                continue
            pair = name.split(" ")[0].split("/")
            if any(r.runs.get(n, {}).get("verdict", "completed") != "completed" for n in pair):
                row[i] = fmt(row[i]) + INCOMPLETE_MARK
        out.append(row)
    return header, out


def summary_markdown(results: Sequence[CardResult]) -> str:
    """The suite summary table (what `harness run` prints)."""
    header, rows = _marked_summary(results)
    note = f"\n{INCOMPLETE_NOTE}\n" if any(
        isinstance(v, str) and v.endswith(INCOMPLETE_MARK) for row in rows for v in row) else ""
    return markdown_table(header, rows) + "\n" + note


# ----- plots and HTML ----------------------------------------------------------------------

def four_panel_figure(histories: Mapping[str, pd.DataFrame], title: str = ""):
    """The seed's figure layout (a matplotlib Figure): rows = controllers, columns = roll /
    pitch rate, each column on one y scale so the controllers compare at a glance."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(histories)
    fig, axes = plt.subplots(len(names), 2, figsize=(10, 2.6 * len(names)), squeeze=False,
                             sharex=True, sharey="col")
    for i, name in enumerate(names):
        df = histories[name]
        for j, (axis, label) in enumerate((("p", "roll rate"), ("q", "pitch rate"))):
            ax = axes[i][j]
            ax.plot(df["t"], df[f"{axis}_cmd"] * RAD2DEG, "r--", lw=1.2, label="command")
            ax.plot(df["t"], df[axis] * RAD2DEG, "b-", lw=1.0, label="response")
            ax.set_title(f"{name}: {label}", fontsize=10)
            ax.set_ylabel(f"{axis} (deg/s)")
            ax.grid(True, alpha=0.3)
            if i == len(names) - 1:
                ax.set_xlabel("time (s)")
    axes[0][0].legend(loc="upper right", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


def four_panel_png(histories: Mapping[str, pd.DataFrame], title: str = "") -> bytes:
    """`four_panel_figure` as PNG bytes."""
    import matplotlib.pyplot as plt

    fig = four_panel_figure(histories, title)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def _html_table(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(fmt(v))}</td>" for v in row) + "</tr>"
                   for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def html_report(results: Sequence[CardResult], title: str = "Flight test results") -> str:
    """Self-contained HTML: summary, then per card criteria, table and four-panel plot."""
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
             "</title><style>body{font-family:sans-serif;margin:2em}table{border-collapse:"
             "collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:2px 8px;text-align:"
             "right}td:first-child,th:first-child{text-align:left}.passed{color:#060}.failed,"
             ".xpassed{color:#a00}.xfailed{color:#777}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>",
             _html_table(*_marked_summary(results)), f"<p>{html.escape(INCOMPLETE_NOTE)}</p>"]
    for r in results:
        parts.append(f"<h2 id='{html.escape(r.card_id)}'>{html.escape(r.card_id)}: "
                     f"{html.escape(r.title)}</h2>")
        if r.source:
            parts.append(f"<p>Source: {html.escape(r.source)}</p>")
        items = "".join(
            f"<li class='{c['outcome']}'>"
            f"<b>{MARKS[c['outcome']]}</b> <code>{html.escape(c['expr'])}</code> "
            f"({html.escape(c['why'])}) "
            f"{html.escape(c['detail'] + _expected(c))}</li>" for c in r.criteria)
        parts.append(f"<ul>{items}</ul>")
        plotted = {n: r.histories[n] for n in r.controllers if n in r.histories}
        if plotted:
            png = base64.b64encode(four_panel_png(plotted, r.card_id)).decode()
            parts.append(f"<img alt='{html.escape(r.card_id)} roll and pitch rate' "
                         f"src='data:image/png;base64,{png}'>")
        parts.append(_html_table(*card_table(r)))
    parts.append("</body></html>")
    return "\n".join(parts)


def write_reports(results: Sequence[CardResult], out_dir: str | Path,
                  title: str = "Flight test results") -> list[Path]:
    """Write summary.md/.csv, report.html, <card-id>/card.md/.csv and last results.json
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


# ----- goldens -----------------------------------------------------------------------------

DEFAULT_TOLERANCES: dict = {
    # |value - golden| <= abs + rel * |golden|, per metric group (first path element,
    # or the error group for windows.*); units of the metric (deg/s, s).
    "default": {"rel": 0.05, "abs": 0.05},
    "groups": {
        "recovery_time_s": {"rel": 0.10, "abs": 0.25},
        "saturated_s": {"rel": 0.10, "abs": 0.05},
        "rate_saturated_s": {"rel": 0.10, "abs": 0.05},
        "flown_s": {"rel": 0.0, "abs": 1e-6},
    },
}


def make_golden(results: Mapping, tolerances: Mapping | None = None) -> dict:
    """Golden file content from a result-set JSON (keeps only ids, verdicts and metrics)."""
    cards = [{"id": c["id"], "card_sha256": c.get("card_sha256", ""),
              "runs": {n: {"verdict": r["verdict"], "metrics": r["metrics"]}
                       for n, r in c["runs"].items()}}
             for c in results["cards"]]
    return jsonio.json_safe({"format": GOLDEN_FORMAT,
                             "tolerances": dict(tolerances or DEFAULT_TOLERANCES),
                             "cards": cards})


def _tolerance(tolerances: Mapping, path: str) -> tuple[float, float]:
    parts = path.split(".")
    group = parts[2] if parts[0] == "windows" and len(parts) > 2 else parts[0]
    t = {**tolerances.get("default", {}), **tolerances.get("groups", {}).get(group, {})}
    return float(t.get("rel", 0.0)), float(t.get("abs", 0.0))


@dataclass
class CheckCase:
    """One JUnit test case: a card's run compared with its golden, named ``card-id/run``, or
    a pass criterion, ``card-id: expr``; `time_s` the run's flown sim time (s, its
    ``flown_s``; 0 for a criterion), so the XML is the same for the same results."""

    classname: str
    name: str
    failures: list[str] = field(default_factory=list)
    compared: int = 0
    skipped: str = ""  # why it was not checked (e.g. the card is not in the golden)
    skip_type: str = ""  # "pytest.xfail" for an expected failure, as pytest writes it
    failure_type: str = "MetricOutOfTolerance"
    time_s: float = 0.0


def check_against_golden(results: Mapping, golden: Mapping,
                         with_criteria: bool = False) -> list[CheckCase]:
    """Compare every golden card/run/metric with the result set, within the tolerances."""
    if golden.get("format") != GOLDEN_FORMAT:
        raise HarnessError(f"golden file has format {golden.get('format')!r}, "
                           f"expected {GOLDEN_FORMAT!r}")
    tolerances = golden.get("tolerances", DEFAULT_TOLERANCES)
    by_id = {c["id"]: c for c in results.get("cards", [])}
    cases: list[CheckCase] = []
    for gcard in golden["cards"]:
        card = by_id.get(gcard["id"])
        for name, grun in gcard["runs"].items():
            case = CheckCase(f"golden.{gcard['id']}", f"{gcard['id']}/{name}")
            cases.append(case)
            run = (card or {}).get("runs", {}).get(name)
            if run is None:
                case.failures.append(f"no run {gcard['id']}/{name} in the results")
                continue
            case.time_s = _flown_s(run)
            if run["verdict"] != grun["verdict"]:
                case.failures.append(f"verdict {run['verdict']!r}, golden {grun['verdict']!r}")
            got = flatten(run["metrics"])
            for path, want in flatten(grun["metrics"]).items():
                case.compared += 1
                have = got.get(path)
                if want is None or have is None or isinstance(want, str):
                    if have != want:
                        case.failures.append(f"{path}: {fmt(have)}, golden {fmt(want)}")
                    continue
                rel, tol_abs = _tolerance(tolerances, path)
                allowed = tol_abs + rel * abs(want)
                if not abs(have - want) <= allowed:
                    case.failures.append(f"{path}: {have:.6g}, golden {want:.6g} "
                                         f"(|diff| {abs(have - want):.3g} > {allowed:.3g})")
    golden_ids = {c["id"] for c in golden["cards"]}
    for card in results.get("cards", []):
        if card["id"] not in golden_ids:
            for name, run in card.get("runs", {}).items():
                cases.append(CheckCase(f"golden.{card['id']}", f"{card['id']}/{name}",
                                       skipped="card not in the golden (not checked)",
                                       time_s=_flown_s(run)))
    if with_criteria:
        cases += [_criterion_case(r.card_id, c) for r in results_from_json(results)
                  for c in r.criteria]
    return cases


def _flown_s(run: Mapping) -> float:
    flown = run.get("metrics", {}).get("flown_s")
    return float(flown) if isinstance(flown, (int, float)) and math.isfinite(flown) else 0.0


def _criterion_case(card_id: str, c: Mapping) -> CheckCase:
    """A criterion as pytest reports a test: XFAIL skipped with its reason, XPASS failed."""
    case = CheckCase(f"criteria.{card_id}", f"{card_id}: {c['expr']}",
                     failure_type="CriterionFailed")
    if c["outcome"] == XFAILED:
        case.skipped, case.skip_type = c["xfail"], "pytest.xfail"
    elif c["outcome"] == XPASSED:
        case.failures.append(f"[XPASS(strict)] {c['xfail']} ({c['detail']})")
        case.failure_type = "XPASS(strict)"
    elif c["outcome"] == FAILED:
        case.failures.append(f"criterion failed: {c['detail']} ({c['why']})")
    return case


def junit_xml(cases: Sequence[CheckCase], suite: str = "harness-check") -> str:
    """JUnit XML (one testsuite) for the check cases."""
    failures = sum(bool(c.failures) for c in cases)
    skipped = sum(bool(c.skipped) for c in cases)
    total = f"{sum(c.time_s for c in cases):.3f}"
    root = ET.Element("testsuites", name=suite, tests=str(len(cases)), failures=str(failures),
                      time=total)
    ts = ET.SubElement(root, "testsuite", name=suite, tests=str(len(cases)),
                       failures=str(failures), errors="0", skipped=str(skipped), time=total)
    for c in cases:
        tc = ET.SubElement(ts, "testcase", classname=c.classname, name=c.name,
                           time=f"{c.time_s:.3f}")
        if c.skipped:
            ET.SubElement(tc, "skipped", message=c.skipped,
                          **({"type": c.skip_type} if c.skip_type else {}))
        elif c.failures:
            f = ET.SubElement(tc, "failure", message=c.failures[0], type=c.failure_type)
            f.text = "\n".join(c.failures)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def compare_results(a: Mapping, b: Mapping) -> tuple[list[str], list[list]]:
    """Rows (card, controller, metric, A, B, B/A) of every numeric metric differing."""
    header = ["card", "controller", "metric", "unit", "A", "B", "B/A"]
    rows = []
    b_cards = {c["id"]: c for c in b.get("cards", [])}
    for ca in a.get("cards", []):
        cb = b_cards.get(ca["id"])
        for name, ra in ca["runs"].items():
            rb = (cb or {}).get("runs", {}).get(name)
            if rb is None:
                rows.append([ca["id"], name, "(run)", "", "present", "missing", None])
                continue
            if ra["verdict"] != rb["verdict"]:
                rows.append([ca["id"], name, "verdict", "", ra["verdict"], rb["verdict"], None])
            fa, fb = flatten(ra["metrics"]), flatten(rb["metrics"])
            for path in fa:
                if fa[path] != fb.get(path):
                    rows.append([ca["id"], name, path, metric_unit(path) or "", fa[path],
                                 fb.get(path), ratio(fb.get(path), fa[path])])
    return header, rows
