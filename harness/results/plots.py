"""Plots of a result set and the HTML page that shows them: per card its runs overlaid (p, q,
r, attitude and surface positions; the pilot command and each run's reference model; the
fault, latency and input windows shaded), as PNG and SVG, and the self-contained HTML report
(the summary linked to the cards, then per card its oscillation flag, criteria, key ratios,
plot and its metrics collapsed).
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Mapping, Sequence

import pandas as pd

from harness.aircraft.surfaces import SURFACE_GROUPS
from harness.cards.criteria import MARKS
from harness.cards.metric_names import AXES
from harness.results.result_set import CardResult
from harness.results.tables import (
    INCOMPLETE_NOTE,
    card_table,
    html_table,
    key_ratios,
    marked_summary,
    oscillation_cell,
    xfail_note,
)

RAD2DEG = 180.0 / math.pi


COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink")
# shading of the overlay: (column, colour, label), a window where the column is non-zero
WINDOWS = (("fault_active", "tab:red", "fault"), ("fault_latency_max_s", "gold", "latency"))
INPUT_SHADE = ("tab:green", "input")  # where a pilot rate command is non-zero


def _spans(t, on) -> list[tuple[float, float]]:
    """[(start, end)] (s) of the runs of True in `on` over times `t`."""
    spans, start = [], None
    for ti, flag in zip(t, on, strict=True):
        if flag and start is None:
            start = ti
        elif not flag and start is not None:
            spans.append((start, ti))
            start = None
    if start is not None:
        spans.append((start, t[-1]))
    return spans


def _surfaces_deg(df: pd.DataFrame) -> dict[str, pd.Series]:
    """Elevator (mean of the four), aileron ((left - right) / 2) and rudder (mean) positions
    (deg), from ``<seg>_pos`` (``<seg>_cmd`` where no position is recorded)."""
    def pos(seg):
        return df[f"{seg}_pos"] if f"{seg}_pos" in df else df[f"{seg}_cmd"]

    g = SURFACE_GROUPS
    return {"elevator": sum(pos(s) for s in g["elevator"]) / 4 * RAD2DEG,
            "aileron": (pos(g["aileron"][0]) - pos(g["aileron"][1])) / 2 * RAD2DEG,
            "rudder": sum(pos(s) for s in g["rudder"]) / 2 * RAD2DEG}


def overlay_figure(histories: Mapping[str, pd.DataFrame], title: str = ""):
    """A card's runs overlaid (a matplotlib Figure): p, q, r left; bank and pitch attitude,
    elevator, aileron and rudder right; each controller in its colour, the pilot command
    dashed black, each controller's reference model dotted in its colour; the fault, latency
    and input windows of the first run shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 2, figsize=(12, 7.2), sharex=True, squeeze=False)
    first = next(iter(histories.values()))
    t0 = first["t"].to_numpy()
    shades = [(col, color, label) for col, color, label in WINDOWS
              if col in first and (first[col] != 0).any()]
    inputs = sum((first[f"{a}_cmd"].abs() > 1e-9) for a in AXES) > 0
    for ax in axes.flat:
        # fault and latency windows as bands along the top (a fault held to the end would
        # tint the whole panel), the input events over the full height
        for k, (col, color, _) in enumerate(shades):
            for a, b in _spans(t0, (first[col].to_numpy() != 0)):
                ax.axvspan(a, b, ymin=0.95 - 0.05 * k, ymax=1.0 - 0.05 * k, color=color,
                           alpha=0.6, lw=0)
        for a, b in _spans(t0, inputs.to_numpy()):
            ax.axvspan(a, b, color=INPUT_SHADE[0], alpha=0.12, lw=0)
        ax.grid(True, alpha=0.3)
    for row, (axis, label) in enumerate((("p", "roll rate"), ("q", "pitch rate"),
                                         ("r", "yaw rate"))):
        ax = axes[row][0]
        ax.plot(t0, first[f"{axis}_cmd"] * RAD2DEG, "k--", lw=1.0, label="command")
        for i, (name, df) in enumerate(histories.items()):
            color = COLORS[i % len(COLORS)]
            if f"{axis}_ref" in df:
                ax.plot(df["t"], df[f"{axis}_ref"] * RAD2DEG, ":", color=color, lw=1.0,
                        label=f"{name} reference")
            # the first run wider, so a second run flying almost the same stays readable
            ax.plot(df["t"], df[axis] * RAD2DEG, "-", color=color, lw=1.8 if i == 0 else 1.0,
                    label=name)
        ax.set_ylabel(f"{axis} (deg/s)")
        ax.set_title(label, fontsize=9, loc="left", y=1.0)
    right = ((("phi", "bank"), ("theta", "pitch")), (("elevator", ""),), (("aileron", ""),
                                                                          ("rudder", "")))
    titles = ("attitude: bank solid, pitch dashed", "elevator position",
              "aileron solid, rudder dashed")
    units = ("attitude (deg)", "elevator (deg)", "surface (deg)")
    for row, panels in enumerate(right):
        ax = axes[row][1]
        for i, df in enumerate(histories.values()):
            color = COLORS[i % len(COLORS)]
            surf = _surfaces_deg(df) if row else {}
            for k, (col, _) in enumerate(panels):
                y = surf[col] if row else df[col] * RAD2DEG if col in df else None
                if y is not None:
                    ax.plot(df["t"], y, "-" if k == 0 else "--", color=color,
                            lw=1.6 if i == 0 else 1.0)
        ax.set_ylabel(units[row])
        ax.set_title(titles[row], fontsize=9, loc="left", y=1.0)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    from matplotlib.patches import Patch

    handles += [Patch(color=c, alpha=0.6) for _, c, _ in shades] + [
        Patch(color=INPUT_SHADE[0], alpha=0.25)]
    labels += [f"{label} (top band)" for _, _, label in shades] + ["input event"]
    if title:
        fig.suptitle(title, fontsize=11, y=0.995, x=0.01, ha="left")
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.97),
               ncol=min(len(labels), 6), fontsize=8, frameon=False)
    # fixed margins, not tight_layout: the panels' extents are the same for every card (tick
    # labels of at most 5 characters) and tight_layout's text measuring was a third of the cost
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.07, hspace=0.3, wspace=0.16,
                        top=0.895 - 0.03 * (len(labels) > 6))
    return fig


