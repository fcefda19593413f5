"""A result set: the `CardResult` records of a flight test and their JSON.

A result set is a list of `CardResult` (one per card: every controller's metrics and the
pass-criteria outcomes, `evaluate_criteria`). This module owns its records and their JSON
(``{"cards": [{"id", "runs": {"<controller>": {"verdict", "metrics"}}, ...}]}`` with rates in
deg/s): `results_to_json` / `results_from_json`, the schema a results.json or golden file is
read against (`ResultSetFile`), its digest (`result_set_sha256`), and loading a results folder
with every run it lists verified against its record (`load_result_set`, `verify_result_set`).

Rendered by `harness.results.tables` (Markdown/CSV/HTML tables), `harness.results.plots`
(four-panel plots, the HTML page) and `harness.results.report_folder` (the report files);
checked against a golden by `harness.results.golden`.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import pandas as pd
from pydantic import BaseModel, ConfigDict, Field
from typing_extensions import TypeAliasType

from harness.cards.criteria import FAILING, Criterion, CriterionError, outcome
from harness.core import jsonio
from harness.core.errors import HarnessError
from harness.core.inputfiles import CardId, ControllerName, read_json_file
from harness.flight import record

RESULTS_FORMAT = "airstar-harness-results/1"
GOLDEN_FORMAT = "airstar-harness-golden/1"


@dataclass
class CardResult:
    """Everything reported about one card: its runs' metrics and the criteria outcomes.

    runs: {controller: metrics dict (with 'verdict')}, in the card's controller order;
    criteria: [{'expr', 'why', 'xfail', 'passed', 'outcome', 'detail'}] (`evaluate_criteria`);
    histories: optional time histories (the `harness.flight.metrics` columns) for the plots, not
    serialized; records: {controller: SHA-256 of its run's record}
    (`harness.flight.record.record_sha256`), for results.json; plot_png, plot_svg: the overlay
    plot (`harness.results.plots.card_plots`) when it was rendered where the card was flown,
    not serialized; wall_s: {controller: wall seconds its flight took} where it was flown
    (for JUnit), not serialized (a result set is the same however fast it was flown);
    identified: the identification figures of its runs with a plant-input excitation
    (`harness report` computes or reads them), {file name: (caption, PNG)}, not serialized.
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
    plot_png: bytes | None = None
    wall_s: dict[str, float] = field(default_factory=dict)
    plot_svg: bytes | None = None
    identified: dict[str, tuple[str, bytes]] = field(default_factory=dict)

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
