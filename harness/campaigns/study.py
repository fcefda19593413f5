"""Trade studies: a grid over law parameters flown over cards, with the flown delay margin.

A study is (cards, grid, reference controller, optional delay-margin card and sweep
settings). Grid point i gives each varied controller its parameters (`Vary`): a field of its
law's `gains` (``adaptive.kappa_m``) or ``CONTROLLER.learning_rate_scale``, one factor c on
the gain set's Gamma_kappa2, kappa_12 and kappa_22 together (the knob of
`controllers.analysis.flight_gain_set`; 1 = the gain set, or the card's own overrides of
those gains, as they are). Every point's cards are then ordinary cards with explicit
`gains`, flown as `harness run` and `harness sweep` fly them (`point_card`).

Tasks are one flight of a (card, controller) or one delay-margin bisection of a controller,
each named by the SHA-256 of what determines it (model files, card file, the controller's
law, gain set and gains, the sweep settings), so a controller that is not varied (the
baseline) is flown once per card, not once per point, and re-running a study (or a larger
grid into the same folder) flies only what is missing. Results are stored as they land in
DIR/runs/<key>.json (`harness.campaigns.campaign.CampaignStore`, written atomically).
"""

from __future__ import annotations

import base64
import hashlib
import io
import itertools
import json
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import ValidationError

from harness.core import jsonio
from harness.core.errors import HarnessError, printable
from harness.core.inputfiles import MAX_MAGNITUDE
from harness.flight import design_cache
from harness.flight.closed_loop import COMPLETED

if TYPE_CHECKING:
    from harness.campaigns.delay_margin import SweepSettings
    from harness.cards.card import Card

LEARNING_RATE_SCALE = "learning_rate_scale"
# The learning rates `learning_rate_scale` multiplies (fields of controllers.design.DFMRACParams).
LEARNING_RATES = ("gamma_kappa2", "kappa12", "kappa22")
AXES = ("p", "q", "r")
# The grid's caps: a study of more points or flights is refused before anything flies.
MAX_VARY = 8
MAX_VALUES = 100
MAX_POINTS = 100
MAX_FLIGHTS = 2000  # cards x points x controllers (before the unvaried ones are shared)
MAX_VARY_CHARS = 4096
STUDY_IDENTITY = {"kind": "study", "format": 1, "transport": "in_process"}


@dataclass(frozen=True)
class Vary:
    """One `--vary CONTROLLER.PARAM=V1,V2,...`: the values of one law parameter."""

    controller: str
    param: str
    values: tuple[float, ...]

    @property
    def name(self) -> str:
        return f"{self.controller}.{self.param}"


def parse_vary(text: str) -> Vary:
    """`CONTROLLER.PARAM=V1,V2,...` -> Vary; each value a finite number within
    +-MAX_MAGNITUDE (a learning-rate scale > 0), no repeats (one-line HarnessError)."""
    shown = printable(text[:80])
    if len(text) > MAX_VARY_CHARS:
        raise HarnessError(f"--vary {shown}...: longer than {MAX_VARY_CHARS} characters")
    name, sep, values_text = text.partition("=")
    controller, dot, param = name.partition(".")
    if not sep or not dot or not controller or not param:
        raise HarnessError(f"bad --vary {shown!r}: expected CONTROLLER.PARAM=V1,V2,... "
                           f"(e.g. adaptive.learning_rate_scale=1,2,4)")
    items = [v.strip() for v in values_text.split(",")]
    if not values_text.strip() or any(not v for v in items):
        raise HarnessError(f"--vary {printable(name)}: an empty value list or value")
    if len(items) > MAX_VALUES:
        raise HarnessError(f"--vary {printable(name)}: {len(items)} values, at most "
                           f"{MAX_VALUES}")
    values = []
    for item in items:
        try:
            v = float(item)
        except ValueError:
            raise HarnessError(f"--vary {printable(name)}: {printable(item[:40])!r} is not a "
                               f"number") from None
        if not math.isfinite(v) or abs(v) > MAX_MAGNITUDE:
            raise HarnessError(f"--vary {printable(name)}: {printable(item[:40])} is not a "
                               f"finite number within +-{MAX_MAGNITUDE:g}")
        if param == LEARNING_RATE_SCALE and not v > 0:
            raise HarnessError(f"--vary {printable(name)}: a learning-rate scale must be > 0, "
                               f"got {item}")
        values.append(v)
    if len(set(values)) != len(values):
        raise HarnessError(f"--vary {printable(name)}: a value is given twice")
    return Vary(controller, param, tuple(values))