def overlay_images(histories: Mapping[str, pd.DataFrame], title: str = "",
                   svg: bool = False) -> tuple[bytes, bytes | None]:
    """`overlay_figure` as (PNG, SVG) bytes, without time stamps (same runs, same bytes); the
    SVG only when asked (`svg`; else None): it costs as much again as the PNG."""
    import matplotlib.pyplot as plt

    fig = overlay_figure(histories, title)
    out: list[bytes | None] = []
    # the SVG's element ids from a fixed salt, not a random one
    with plt.rc_context({"svg.hashsalt": "airstar-harness"}):
        for kind, meta in (("png", {"Software": None}),
                           ("svg", {"Date": None, "Creator": None})):
            if kind == "svg" and not svg:
                out.append(None)
                continue
            buf = io.BytesIO()
            fig.savefig(buf, format=kind, dpi=90, metadata=meta)
            out.append(buf.getvalue())
    plt.close(fig)
    return out[0], out[1]


def card_plots(result: CardResult, svg: bool = False) -> tuple[bytes, bytes | None] | None:
    """The card's overlay plot as (PNG, SVG or None), kept on the result (`CardResult.plot_png`,
    ``plot_svg``): rendered already, else from its histories, with the SVG when `svg`; None
    when it has no histories and none was rendered."""
    if result.plot_png is not None and (result.plot_svg is not None or not svg):
        return result.plot_png, result.plot_svg
    plotted = {n: result.histories[n] for n in result.controllers if n in result.histories}
    if not plotted:
        return None
    result.plot_png, result.plot_svg = overlay_images(
        plotted, f"{result.card_id}: {result.title}", svg)
    return result.plot_png, result.plot_svg


