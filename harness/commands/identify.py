"""`harness identify RUN_FOLDER`: margins and derivatives from a run's plant-input OMS.

Reads the run (`harness.flight.identification`), prints the margins table (identified, with
1-sigma uncertainties, beside the linear model's) and the derivatives table (estimate,
standard error, the simulation's truth), writes Bode and Nyquist plots of the identified loops
beside the linear prediction into the run folder (`harness.results.identification_plots`).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from harness.core import jsonio

BODE_FILE = "identified_bode.png"
NYQUIST_FILE = "identified_nyquist.png"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Register `identify`."""
    p = subparsers.add_parser(
        "identify", help="margins and derivatives from a run's plant-input OMS",
        description="Identify a run flown with a card's plant-input excitation (excitation: "
                    "{kind: oms, ...}): frequency responses at the excited frequencies over "
                    "every window but the first, the margins of the loop broken at the plant "
                    "input (each loop with the others closed, the common delay margin of all "
                    "channels, the balanced disk margin) with 1-sigma uncertainties beside the "
                    "design's linear prediction (with the card's faults in force at "
                    "mid-record: the T2 re-linearized with its aero-method changes, its input "
                    "latency as a pure delay), and equation-error estimates of C_m_alpha, "
                    "C_m_q, C_m_delta_e, C_l_p, C_l_delta_a beside the model's own derivatives "
                    "at the trim (with the card's aero-method changes). Writes "
                    f"{BODE_FILE} and {NYQUIST_FILE} into the run folder. Exit 2 for a folder "
                    "that is not such a run.")
    p.add_argument("run", type=Path, help="a run folder (RESULTS/<card>/<controller>)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead")
    p.add_argument("--no-plots", action="store_true", help="do not write the plots")
    p.add_argument("--at-mean-airspeed", action="store_true",
                   help="linear model: the T2 trimmed and linearized at the analysed windows' "
                        "mean airspeed (the T2 has no autothrottle and the OMS slows it) "
                        "instead of the run's trim; the law stays the design's")
    p.set_defaults(func=_identify)


def _num(x: float | None, fmt: str) -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, fmt)


def _pm(x: float | None, s: float | None, fmt: str) -> str:
    return f"{_num(x, fmt)} +- {_num(s, fmt)}" if x is not None else "none (no crossing)"


def report(result) -> dict:
    """The identification of a run as JSON-ready data (SI; dB and deg where named)."""
    m, lin = result.margins, result.linear
    loops = []
    for i, (lm, sd) in enumerate(zip(m.loops, m.loop_std, strict=True)):
        pred = lin.loops[i] if lin is not None else None
        loops.append({"loop": lm.loop,
                      "identified": {"gain_margin_db": lm.gain_margin_db,
                                     "gain_margin_std_db": sd.gain_margin_db,
                                     "phase_margin_deg": lm.phase_margin_deg,
                                     "phase_margin_std_deg": sd.phase_margin_deg,
                                     "delay_margin_s": lm.delay_margin_s,
                                     "delay_margin_std_s": sd.delay_margin_s},
                      "linear": None if pred is None else {
                          "gain_margin_db": pred.gain_margin_db,
                          "phase_margin_deg": pred.phase_margin_deg,
                          "delay_margin_s": pred.delay_margin_s}})
    ex = result.excitation
    return {
        "run": str(result.folder), "law": result.law, "channels": list(ex.channels),
        "analysed_flight_s": result.flight_s, "window_s": ex.window_frames * ex.dt_s,
        "windows_analysed": ex.windows - 1,
        "relative_peak_factors": list(ex.relative_peak_factors),
        "loops": loops,
        "common_delay_margin_s": {"identified": m.common_delay_margin_s,
                                  "identified_std": m.common_delay_margin_std_s,
                                  "linear": None if lin is None else lin.common_delay_margin_s},
        "disk_margin": {"identified_alpha": m.disk_alpha, "identified_alpha_std": m.disk_alpha_std,
                        "identified_gain_margin_db": m.disk_gain_margin_db,
                        "identified_phase_margin_deg": m.disk_phase_margin_deg,
                        "linear_alpha": None if lin is None else lin.disk_alpha,
                        "linear_gain_margin_db": None if lin is None else lin.disk_gain_margin_db,
                        "linear_phase_margin_deg": None if lin is None
                        else lin.disk_phase_margin_deg},
        "linear_loop": result.linear_loop,
        "derivatives": [{"name": d.name, "estimate": d.estimate,
                         "standard_error": d.standard_error, "truth": d.truth}
                        for d in result.derivatives],
        "derivatives_unit": "1/rad (C_m_q, C_l_p: per rad of q c/2V, p b/2V)",
    }