def grid(varies: Sequence[Vary], n_cards: int, n_controllers: int) -> list[dict[str, float]]:
    """Every point of the grid ({NAME: value}, the first vary slowest), within the caps."""
    if not varies:
        raise HarnessError("say what to vary: --vary CONTROLLER.PARAM=V1,V2,...")
    if len(varies) > MAX_VARY:
        raise HarnessError(f"{len(varies)} --vary options, at most {MAX_VARY}")
    names = [v.name for v in varies]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise HarnessError(f"--vary {', '.join(twice)} is given twice")
    for v in varies:
        clash = [w.name for w in varies if w.controller == v.controller
                 and v.param == LEARNING_RATE_SCALE and w.param in LEARNING_RATES]
        if clash:
            raise HarnessError(f"--vary {v.name} scales {', '.join(clash)}: vary one or "
                               f"the other")
    n_points = math.prod(len(v.values) for v in varies)
    if n_points > MAX_POINTS:
        raise HarnessError(f"the grid has {n_points} points, at most {MAX_POINTS}")
    if n_points * n_cards * n_controllers > MAX_FLIGHTS:
        raise HarnessError(f"the study has {n_points} points x {n_cards} cards x "
                           f"{n_controllers} controllers = {n_points * n_cards * n_controllers} "
                           f"flights, at most {MAX_FLIGHTS}")
    return [dict(zip(names, combo, strict=True))
            for combo in itertools.product(*(v.values for v in varies))]


def check_names(cards: Sequence, varies: Sequence[Vary], reference: str) -> None:
    """Every varied controller and the reference on every card, every parameter its law's."""
    from harness.flight.laws import param_names

    for card in cards:
        names = card.controller_names
        for who, what in [(v.controller, f"--vary {v.name}") for v in varies] + \
                [(reference, "--reference")]:
            if who not in names:
                raise HarnessError(f"{what}: card {card.id} has no controller {who!r} "
                                   f"(it flies {', '.join(names)})")
        for v in varies:
            spec = next(c for c in card.controllers if c.name == v.controller)
            allowed = param_names(spec.law)
            if v.param == LEARNING_RATE_SCALE:
                if allowed is None or not set(LEARNING_RATES) <= set(allowed):
                    raise HarnessError(f"--vary {v.name}: law {spec.law!r} of {card.id} has "
                                       f"no learning rates {', '.join(LEARNING_RATES)} to "
                                       f"scale")
            elif allowed is not None and v.param not in allowed:
                raise HarnessError(f"--vary {v.name}: law {spec.law!r} has no parameter "
                                   f"{v.param!r} (its gains: {', '.join(allowed) or 'none'})")


def learning_rates(cond, spec) -> dict[str, float | list[float]]:
    """The learning rates `spec` flies at `cond`: its gains' Gamma_kappa2, kappa_12, kappa_22,
    else those of its gain set (`harness.flight.runner.controller_design`)."""
    from controllers.design import Design
    from harness.flight.runner import controller_design

    design = Design.from_dict(controller_design(cond, spec))
    gains = spec.gains
    gamma = gains.get("gamma_kappa2") or design.gamma_kappa2().tolist()
    return {"gamma_kappa2": [float(g) for g in (gamma if isinstance(gamma, list) else
                                                [gamma] * len(design.channels))],
            "kappa12": float(gains.get("kappa12", design.dfmrac.kappa12)),
            "kappa22": float(gains.get("kappa22", design.dfmrac.kappa22))}


def point_card(card, cond, point: Mapping[str, float]):
    """`card` with each varied controller's gains set for grid `point` (same file, hash)."""
    from harness.cards.card import ControllerSpec

    specs = []
    for spec in card.controllers:
        gains = dict(spec.gains)
        for name, value in point.items():
            controller, _, param = name.partition(".")
            if controller != spec.name:
                continue
            if param == LEARNING_RATE_SCALE:
                for k, v in learning_rates(cond, spec).items():
                    gains[k] = [value * g for g in v] if isinstance(v, list) else value * v
            else:
                gains[param] = value
        if gains != spec.gains:
            try:
                spec = ControllerSpec.model_validate({**spec.model_dump(), "gains": gains})
            except ValidationError as exc:
                err = exc.errors()[0]
                where = ".".join(str(x) for x in err["loc"])
                raise HarnessError(f"--vary at {_point_text(point)}: {card.id} controller "
                                   f"{spec.name}{': ' + where if where else ''}: "
                                   f"{err['msg'].removeprefix('Value error, ')}") from None
        specs.append(spec)
    out = card.model_copy(update={"controllers": specs})
    out._path, out._sha256 = card._path, card._sha256
    return out


