"""A study's results and reports: per grid point the flights' RMS error ratios to the
reference, the flown delay margins and the cards' criteria (`assemble`); the study's JSON
(`points_json`, `criteria_json`), its table (Markdown or CSV), its plot of improvement
against the flown delay margin, and the HTML report (`write_reports`).
"""

from __future__ import annotations

import base64
import io
from collections.abc import Mapping, Sequence
from pathlib import Path

from harness.core import jsonio
from harness.flight.closed_loop import COMPLETED

AXES = ("p", "q", "r")


def _axes(values: Mapping | None) -> dict[str, float | None]:
    return {a: (values or {}).get(a) for a in AXES}


def _ratios(run: Mapping, ref: Mapping, metric: str) -> dict[str, float | None] | None:
    """Per axis run / ref of `metric`, None when either run did not complete."""
    from harness.results.tables import ratio

    if run.get("verdict") != COMPLETED or ref.get("verdict") != COMPLETED:
        return None
    return {a: ratio(run.get(metric, {}).get(a), ref.get(metric, {}).get(a)) for a in AXES}


def assemble(points: Sequence[Mapping[str, float]], flights: Sequence[Mapping[str, tuple]],
             margins: Sequence[Mapping[str, str]], rows: Mapping[str, dict],
             reference: str) -> list[dict]:
    """Per point: {values, delay_margin_s, cards, criteria}. `flights[i]` maps card id to
    (card, {controller: task key}) of point i, `margins[i]` controller to task key; `rows`
    holds the stored results by key (a missing one: its task failed)."""
    out = []
    for point, cards, margin_keys in zip(points, flights, margins, strict=True):
        delay = {}
        for ctrl, key in margin_keys.items():
            m = rows.get(key, {}).get("margin")
            delay[ctrl] = m["delay_margin_s"] if m and m["stable_at_zero"] else None
        per_card, criteria = {}, {}
        for card_id, (card, keys) in cards.items():
            runs = {c: rows[k]["metrics"] for c, k in keys.items() if k in rows}
            ref = runs.get(reference, {})
            per_card[card_id] = {
                c: {"verdict": m["verdict"], "rms_error": _axes(m.get("rms_error")),
                    "ratio": None if c == reference else _ratios(m, ref, "rms_error"),
                    "ref_ratio": None if c == reference else _ratios(m, ref, "rms_ref_error")}
                for c, m in runs.items()}
            if len(runs) == len(keys):
                criteria[card_id] = [{"expr": r.text, "why": pc.why, "passed": r.passed,
                                      "detail": r.detail}
                                     for pc in card.pass_criteria
                                     for r in (pc.criterion.evaluate(runs),)]
        out.append({"values": dict(point), "delay_margin_s": delay, "cards": per_card,
                    "criteria": criteria})
    return out


def criteria_json(points: Sequence[dict]) -> dict:
    """Each point's values and every card's pass criteria judged on its runs (criteria.json;
    a card missing a run has none)."""
    return jsonio.json_safe({"points": [{"values": p["values"], "criteria": p["criteria"]}
                                        for p in points]})


def points_json(points: Sequence[dict]) -> dict:
    """The `harness study --json` object (rates in deg/s; a delay margin is null when the
    controller is unstable without added delay, a ratio null when a run of the pair did not
    complete)."""
    keep = ("values", "delay_margin_s", "cards")
    return jsonio.json_safe({"points": [{k: p[k] for k in keep} for p in points]})


def _fmt(v: float | None, digits: int = 2) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def table(points: Sequence[dict], reference: str, markdown: bool) -> tuple[list[str], list[list]]:
    """Header and rows, one per grid point: values, flown delay margins, and per card and
    controller (not the reference) the RMS error ratios to the reference (Markdown: p / q / r
    against the command in one cell, or the verdict of a run that did not complete, and the
    cards' criteria passed in one cell; CSV: every number in its own column)."""
    names = list(points[0]["values"]) if points else []
    margin_ctrls = list(dict.fromkeys(c for p in points for c in p["delay_margin_s"]))
    pairs = list(dict.fromkeys((card, c) for p in points for card, runs in p["cards"].items()
                               for c in runs if c != reference))
    card_ids = list(dict.fromkeys(card for card, _ in pairs))
    header = [*names, *(f"margin {c} (s)" for c in margin_ctrls)]
    if markdown:
        one = len({c for _, c in pairs}) == 1
        header += [f"{card} p / q / r" if one else f"{card} {c} p / q / r" for card, c in pairs]
        header.append("criteria passed per card")
    else:
        header += [f"{card}.{c}.{k}" for card, c in pairs
                   for k in ("verdict", *(f"{m}.{a}" for m in ("ratio", "ref_ratio",
                                                                "rms_error") for a in AXES))]
        header += [f"{card}.criteria_{k}" for card in card_ids for k in ("passed", "total")]
    rows = []
    for p in points:
        row: list = [p["values"][n] for n in names]
        row += [p["delay_margin_s"].get(c) for c in margin_ctrls]
        for card, c in pairs:
            run = p["cards"].get(card, {}).get(c)
            if markdown:
                if run is None:
                    row.append("(failed)")
                elif run["ratio"] is None:
                    row.append(run["verdict"])
                else:
                    row.append(" / ".join(_fmt(run["ratio"][a]) for a in AXES))
            else:
                run = run or {}
                row.append(run.get("verdict"))
                row += [(run.get(m) or {}).get(a) for m in ("ratio", "ref_ratio", "rms_error")
                        for a in AXES]
        passed = []
        for card in card_ids:
            crit = p["criteria"].get(card)
            n_pass = None if crit is None else sum(c["passed"] for c in crit)
            passed.append("-" if crit is None else f"{n_pass}/{len(crit)}" if crit else "none")
            if not markdown:
                row += [n_pass, None if crit is None else len(crit)]
        if markdown:
            row.append(" ".join(passed))
        rows.append(row)
    return header, rows