def _print(data: dict) -> None:
    print(f"run {data['run']} ({data['law']}): OMS on {', '.join(data['channels'])}, "
          f"{data['windows_analysed']} windows of {data['window_s']:g} s analysed "
          f"({data['analysed_flight_s']:g} flight s); RPF "
          f"{', '.join(f'{r:.2f}' for r in data['relative_peak_factors'])}")
    print("margins at the plant input (identified +- 1 sigma | linear model):")
    print(f"  linear model: {data['linear_loop']}")
    print(f"  {'loop':14s} {'GM dB':>16s} {'PM deg':>16s} {'delay s':>18s}   linear GM/PM/delay")
    for lp in data["loops"]:
        i, lin = lp["identified"], lp["linear"]
        lin_text = ("-" if lin is None else f"{_num(lin['gain_margin_db'], '.2f')} / "
                    f"{_num(lin['phase_margin_deg'], '.1f')} / "
                    f"{_num(lin['delay_margin_s'], '.3f')}")
        print(f"  {lp['loop']:14s} {_pm(i['gain_margin_db'], i['gain_margin_std_db'], '.2f'):>16s}"
              f" {_pm(i['phase_margin_deg'], i['phase_margin_std_deg'], '.1f'):>16s}"
              f" {_pm(i['delay_margin_s'], i['delay_margin_std_s'], '.3f'):>18s}   {lin_text}")
    c, d = data["common_delay_margin_s"], data["disk_margin"]
    print(f"  common delay margin, all channels: {_pm(c['identified'], c['identified_std'], '.3f')}"
          f" s | linear {_num(c['linear'], '.3f')} s")
    alpha = _pm(d['identified_alpha'], d['identified_alpha_std'], '.3f')
    print(f"  disk margin, all channels: alpha {alpha}"
          f" (+-{_num(d['identified_gain_margin_db'], '.2f')} dB, "
          f"+-{_num(d['identified_phase_margin_deg'], '.1f')} deg) | linear alpha "
          f"{_num(d['linear_alpha'], '.3f')}")
    if data["derivatives"]:
        print(f"derivatives ({data['derivatives_unit']}):")
        print(f"  {'':12s} {'estimate':>10s} {'std err':>9s} {'truth':>9s} {'error/se':>9s}")
        for row in data["derivatives"]:
            t = row["truth"]
            ratio = None if t is None else (row["estimate"] - t) / row["standard_error"]
            print(f"  {row['name']:12s} {row['estimate']:10.4f} {row['standard_error']:9.4f} "
                  f"{_num(t, '9.4f'):>9s} {_num(ratio, '9.2f'):>9s}")


def _identify(args: argparse.Namespace) -> int:
    import numpy as np

    from harness.aircraft.sim import FT, T2Sim
    from harness.aircraft.trim import trim
    from harness.cards.loading import load_card
    from harness.core.errors import HarnessError
    from harness.core.files import atomic_path
    from harness.flight import record
    from harness.flight.faulted_loop import card_plant
    from harness.flight.identification import RunExcitation, identify_run
    from harness.flight.identification_truth import trim_geometry, trim_of, true_derivatives

    folder = args.run
    if not folder.is_dir():
        raise HarnessError(f"{folder} is not a run folder")
    manifest, history = record.read_run(folder)
    ex = RunExcitation.from_manifest(folder, manifest)
    trim_deg = manifest.get("trim")
    if not isinstance(trim_deg, dict):
        raise HarnessError(f"run {folder}: the manifest has no trim")
    sim = T2Sim()
    tp = trim_of(trim_deg, sim)
    geometry = trim_geometry(tp, sim)
    card = _card_of(folder, manifest, load_card, record.CARD_TEXT_FILE)
    n0, n1 = ex.analysed
    t_mid = 0.5 * (n0 + n1) * ex.dt_s
    truth = true_derivatives(tp, sim, card, t_mid)
    faults = card.faults if card is not None else []
    lin_tp, v_mean = tp, None
    if args.at_mean_airspeed:
        if "V" not in history.columns or len(history) < n1:
            raise HarnessError(f"run {folder} has no airspeed column V over its windows")
        v_mean = float(np.mean(history["V"].to_numpy(dtype=float)[n0:n1]))  # m/s
        lin_tp = trim(float(trim_deg["alt_ft"]), airspeed_ft_s=v_mean / FT, sim=sim)
    result = identify_run(folder, truth, geometry, plant_for=lambda design: card_plant(
        design, lin_tp, sim, faults, t_mid, v_mean))
    data = report(result)
    if not args.no_plots:
        _plots(result, folder, atomic_path)
    if args.json:
        print(jsonio.dumps(data, indent=1))
    else:
        _print(data)
        if not args.no_plots:
            print(f"plots: {folder / BODE_FILE}, {folder / NYQUIST_FILE}", file=sys.stderr)
    return 0


def _card_of(folder: Path, manifest: dict, load_card, kept_name: str):
    """The card the run flew (its faults set the truth and the linear loop): the copy the run
    kept, else the manifest's card file; None if neither can be read."""
    from harness.core.errors import HarnessError

    for path in (folder / kept_name, manifest.get("card_file")):
        if path and Path(path).is_file():
            try:
                return load_card(path)
            except HarnessError:
                continue
    return None


def _plots(result, folder: Path, atomic_path) -> None:
    import numpy as np

    from controllers.identification.loop_margins import single_loops
    from harness.results.identification_plots import bode_png, nyquist_png

    m, lin, est = result.margins, result.linear, result.response
    loops = single_loops(m.return_ratio)
    s_diag = np.diagonal(est.response, axis1=1, axis2=2)
    sd_diag = np.diagonal(est.std, axis1=1, axis2=2)
    rel = sd_diag / np.abs(s_diag)  # l = 1/S_ii - 1: relative error of 1/S_ii, first order
    rel = rel * np.abs(1.0 + loops) / np.maximum(np.abs(loops), 1e-12)
    band = (None, None) if lin is None else (lin.fine_rad_s, lin.fine_single_loops)
    if lin is not None:
        keep = (band[0] >= 0.5 * m.frequencies_rad_s[0]) & (band[0] <= 2 * m.frequencies_rad_s[-1])
        band = (band[0][keep], band[1][keep])
    title = f"{result.folder.parent.name}/{result.folder.name}: plant-input loops"
    for name, png in ((BODE_FILE, bode_png(m.loop_names, m.frequencies_rad_s, loops, rel,
                                           band[0], band[1], title)),
                      (NYQUIST_FILE, nyquist_png(m.loop_names, loops, band[1], title))):
        with atomic_path(folder / name) as tmp:
            tmp.write_bytes(png)
