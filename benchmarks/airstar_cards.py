"""Fly AirSTAR cases 1 and 3-6 (test_cards/airstar) in-process on the JSBSim T2 with the
baseline and DF-MRAC+ALR at the seed's gains, and print verdicts and RMS rate-error ratios.

    PYTHONPATH=$PWD python benchmarks/airstar_cards.py [--lqr old|new] [--cases 1 3 4 5 6]

No turbulence and no sensor noise (a deterministic look at stability and tracking): the
card's pilot inputs, its latency (harness.cards.faults.ChannelDelay on every segment) and its
C_m_alpha / C_l_p changes (FaultState.apply_to for method aero, feedback_surfaces for
method feedback, from the sensed alpha and p as AirSTAR did). A run departs when |p|, |q| or
|r| exceeds 200 deg/s or alpha leaves the card's limits. RMS errors (deg/s) over the whole
card of p - p_cmd and q - q_cmd.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from controllers.design import LQRWeights
from controllers.law import make_law
from harness.aircraft.linearize import cm_alpha
from harness.aircraft.sim import T2Sim
from harness.aircraft.trim import trim
from harness.cards.faults import ChannelDelay, FeedbackDerivatives, fault_state
from harness.cards.inputs import rate_command
from harness.cards.loading import load_card
from harness.flight.design import design_from_trim

CARDS = Path(__file__).resolve().parents[1] / "test_cards" / "airstar"
# The previous engineer's weights (reference-model poles at -0.067 and -0.081 1/s).
OLD_LQR = LQRWeights(state=(0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 400.0, 2000.0, 1000.0),
                     control=(1.0, 1.0, 4.0))


def fly_card(sim, tp, design, law_name, card, cm_a, derivs):
    dt = design.dt_s
    n = int(round(card.duration_s / dt))
    t = np.arange(n) * dt
    cmd = rate_command(dict(card.inputs), t)
    law = make_law(law_name, design)
    frame = sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    delay = ChannelDelay(dt)
    delay.reset(design.segment_commands(design.trim_channels))
    alpha_ref = np.radians(tp.alpha_deg)
    lo, hi = card.limits.alpha_deg.min, card.limits.alpha_deg.max
    rates = np.zeros((n, 3))
    last = None
    verdict = "completed"
    for k in range(n):
        fs = fault_state(card.faults, t[k])
        if last is None or fs.active != last.active:
            fs.apply_to(sim, cm_a, alpha_ref)
            last = fs
        seg = design.segment_commands(law.update(t[k], frame.as_array(), cmd[k]))
        seg = seg + fs.feedback_surfaces(frame.alpha, frame.p, frame.V, alpha_ref, cm_a, derivs)
        frame = sim.step(delay.push(seg, fs.latency_s), tp.throttle)
        rates[k] = (frame.p, frame.q, frame.r)
        if np.max(np.abs(rates[k])) > np.radians(200.0) or not (
                lo <= np.degrees(frame.alpha) <= hi):
            verdict = f"departed at {t[k]:.2f} s (p q r = {np.degrees(rates[k]).round(0)} deg/s)"
            break
    m = k + 1
    err = np.degrees(rates[:m, :2] - cmd[:m, :2])
    return verdict, np.sqrt(np.mean(err**2, axis=0))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--lqr", choices=("old", "new"), default="new")
    ap.add_argument("--cases", nargs="+", type=int, default=[1, 3, 4, 5, 6])
    ap.add_argument("--laws", nargs="+", default=["baseline", "dfmrac_alr"])
    ap.add_argument("--weights", nargs=12, type=float, default=None,
                    help="LQR state (9) and control (3) weight diagonals instead of --lqr")
    args = ap.parse_args()
    sim = T2Sim()
    tp = trim(800.0, alpha_deg=3.0, sim=sim)
    opts = {"weights": OLD_LQR} if args.lqr == "old" else {}
    if args.weights:
        opts = {"weights": LQRWeights(tuple(args.weights[:9]), tuple(args.weights[9:]))}
    design = design_from_trim(tp, sim, **opts)
    cm_a = cm_alpha(tp, sim)
    derivs = FeedbackDerivatives.from_trim(tp, sim)
    for c in args.cases:
        card = load_card(CARDS / f"case{c}.yaml")
        res = {}
        for law in args.laws:
            t0 = time.perf_counter()
            res[law] = fly_card(sim, tp, design, law, card, cm_a, derivs)
            print(f"case {c} {law:10s} {res[law][0]:45s} RMS p {res[law][1][0]:6.2f} "
                  f"q {res[law][1][1]:6.2f} deg/s  ({time.perf_counter() - t0:.0f} s)",
                  flush=True)
        if "baseline" in res and "dfmrac_alr" in res:
            r = res["dfmrac_alr"][1] / res["baseline"][1]
            print(f"case {c} adaptive/baseline RMS ratio p {r[0]:.2f} q {r[1]:.2f}", flush=True)


if __name__ == "__main__":
    main()