def plot_png(points: Sequence[dict], reference: str, title: str) -> bytes:
    """Improvement (RMS error ratio to the reference, against the command) against the flown
    delay margin, one subplot per axis, one curve per card and varied controller, the
    reference's margin marked; without margins, against the first varied value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = next(iter(points[0]["values"]))
    ctrls = list(dict.fromkeys(c for p in points for c in p["delay_margin_s"]
                               if c != reference))
    with_margin = bool(ctrls)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), sharey=True)
    curves = list(dict.fromkeys((card, c) for p in points for card, runs in p["cards"].items()
                                for c in runs if c != reference
                                and (not with_margin or c in ctrls)))
    for ax, axis in zip(axes, AXES, strict=True):
        for card, c in curves:
            xs, ys, labels = [], [], []
            for p in points:
                run = p["cards"].get(card, {}).get(c)
                x = p["delay_margin_s"].get(c) if with_margin else p["values"][first]
                y = (run or {}).get("ratio") and run["ratio"][axis]
                if x is not None and y is not None:
                    xs.append(x)
                    ys.append(y)
                    labels.append(f"{p['values'][first]:.3g}")
            if not xs:
                continue
            line, = ax.plot(xs, ys, "o-", ms=4, label=f"{card} {c}" if len(ctrls) > 1
                            else card)
            if (card, c) == curves[0]:
                for x, y, text in zip(xs, ys, labels, strict=True):
                    ax.annotate(text, (x, y), textcoords="offset points", xytext=(3, 4),
                                fontsize=7, color=line.get_color())
        ref_margin = next((p["delay_margin_s"].get(reference) for p in points
                           if p["delay_margin_s"].get(reference) is not None), None)
        if ref_margin is not None and with_margin:
            ax.axvline(ref_margin, color="k", ls="--", lw=1)
            ax.set_xlim(right=max(ax.get_xlim()[1], 1.05 * ref_margin))
            ax.text(ref_margin, ax.get_ylim()[0], f"{reference} {ref_margin:.3f} s ",
                    va="bottom", ha="right", rotation=90, fontsize=8)
        ax.axhline(1.0, color="0.6", lw=0.8)
        ax.axhline(0.5, color="0.6", lw=0.8, ls=":")
        ax.set_title(f"{axis} rate: RMS error / {reference}'s")
        if with_margin:
            ax.set_xlabel(f"flown time-delay margin (s) of {', '.join(ctrls)}")
        else:
            ax.set_xlabel(first)
            xs = [p["values"][first] for p in points]
            if min(xs) > 0 and max(xs) >= 10 * min(xs):
                ax.set_xscale("log")
    axes[0].set_ylabel("ratio (< 1: better; dotted: 0.5, a factor of 2)")
    axes[0].legend(fontsize=7)
    fig.suptitle(title + (f" (labels: {first})" if with_margin else ""))
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, dpi=100, format="png")
    plt.close(fig)
    return buf.getvalue()


def html_report(title: str, command: str, header: list[str], rows: list[list],
                png: bytes) -> str:
    """Self-contained HTML: the command, the table and the plot."""
    import html

    from harness.results.tables import html_table

    img = base64.b64encode(png).decode()
    return "\n".join([
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
        "</title><style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;"
        "margin:1em 0}td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}"
        "</style></head><body>", f"<h1>{html.escape(title)}</h1>",
        f"<p><code>{html.escape(command)}</code></p>",
        f"<img alt='improvement against flown delay margin' src='data:image/png;base64,{img}'>",
        html_table(header, rows), "<p>Ratios: RMS rate error (deg/s) of the controller over "
        "the reference's on the same card, against the pilot command; '-' where a run did "
        "not complete.</p></body></html>"])


def write_reports(points: Sequence[dict], folder: Path, reference: str, title: str,
                  command: str) -> dict[str, Path]:
    """study.json, criteria.json, table.md, table.csv, study.png and report.html in
    `folder`; their paths."""
    import csv

    from harness.core.files import atomic_path, write_text
    from harness.results.tables import markdown_table

    folder = Path(folder)
    paths = {"json": folder / "study.json", "criteria": folder / "criteria.json",
             "markdown": folder / "table.md",
             "csv": folder / "table.csv", "plot": folder / "study.png",
             "html": folder / "report.html"}
    write_text(paths["json"], jsonio.dumps(points_json(points), indent=1) + "\n")
    write_text(paths["criteria"], jsonio.dumps(criteria_json(points), indent=1) + "\n")
    header, rows = table(points, reference, markdown=True)
    write_text(paths["markdown"], markdown_table(header, rows) + "\n")
    csv_header, csv_rows = table(points, reference, markdown=False)
    with atomic_path(paths["csv"]) as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(csv_header)
        writer.writerows([["" if v is None else v for v in r] for r in csv_rows])
    png = plot_png(points, reference, title)
    with atomic_path(paths["plot"]) as tmp:
        Path(tmp).write_bytes(png)
    write_text(paths["html"], html_report(title, command, header, rows, png))
    return paths