CSS = ("body{font-family:sans-serif;margin:1em auto;max-width:1400px;padding:0 1em;"
       "font-size:14px}.wrap{overflow-x:auto}table{border-collapse:collapse;margin:.6em 0;"
       "font-size:12px}td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}"
       "th{background:#f4f4f4;vertical-align:bottom}td:first-child,th:first-child{text-align:"
       "left}.passed{color:#060}.failed,.xpassed{color:#a00}.xfailed{color:#777}"
       "img{max-width:100%;height:auto}.flag{background:#fde8e8;border-left:4px solid #a00;"
       "padding:.4em .8em}summary{cursor:pointer;color:#036}ul{padding-left:1.2em}")
PLOT_PNG, PLOT_SVG = "plot.png", "plot.svg"  # in each card's folder (report_folder)


def html_report(results: Sequence[CardResult], title: str = "Flight test results") -> str:
    """Self-contained HTML: the summary (each card linked to its section), then per card its
    oscillation flag, criteria, key ratios, overlay plot, identification figures and,
    collapsed, all its metrics."""
    header, rows = marked_summary(results)
    linked = [[f"<a href='#{html.escape(r.card_id)}'>{html.escape(r.card_id)}</a>", *row[1:]]
              for r, row in zip(results, rows, strict=True)]
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
             f"</title><meta name='viewport' content='width=device-width'><style>{CSS}</style>"
             f"</head><body><h1>{html.escape(title)}</h1>",
             f"<div class='wrap'>{html_table(header, linked, raw_first=True)}</div>",
             f"<p>{html.escape(INCOMPLETE_NOTE)} oscillation: a run whose rate error does not "
             f"decay (tail_rms_ratio, tail_crossings; docs/guide/reports.md), whatever the "
             f"criteria say.</p>"]
    for r in results:
        cid = html.escape(r.card_id)
        parts.append(f"<h2 id='{cid}'>{cid}: {html.escape(r.title)}</h2>")
        if r.source:
            parts.append(f"<p>Source: {html.escape(r.source)}</p>")
        flag = oscillation_cell(r)
        if flag != "none":
            parts.append(f"<p class='flag'><b>oscillation</b>: {html.escape(flag)}</p>")
        items = "".join(
            f"<li class='{c['outcome']}'>"
            f"<b>{MARKS[c['outcome']]}</b> <code>{html.escape(c['expr'])}</code> "
            f"({html.escape(c['why'])}) "
            f"{html.escape(c['detail'] + xfail_note(c))}</li>" for c in r.criteria)
        parts.append(f"<ul>{items}</ul>" if items else "<p>No pass criteria.</p>")
        if len(r.controllers) > 1:
            parts.append(f"<div class='wrap'>{html_table(*key_ratios(r))}</div>")
        plots = card_plots(r)
        if plots is not None:
            png = base64.b64encode(plots[0]).decode()
            files = [f"<a href='{cid}/{PLOT_SVG}'>SVG</a>"] if plots[1] is not None else []
            files.append(f"<a href='{cid}/{PLOT_PNG}'>PNG</a>")
            parts.append(f"<img alt='{cid}: rates, attitude and surfaces of every run' "
                         f"src='data:image/png;base64,{png}'><p>Plot files: "
                         f"{', '.join(files)}</p>")
        if r.identified:
            parts.append("<h3>Identified from the plant-input OMS</h3><p>Each run's loops as "
                         "<code>harness identify RUN</code> draws them and, for the runs "
                         "<code>harness identify RUN --sliding</code> has read, their margins "
                         "over sliding windows (docs/guide/flight-test-identification.md).</p>")
        for name, (caption, png) in r.identified.items():
            data = base64.b64encode(png).decode()
            parts.append(f"<figure><img alt='{html.escape(caption)}' "
                         f"src='data:image/png;base64,{data}'><figcaption>"
                         f"{html.escape(caption)} (<a href='{cid}/{html.escape(name)}'>"
                         f"{html.escape(name)}</a>)</figcaption></figure>")
        table = card_table(r)
        parts.append(f"<details><summary>all metrics ({len(table[1])} rows)</summary>"
                     f"<div class='wrap'>{html_table(*table)}</div></details>")
    parts.append("</body></html>")
    return "\n".join(parts)
