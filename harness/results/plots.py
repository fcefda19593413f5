"""Plots of a result set and the HTML page that shows them: the seed's four-panel figure
(Figures 56-61: roll rate left, pitch rate right, one row per controller with baseline on top;
command dashed red, response solid blue) and the self-contained HTML report (summary, then per
card its criteria, four-panel plot and table).
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Mapping, Sequence

import pandas as pd

from harness.cards.criteria import MARKS
from harness.results.result_set import CardResult
from harness.results.tables import (
    INCOMPLETE_NOTE,
    card_table,
    html_table,
    marked_summary,
    xfail_note,
)

RAD2DEG = 180.0 / math.pi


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


def card_plot_png(result: CardResult) -> bytes | None:
    """The card's four-panel plot as PNG: rendered already (`CardResult.plot_png`), else from
    its histories; None when it has none."""
    if result.plot_png is not None:
        return result.plot_png
    plotted = {n: result.histories[n] for n in result.controllers if n in result.histories}
    return four_panel_png(plotted, result.card_id) if plotted else None


def html_report(results: Sequence[CardResult], title: str = "Flight test results") -> str:
    """Self-contained HTML: summary, then per card criteria, table and four-panel plot."""
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
             "</title><style>body{font-family:sans-serif;margin:2em}table{border-collapse:"
             "collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:2px 8px;text-align:"
             "right}td:first-child,th:first-child{text-align:left}.passed{color:#060}.failed,"
             ".xpassed{color:#a00}.xfailed{color:#777}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>",
             html_table(*marked_summary(results)), f"<p>{html.escape(INCOMPLETE_NOTE)}</p>"]
    for r in results:
        parts.append(f"<h2 id='{html.escape(r.card_id)}'>{html.escape(r.card_id)}: "
                     f"{html.escape(r.title)}</h2>")
        if r.source:
            parts.append(f"<p>Source: {html.escape(r.source)}</p>")
        items = "".join(
            f"<li class='{c['outcome']}'>"
            f"<b>{MARKS[c['outcome']]}</b> <code>{html.escape(c['expr'])}</code> "
            f"({html.escape(c['why'])}) "
            f"{html.escape(c['detail'] + xfail_note(c))}</li>" for c in r.criteria)
        parts.append(f"<ul>{items}</ul>")
        plot = card_plot_png(r)
        if plot is not None:
            png = base64.b64encode(plot).decode()
            parts.append(f"<img alt='{html.escape(r.card_id)} roll and pitch rate' "
                         f"src='data:image/png;base64,{png}'>")
        parts.append(html_table(*card_table(r)))
    parts.append("</body></html>")
    return "\n".join(parts)
