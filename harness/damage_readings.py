"""The seed's GTM damage findings (Section 4.7) under the readings its text leaves open.

The cards (test_cards/gtm_damage_seed6) fly the seed's six channels (`seed-gtm-6`). Two
things Section 4.7 does not say change what its gains do on our design:

* the units of the GTM linear model its gains (Q_m, Gamma_kappa2 = diag[10 1 10 10 50 10],
  kappa_12 = kappa_22 = 0.05) belong to. NASA GTM_DesignSim's linmodel.m gives u v w in
  ft/s, p q r in rad/s and the surface inputs in degrees (its trim biases and surface limits
  are degrees, trimgtm.m): the `seed-gtm` gain set (`deg`). With the inputs in radians
  (`seed-gtm-rad`, `rad`) B_bar per channel unit is 57.3x larger and the error feedback
  B_bar Gamma B_bar^T P of eq 153 3283x;
* whether its simulations had AirSTAR's sensor and uplink latencies (harness.sensor_path:
  INS 50 Hz + 40 ms, 16 Hz anti-aliasing, 15 ms sensor bus, 5 ms uplink; GTM_DesignSim
  v1308 models them, the seed, 2012, does not say): `latencies` on (the cards as written)
  or off. The actuators' 10 ms and 5 Hz are the airframe's and stay in both.

Readings: every combination, the first (`deg`, latencies on) the main one, the cards as
written. Each finding (a card's pass criterion) is judged on the runs of each reading, with
each run's verdict and, for a departure, what departed when. ``python -m
harness.damage_readings --golden-update tests/golden/damage_readings.json`` writes the golden,
``--check`` compares a re-flight with it (the slow tests/test_damage_readings.py). The
module is new and standalone (not a `harness` sub-command) so that the harness/ restructuring
on main only has to move it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from controllers.design import SEED_GTM, SEED_GTM_RAD
from harness import jsonio
from harness.paths import REPO_ROOT

FORMAT = "damage-readings/1"
CARDS = REPO_ROOT / "test_cards" / "gtm_damage_seed6"
MAIN = "deg+latencies"
RUN_ORDER = ("baseline", "dfmrac", "adaptive")  # the cards' controllers, as the table shows them
# name -> (gain set of the adaptive controllers, AirSTAR's inherent latencies on)
READINGS: dict[str, tuple[str, bool]] = {
    MAIN: (SEED_GTM, True),
    "deg": (SEED_GTM, False),
    "rad+latencies": (SEED_GTM_RAD, True),
    "rad": (SEED_GTM_RAD, False),
}
DESCRIPTIONS = {
    MAIN: "NASA's linear-model units (surfaces deg, velocities ft/s; seed-gtm), AirSTAR's "
          "inherent sensor and uplink latencies on (the cards as written)",
    "deg": "surfaces deg, velocities ft/s (seed-gtm), inherent latencies off",
    "rad+latencies": "surfaces rad, velocities ft/s (seed-gtm-rad), inherent latencies on",
    "rad": "surfaces rad, velocities ft/s (seed-gtm-rad), inherent latencies off",
}


def reading_card(card, reading: str):
    """`card` as flown under `reading`: the adaptive controllers' gain set and the card's
    inherent latencies replaced (the card's hash stays that of its file)."""
    gain_set, latencies = READINGS[reading]
    specs = [c.model_copy(update={"gain_set": gain_set}) if c.gain_set != "flight" else c
             for c in card.controllers]
    out = card.model_copy(update={
        "controllers": specs,
        "latencies": card.latencies.model_copy(update={"sensor_path": latencies,
                                                       "uplink": latencies})})
    out._path, out._sha256 = card._path, card._sha256
    return out


def fly_reading(cards: Sequence, reading: str) -> dict:
    """{card id: {"runs": {controller: {verdict, detail, rms_error_p}}, "findings": [...]}}."""
    from harness.report import card_result
    from harness.runner import fly_unrecorded, prepare_condition

    out = {}
    for card in cards:
        card = reading_card(card, reading)
        cond = prepare_condition(card)
        runs, details = {}, {}
        for spec in card.controllers:
            metrics, history = fly_unrecorded(card, cond, spec)
            runs[spec.name] = metrics
            details[spec.name] = {
                "verdict": metrics["verdict"],
                "flown_s": round(float(metrics["flown_s"]), 3),
                "rms_error_p_deg_s": round(float(metrics["rms_error"]["p"]), 3),
                "peak_r_deg_s": round(float(abs(history["r"]).max()) * 57.29577951308232, 1),
            }
        res = card_result(card, runs)
        out[card.id] = {"runs": details,
                        "findings": [{"expr": c["expr"], "passed": bool(c["passed"])}
                                     for c in res.criteria]}
    return out


def readings(paths: Sequence[str | Path] = (CARDS,)) -> dict:
    """Every reading's findings on the cards under `paths` (the golden's content)."""
    from harness.cards import load_cards

    cards = load_cards(paths)
    return jsonio.json_safe({"format": FORMAT, "main": MAIN, "readings": {
        name: {"description": DESCRIPTIONS[name], "gain_set": READINGS[name][0],
               "latencies": READINGS[name][1], "cards": fly_reading(cards, name)}
        for name in READINGS}})


def markdown(data: Mapping) -> str:
    """One row per card and finding, a verdict column per reading (with the runs' verdicts:
    b/d/a = baseline, dfmrac, adaptive; ok = completed, else what departed at which time)."""
    names = [n for n in READINGS if n in data["readings"]]  # the main reading first
    first = data["readings"][names[0]]["cards"]
    lines = ["| card | finding | " + " | ".join(names) + " |",
             "|---|---|" + "---|" * len(names)]
    for card, body in sorted(first.items()):
        for j, c in enumerate(body["findings"]):
            cells = ["holds" if data["readings"][n]["cards"][card]["findings"][j]["passed"]
                     else "fails" for n in names]
            lines.append(f"| {card} | `{c['expr']}` | " + " | ".join(cells) + " |")
        cells = []
        for n in names:
            runs = data["readings"][n]["cards"][card]["runs"]
            cells.append(", ".join(
                f"{k[0]}: " + ("ok" if r["verdict"] == "completed"
                               else f"{r['verdict'].split(':')[-1]} {r['flown_s']:g} s")
                for k, r in sorted(runs.items(), key=lambda kv: (
                    RUN_ORDER.index(kv[0]) if kv[0] in RUN_ORDER else len(RUN_ORDER), kv[0]))))
        lines.append(f"| {card} | runs | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m harness.damage_readings [CARDS...] [--json] [--golden-update FILE]
    [--check FILE]``: fly every reading, print the table (or JSON); write the golden, or
    compare with it (exit 1 on a difference, naming the first findings that differ)."""
    import argparse
    import json
    import sys

    from harness.errors import HarnessError
    from harness.inputfiles import read_json_file

    ap = argparse.ArgumentParser(prog="python -m harness.damage_readings",
                                 description=main.__doc__)
    ap.add_argument("cards", nargs="*", default=[str(CARDS)])
    ap.add_argument("--json", action="store_true", help="print the readings as JSON")
    ap.add_argument("--golden-update", type=Path, help="write the readings to this golden")
    ap.add_argument("--check", type=Path, help="compare the readings with this golden")
    args = ap.parse_args(argv)
    try:
        data = readings(args.cards)
        if args.golden_update:
            args.golden_update.write_text(jsonio.dumps(data, indent=2, sort_keys=True) + "\n")
            print(f"wrote {args.golden_update} ({len(data['readings'])} readings)")
        print(jsonio.dumps(data, indent=2, sort_keys=True) if args.json else markdown(data))
        if args.check:
            golden = read_json_file(args.check, "golden")
            if golden != json.loads(jsonio.dumps(data)):
                print(f"harness: the readings differ from {args.check}", file=sys.stderr)
                return 1
    except HarnessError as exc:
        print(f"harness: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
