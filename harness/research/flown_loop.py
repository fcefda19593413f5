"""The design's continuous loop against the loop as flown at 200 Hz (`harness.flight.flown_loop`).

Without runs: for each card of `test_cards/identification` and each of its controllers with a
linear loop, the common delay margin and the disk margin alpha of the two linear loops at the
card's trim, with the card's faults at mid-record (the flown bisection's figures are
`harness sweep --delay-margin`'s, in docs/guide/flight-test-identification.md).

With run folders (RESULTS/<card>/<controller> of an OMS card): each identified single loop
(the others closed) against both linear loops at the analysed windows' mean airspeed, over
the channel's own lines with coherence above 0.9: the median and largest |l_id / l_lin - 1|
and the share of lines within 2 sigma of the identified response.

    python -m harness.research.flown_loop [RUN ...] [--draws N]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from controllers.design import Design
from controllers.identification.loop_margins import single_loops
from harness.core.errors import HarnessError
from harness.core.paths import REPO_ROOT

CARDS = REPO_ROOT / "test_cards" / "identification"
CARD_NAMES = ("oms_undamaged", "oms_case3_latency", "oms_case4", "oms_case6")
COHERENT = 0.9


def margins_table() -> list[dict]:
    """Per identification card and linear controller: the two loops' margins at the trim."""
    from harness.aircraft.sim import T2Sim
    from harness.cards.loading import load_card
    from harness.flight.condition import controller_design, prepare_condition
    from harness.flight.faulted_loop import card_plant
    from harness.flight.flown_loop import flown_card_plant
    from harness.flight.identification import linear_prediction

    sim, rows = T2Sim(), []
    for name in CARD_NAMES:
        card = load_card(CARDS / f"{name}.yaml")
        cond = prepare_condition(card)
        ex = card.excitation
        t_mid = ex.start_s + 0.5 * (1 + ex.windows) * ex.window_s  # the analysed windows'
        for spec in card.controllers:
            design = Design.from_dict(controller_design(cond, spec))
            row = {"card": card.id, "controller": spec.name, "law": spec.law}
            for key, plant in (("continuous", card_plant(design, cond.trim, sim, card.faults,
                                                         t_mid)),
                               ("flown", flown_card_plant(design, cond.trim, sim, card, t_mid))):
                pred = linear_prediction(design, spec.law, tuple(ex.channels), np.ones(1),
                                         plant, spec.gains or None)
                if pred is None:
                    break
                row[key] = (pred.common_delay_margin_s, pred.disk_alpha)
            else:
                rows.append(row)
    return rows


def loop_agreement(folder: Path, draws: int) -> dict[str, dict]:
    """Per linear loop, per channel: (median, max |l_id / l_lin - 1|, share within 2 sigma,
    lines) of a run's identified single loops."""
    from harness.flight.identified_run import identify_folder

    out = {}
    for key, flown in (("continuous", False), ("flown", True)):
        r = identify_folder(folder, draws, at_mean_airspeed=True, flown_loop=flown)
        if r.linear is None:
            raise HarnessError(f"run {folder}: no linear loop ({r.linear_loop})")
        est = r.response
        l_id, l_lin = single_loops(r.margins.return_ratio), single_loops(r.linear.return_ratio)
        per = {}
        for i, ch in enumerate(est.input_names):
            own = est.measured[:, i] & (est.coherence[:, i, i] > COHERENT)
            rel = np.abs(l_id[own, i] / l_lin[own, i] - 1.0)
            sigma = est.std[own, i, i] / np.abs(est.response[own, i, i]) ** 2  # of 1/S_ii - 1
            within = np.abs(l_id[own, i] - l_lin[own, i]) <= 2.0 * sigma
            per[ch] = (float(np.median(rel)), float(rel.max()), float(np.mean(within)),
                       int(own.sum()))
        out[key] = {"loops": per, "common_delay_margin_s": (r.linear.common_delay_margin_s,
                                                            r.margins.common_delay_margin_s)}
    return out


def _ms(x: float | None) -> str:
    return "none" if x is None else f"{x:.4f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m harness.research.flown_loop",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="*", type=Path, help="OMS run folders to compare")
    ap.add_argument("--draws", type=int, default=20, help="identification draws (20)")
    args = ap.parse_args(argv)
    try:
        if not args.runs:
            print("card, controller: common delay margin s (continuous | flown at 200 Hz); "
                  "disk alpha (continuous | flown)")
            for row in margins_table():
                (c_dm, c_a), (f_dm, f_a) = row["continuous"], row["flown"]
                print(f"  {row['card']:18} {row['controller']:9} {_ms(c_dm)} | {_ms(f_dm)};"
                      f"  {c_a:.3f} | {f_a:.3f}")
        for folder in args.runs:
            print(f"{folder}: identified single loops against the linear loop at the mean "
                  f"airspeed (median / max |l_id / l_lin - 1|, lines within 2 sigma)")
            for key, res in loop_agreement(folder, args.draws).items():
                loops = "; ".join(f"{ch} {m * 100:.2f} % / {x * 100:.2f} %, {w * 100:.0f} % "
                                  f"of {n}" for ch, (m, x, w, n) in res["loops"].items())
                lin, ident = res["common_delay_margin_s"]
                print(f"  {key:10}: {loops}; common delay margin linear {_ms(lin)} s, "
                      f"identified {_ms(ident)} s")
    except HarnessError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