def _point_text(point: Mapping[str, float]) -> str:
    return ", ".join(f"{k}={v:g}" for k, v in point.items())


# ----- tasks ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Task:
    """One flight (kind 'flight') or delay-margin bisection ('margin', with `settings`) of
    controller `controller` of `card` (a `point_card`)."""

    kind: str
    card: Card
    controller: str
    settings: SweepSettings | None = None

    @property
    def spec(self):
        return next(c for c in self.card.controllers if c.name == self.controller)

    def key(self, model: str) -> str:
        """The task's name: a digest of what determines its result (model files `model`)."""
        doc = {"kind": self.kind, "model": model, "card": self.card.id,
               "card_sha256": self.card.sha256,
               "controller": self.spec.model_dump(mode="json", exclude={"description"}),
               "settings": design_cache.canonical(self.settings)}
        digest = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
        return f"{self.kind[0]}-{digest[:24]}"


def fly_task(task: Task, cond, key: str) -> dict:
    """Run one task (in a worker, in-process transport); its result row."""
    from harness.campaigns.delay_margin import controller_margin
    from harness.flight.runner import fly_unrecorded

    row = {"run_id": key, "card_id": task.card.id, "controller": task.controller}
    if task.kind == "margin":
        result = controller_margin(task.card, cond, task.controller, task.settings)
        return {**row, "verdict": "swept", "margin": result.to_dict()}
    metrics, _ = fly_unrecorded(task.card, cond, task.spec, "in_process", reference=True)
    return {**row, "verdict": metrics["verdict"], "metrics": metrics}


def run_tasks(tasks: Mapping[str, tuple[Task, object]], store, client,
              progress: bool = True) -> dict[str, str]:
    """Fly the tasks {key: (task, cond)} not yet in `store` on `client`, storing each
    result as it lands; the errors of those that failed ({key: one line})."""
    from distributed import as_completed

    from harness.core.progress import bar as progress_bar

    done = store.done()
    todo = {k: tc for k, tc in tasks.items() if k not in done}
    errors: dict[str, str] = {}
    if not todo:
        return errors
    conds = {id(c): c for _, c in todo.values()}
    scattered = dict(zip(conds, client.scatter(list(conds.values()), broadcast=True),
                         strict=True))
    stamp = time.time_ns()  # two studies on one cluster never share a Dask key
    futures = {client.submit(fly_task, t, scattered[id(c)], k, key=f"study-{k}-{stamp}",
                             pure=False, retries=2): k for k, (t, c) in todo.items()}
    bar = progress_bar(len(futures), "study", progress)
    try:
        for fut in as_completed(list(futures)):
            key = futures[fut]
            try:
                store.write(fut.result())
            except Exception as exc:  # a harness error in one task: report, go on
                errors[key] = f"{type(exc).__name__}: {exc}".splitlines()[0]
            bar.update()
    finally:
        bar.close()
        for fut in futures:
            fut.release()
    return errors


# ----- results --------------------------------------------------------------------------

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
                                     for r, pc in zip(card.evaluate_criteria(runs),
                                                      card.pass_criteria, strict=True)]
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


def plan(cards: Sequence, points: Sequence[Mapping[str, float]], conds: Mapping[str, object],
         margin_card=None, settings=None) -> tuple[dict, list, list]:
    """The tasks of a study and where each point finds its results.

    `conds` maps card id to `harness.flight.runner.prepare_condition(card)` (the margin card's too).
    Returns ({key: (task, cond)}, flights, margins): per point, {card id: (point card,
    {controller: key})} and {controller: key} of the margin card's bisections. Every point's
    gains are validated here (`point_card`), before anything flies."""
    model = design_cache.model_digest()
    tasks: dict[str, tuple[Task, object]] = {}
    flights, margins = [], []
    for point in points:
        per_card = {}
        for card in cards:
            pc = point_card(card, conds[card.id], point)
            keys = {}
            for c in pc.controller_names:
                task = Task("flight", pc, c)
                keys[c] = task.key(model)
                tasks.setdefault(keys[c], (task, conds[card.id]))
            per_card[card.id] = (pc, keys)
        flights.append(per_card)
        mkeys = {}
        if margin_card is not None:
            pc = point_card(margin_card, conds[margin_card.id], point)
            for c in pc.controller_names:
                task = Task("margin", pc, c, settings)
                mkeys[c] = task.key(model)
                tasks.setdefault(mkeys[c], (task, conds[margin_card.id]))
        margins.append(mkeys)
    return tasks, flights, margins
