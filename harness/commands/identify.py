"""`harness identify RUN_FOLDER`: margins and derivatives from a run's plant-input OMS.

Reads the run (`harness.flight.identification`), prints the margins table (identified, with
1-sigma uncertainties, beside the linear model's and those of the model with the identified
derivatives, `harness.flight.identified_model`) and the derivatives table (estimate,
standard error, the simulation's truth), writes Bode and Nyquist plots of the identified loops
beside the linear prediction into the run folder (`harness.results.identification_plots`).
With --sliding: the margins over sliding windows of whole OMS periods instead, as a table (or
JSON) against sim time, a plot of them and their data (for `harness report`) in the run folder.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from harness.core import jsonio

BODE_FILE = "identified_bode.png"
NYQUIST_FILE = "identified_nyquist.png"
SLIDING_FILE = "identified_margins_sliding.png"
SLIDING_DATA = "identified_margins_sliding.json"  # what the plot shows, for `harness report`


def register(subparsers: argparse._SubParsersAction) -> None:
    """Register `identify`."""
    from controllers.identification.equation_error import ESTIMATORS

    p = subparsers.add_parser(
        "identify", help="margins and derivatives from a run's plant-input OMS",
        description="Identify a run flown with a card's plant-input excitation (excitation: "
                    "{kind: oms, ...}): frequency responses at the excited frequencies over "
                    "every window but the first, the margins of the loop broken at the plant "
                    "input (each loop with the others closed, the common delay margin of all "
                    "channels, the balanced disk margin) with 1-sigma uncertainties beside the "
                    "design's linear prediction (with the card's faults in force at "
                    "mid-record: the T2 re-linearized with its aero-method changes, its input "
                    "latency as a pure delay), and equation-error estimates of the pitch "
                    "(C_m_alpha, C_m_q, C_m_delta_e) and roll (C_l_beta, C_l_p, C_l_r, "
                    "C_l_delta_a, C_l_delta_r) moment derivatives beside the model's own "
                    "at the trim (with the card's aero-method changes), and the margins of the "
                    "design's law around the undamaged T2 model with its pitch and roll moment "
                    "derivatives replaced by the estimates (the identified model). Writes "
                    f"{BODE_FILE} and {NYQUIST_FILE} into the run folder. Exit 2 for a folder "
                    "that is not such a run.")
    p.add_argument("run", type=Path, help="a run folder (RESULTS/<card>/<controller>)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead")
    p.add_argument("--no-plots", action="store_true",
                   help="do not write the plots (nor, with --sliding, their data file)")
    p.add_argument("--at-mean-airspeed", action="store_true",
                   help="linear model: the T2 trimmed and linearized at the analysed windows' "
                        "mean airspeed (the T2 has no autothrottle and the OMS slows it) "
                        "instead of the run's trim; the law stays the design's")
    p.add_argument("--flown-loop", action="store_true",
                   help="linear model: the loop as the harness flies it at 200 Hz (the "
                        "airframe as JSBSim integrates it, attitude included; the frames of "
                        "uplink, actuator, sensor bus and lockstep delay; the discrete actuator "
                        "lag, filter and integrators: harness.flight.flown_loop) instead of the "
                        "design's continuous loop; with --at-mean-airspeed, at that airspeed")
    p.add_argument("--air-relative-rates", action="store_true",
                   help="derivatives regressed on the body rates the aero model used "
                        "(p_aero, q_aero, r_aero: the rates less JSBSim's rotational "
                        "turbulence, which only a simulation knows) instead of the measured "
                        "ones; the difference is the turbulence's share of the estimates' error")
    p.add_argument("--estimator", choices=ESTIMATORS, default=ESTIMATORS[0],
                   help="the derivatives by instrumental variables (iv, default: the "
                        "instruments are the undamaged model's closed-loop response to the OMS "
                        "alone, which the turbulence does not reach) or by least squares (ols: "
                        "biased by the measured rates' rotational turbulence, smaller standard "
                        "errors); with --sliding, each window's identified model's")
    p.add_argument("--draws", type=int, metavar="N",
                   help="Monte-Carlo draws of the identified response for the margins' 1 sigma "
                        "(default 200, harness.flight.identification.MARGIN_DRAWS; >= 2); the "
                        "identified model's takes at most 100 of them, as draws of the "
                        "estimates (harness.flight.identified_model.MODEL_DRAWS)")
    p.add_argument("--sliding", action="store_true",
                   help="the margins over sliding windows of whole OMS periods through the "
                        "run (e.g. through a fault onset), instead of one block: per window "
                        "the common delay margin, the disk margin alpha and each loop's delay "
                        "margin with 1 sigma, stamped at the window's centre and end (sim s); "
                        f"writes {SLIDING_FILE} and {SLIDING_DATA} into the run folder")
    p.add_argument("--window-periods", type=int, metavar="N",
                   help="with --sliding: whole OMS periods per window (default 2, "
                        "controllers.identification.sliding_window.DEFAULT_PERIODS: the fewest "
                        "with unexcited lines between the excited ones for the noise)")
    p.add_argument("--step-s", type=float, metavar="S",
                   help="with --sliding: seconds between window starts, a whole number of "
                        "frames (default one OMS period: half the default window)")
    p.set_defaults(func=_identify)


def _num(x: float | None, fmt: str) -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, fmt)


def _pm(x: float | None, s: float | None, fmt: str) -> str:
    return f"{_num(x, fmt)} +- {_num(s, fmt)}" if x is not None else "none (no crossing)"


def report(result) -> dict:
    """The identification of a run as JSON-ready data (SI; dB and deg where named)."""
    from controllers.identification.loop_margins import CROSSING_SIGMAS

    m, lin = result.margins, result.linear
    mod = result.model.prediction if result.model is not None else None
    loops = []
    for i, (lm, sd) in enumerate(zip(m.loops, m.loop_std, strict=True)):
        pred = lin.loops[i] if lin is not None else None
        model = mod.loops[i] if mod is not None else None
        loops.append({"loop": lm.loop,
                      "identified": {"gain_margin_db": lm.gain_margin_db,
                                     "gain_margin_std_db": sd.gain_margin_db,
                                     "phase_margin_deg": lm.phase_margin_deg,
                                     "phase_margin_std_deg": sd.phase_margin_deg,
                                     "delay_margin_s": lm.delay_margin_s,
                                     "delay_margin_std_s": sd.delay_margin_s},
                      "linear": _loop_margins(pred), "model": _loop_margins(model)})
    ex = result.excitation
    return {
        "run": str(result.folder), "law": result.law, "channels": list(ex.channels),
        "analysed_flight_s": result.flight_s, "window_s": ex.window_frames * ex.dt_s,
        "windows_analysed": ex.windows - 1,
        "relative_peak_factors": list(ex.relative_peak_factors),
        "loops": loops,
        "common_delay_margin_s": {"identified": m.common_delay_margin_s,
                                  "identified_std": m.common_delay_margin_std_s,
                                  "identified_floor": m.common_delay_margin_floor_s,
                                  "floor_crossing_hz": m.floor_crossing_hz,
                                  "floor_sigmas": CROSSING_SIGMAS,
                                  "linear": None if lin is None else lin.common_delay_margin_s,
                                  "model": None if mod is None else mod.common_delay_margin_s,
                                  "model_std": None if mod is None
                                  else result.model.common_delay_margin_std_s},
        "disk_margin": {"identified_alpha": m.disk_alpha, "identified_alpha_std": m.disk_alpha_std,
                        "identified_gain_margin_db": m.disk_gain_margin_db,
                        "identified_phase_margin_deg": m.disk_phase_margin_deg,
                        "linear_alpha": None if lin is None else lin.disk_alpha,
                        "linear_gain_margin_db": None if lin is None else lin.disk_gain_margin_db,
                        "linear_phase_margin_deg": None if lin is None
                        else lin.disk_phase_margin_deg,
                        "model_alpha": None if mod is None else mod.disk_alpha,
                        "model_gain_margin_db": None if mod is None else mod.disk_gain_margin_db,
                        "model_phase_margin_deg": None if mod is None
                        else mod.disk_phase_margin_deg},
        "linear_loop": result.linear_loop,
        "model_loop": result.model_loop,
        "model_draws": None if result.model is None else result.model.draws,
        "model_latency_s": None if result.model is None else dict(
            zip(ex.channels, result.model.latency_s.tolist(), strict=True)),
        "derivatives": [{"name": d.name, "estimate": d.estimate,
                         "standard_error": d.standard_error, "truth": d.truth}
                        for d in result.derivatives],
        "derivatives_unit": "1/rad (C_m_q, C_l_p, C_l_r: per rad of q c/2V, p b/2V, r b/2V)",
        "derivatives_rates": result.rates,
        "derivatives_estimator": result.estimator,
    }


def _loop_margins(lm) -> dict | None:
    """A `controllers.margins.LoopMargin` as report data (None: none)."""
    return None if lm is None else {"gain_margin_db": lm.gain_margin_db,
                                    "phase_margin_deg": lm.phase_margin_deg,
                                    "delay_margin_s": lm.delay_margin_s}


def _gm_pm_delay(m: dict | None) -> str:
    return ("-" if m is None else f"{_num(m['gain_margin_db'], '.2f')} / "
            f"{_num(m['phase_margin_deg'], '.1f')} / {_num(m['delay_margin_s'], '.3f')}")


def _print(data: dict) -> None:
    print(f"run {data['run']} ({data['law']}): OMS on {', '.join(data['channels'])}, "
          f"{data['windows_analysed']} windows of {data['window_s']:g} s analysed "
          f"({data['analysed_flight_s']:g} flight s); RPF "
          f"{', '.join(f'{r:.2f}' for r in data['relative_peak_factors'])}")
    print("margins at the plant input (identified +- 1 sigma | linear model | identified "
          "model):")
    print(f"  linear model: {data['linear_loop']}")
    print(f"  identified model: {data['model_loop']}")
    print(f"  {'loop':14s} {'GM dB':>16s} {'PM deg':>16s} {'delay s':>18s}   "
          f"{'linear GM/PM/delay':22s} model GM/PM/delay")
    for lp in data["loops"]:
        i = lp["identified"]
        print(f"  {lp['loop']:14s} {_pm(i['gain_margin_db'], i['gain_margin_std_db'], '.2f'):>16s}"
              f" {_pm(i['phase_margin_deg'], i['phase_margin_std_deg'], '.1f'):>16s}"
              f" {_pm(i['delay_margin_s'], i['delay_margin_std_s'], '.3f'):>18s}   "
              f"{_gm_pm_delay(lp['linear']):22s} {_gm_pm_delay(lp['model'])}")
    c, d = data["common_delay_margin_s"], data["disk_margin"]
    floor = ("" if c["identified_floor"] is None else
             f", at least {c['identified_floor']:.3f} s (|lambda| within "
             f"{c['floor_sigmas']:g} sigma of 1 at {_num(c['floor_crossing_hz'], '.2f')} Hz)")
    print(f"  common delay margin, all channels: {_pm(c['identified'], c['identified_std'], '.3f')}"
          f" s{floor} | linear {_num(c['linear'], '.3f')} s | model "
          f"{_pm(c['model'], c['model_std'], '.3f') if c['model'] is not None else '-'} s")
    alpha = _pm(d['identified_alpha'], d['identified_alpha_std'], '.3f')
    print(f"  disk margin, all channels: alpha {alpha}"
          f" (+-{_num(d['identified_gain_margin_db'], '.2f')} dB, "
          f"+-{_num(d['identified_phase_margin_deg'], '.1f')} deg) | linear alpha "
          f"{_num(d['linear_alpha'], '.3f')} | model alpha {_num(d['model_alpha'], '.3f')}")
    if data["derivatives"]:
        print(f"derivatives ({data['derivatives_unit']}), regressed on "
              f"{data['derivatives_rates']}, by {data['derivatives_estimator']}:")
        print(f"  {'':12s} {'estimate':>10s} {'std err':>9s} {'truth':>9s} {'error/se':>9s}")
        for row in data["derivatives"]:
            t = row["truth"]
            ratio = None if t is None else (row["estimate"] - t) / row["standard_error"]
            print(f"  {row['name']:12s} {row['estimate']:10.4f} {row['standard_error']:9.4f} "
                  f"{_num(t, '9.4f'):>9s} {_num(ratio, '9.2f'):>9s}")


def _identify(args: argparse.Namespace) -> int:
    from harness.core.errors import HarnessError
    from harness.core.files import atomic_path
    from harness.flight.identification import MARGIN_DRAWS

    folder = args.run
    if not folder.is_dir():
        raise HarnessError(f"{folder} is not a run folder")
    if args.draws is None:
        args.draws = MARGIN_DRAWS
    elif args.draws < 2:
        raise HarnessError(f"--draws must be at least 2, not {args.draws}")
    if args.sliding:
        if args.at_mean_airspeed:
            raise HarnessError("--at-mean-airspeed sets the block reading's linear loop; the "
                               "sliding windows are drawn against the design's")
        if args.flown_loop:
            raise HarnessError("--flown-loop sets the block reading's linear loop; the "
                               "sliding windows are drawn against the design's")
        if args.air_relative_rates:
            raise HarnessError("--air-relative-rates sets the block reading's derivatives; the "
                               "sliding windows' identified models use the measured rates")
        return _sliding(args)
    if args.window_periods is not None or args.step_s is not None:
        raise HarnessError("--window-periods and --step-s set the sliding windows: add "
                           "--sliding")
    from harness.flight.identified_run import identify_folder

    result = identify_folder(folder, args.draws, args.at_mean_airspeed, args.air_relative_rates,
                             args.estimator, args.flown_loop)
    data = report(result)
    if not args.no_plots:
        _plots(result, folder, atomic_path)
    return _show(args, data, _print, f"plots: {folder / BODE_FILE}, {folder / NYQUIST_FILE}")


def _show(args: argparse.Namespace, data: dict, table, written: str) -> int:
    """`data` as JSON (--json) or as `table` prints it, with `written` (the files the command
    wrote) on stderr unless --no-plots; exit 0."""
    if args.json:
        print(jsonio.dumps(data, indent=1))
    else:
        table(data)
        if not args.no_plots:
            print(written, file=sys.stderr)
    return 0


def loop_pngs(result) -> dict[str, bytes]:
    """{BODE_FILE: PNG, NYQUIST_FILE: PNG} of a run's identified loops (`identify_run`)
    beside the linear prediction and the identified model's."""
    import numpy as np

    from controllers.identification.loop_margins import single_loops
    from harness.results.identification_plots import bode_png, nyquist_png

    m, lin, est = result.margins, result.linear, result.response
    loops = single_loops(m.return_ratio)
    s_diag = np.diagonal(est.response, axis1=1, axis2=2)
    sd_diag = np.diagonal(est.std, axis1=1, axis2=2)
    rel = sd_diag / np.abs(s_diag)  # l = 1/S_ii - 1: relative error of 1/S_ii, first order
    rel = rel * np.abs(1.0 + loops) / np.maximum(np.abs(loops), 1e-12)
    models = {}
    for label, pred in (("linear model", lin), ("identified model", result.model and
                                                  result.model.prediction)):
        if pred is not None:
            keep = ((pred.fine_rad_s >= 0.5 * m.frequencies_rad_s[0])
                    & (pred.fine_rad_s <= 2 * m.frequencies_rad_s[-1]))
            models[label] = (pred.fine_rad_s[keep], pred.fine_single_loops[keep])
    title = f"{result.folder.parent.name}/{result.folder.name}: plant-input loops"
    return {BODE_FILE: bode_png(m.loop_names, m.frequencies_rad_s, loops, rel, models, title),
            NYQUIST_FILE: nyquist_png(m.loop_names, loops,
                                      {k: v[1] for k, v in models.items()}, title)}


def _plots(result, folder: Path, atomic_path) -> None:
    for name, png in loop_pngs(result).items():
        with atomic_path(folder / name) as tmp:
            tmp.write_bytes(png)


def sliding_report(result) -> dict:
    """The sliding-window margins of a run as JSON-ready data (SI)."""
    ex, lin = result.excitation, result.linear
    windows = []
    models = result.model_windows or (None,) * len(result.windows)
    for w, changed, model in zip(result.windows, result.changed_inside, models, strict=True):
        m = w.margins
        mp = None if model is None else model.prediction
        windows.append({
            "start_s": w.start_s, "centre_s": w.centre_s, "end_s": w.end_s,
            # the loop changed inside the window: not one periodic steady state
            "fault_change_inside": changed,
            "common_delay_margin_s": m.common_delay_margin_s,
            "common_delay_margin_std_s": m.common_delay_margin_std_s,
            "disk_alpha": m.disk_alpha, "disk_alpha_std": m.disk_alpha_std,
            "model_common_delay_margin_s": None if mp is None else mp.common_delay_margin_s,
            "model_disk_alpha": None if mp is None else mp.disk_alpha,
            "loops": [{"loop": lm.loop, "delay_margin_s": lm.delay_margin_s,
                       "delay_margin_std_s": sd.delay_margin_s}
                      for lm, sd in zip(m.loops, m.loop_std, strict=True)]})
    return {"run": str(result.folder), "card": result.folder.parent.name,
            "controller": result.folder.name, "law": result.law,
            "channels": list(ex.channels), "window_s": ex.window_frames * ex.dt_s,
            "window_periods": result.periods, "step_s": result.step_s,
            "fault_changes": [{"t_s": t, "faults": what} for t, what in result.fault_changes],
            "linear": None if lin is None else {"common_delay_margin_s": lin.common_delay_margin_s,
                                                "disk_alpha": lin.disk_alpha},
            "model_loop": result.model_loop,
            "windows": windows}


def _print_sliding(data: dict) -> None:
    span = data["window_periods"] * data["window_s"]
    print(f"run {data['run']} ({data['law']}): margins over sliding windows of "
          f"{data['window_periods']} OMS periods ({span:g} s), every {data['step_s']:g} s "
          f"(identified +- 1 sigma; sim time s)")
    for c in data["fault_changes"]:
        print(f"  faults from t = {c['t_s']:g} s: {c['faults']}")
    loops = data["channels"]
    print(f"  {'window s':>13s} {'centre':>7s} {'delay margin s':>16s} {'disk alpha':>15s}   "
          + "  ".join(f"{'delay ' + n:>15s}" for n in loops) + "   model delay / alpha")
    for w in data["windows"]:
        per_loop = "  ".join(f"{_pm(lp['delay_margin_s'], lp['delay_margin_std_s'], '.3f'):>15s}"
                             for lp in w["loops"])
        mark = "*" if w["fault_change_inside"] else " "
        print(f"  {w['start_s']:6.1f}-{w['end_s']:<6.1f} {w['centre_s']:7.1f} "
              f"{_pm(w['common_delay_margin_s'], w['common_delay_margin_std_s'], '.3f'):>16s} "
              f"{_pm(w['disk_alpha'], w['disk_alpha_std'], '.3f'):>15s} {mark} {per_loop}   "
              f"{_num(w['model_common_delay_margin_s'], '.3f')} / "
              f"{_num(w['model_disk_alpha'], '.3f')}")
    if any(w["fault_change_inside"] for w in data["windows"]):
        print("  * the faults changed inside the window: the loop was not one steady state")
    lin = data["linear"]
    if lin is not None:
        print(f"  linear model (undamaged design): common delay margin "
              f"{_num(lin['common_delay_margin_s'], '.3f')} s, disk alpha "
              f"{_num(lin['disk_alpha'], '.3f')}")
    print(f"  identified model: {data['model_loop']}")


def sliding_plot(runs: dict[str, dict], title: str) -> bytes:
    """One PNG of the sliding margins of `runs` ({label: `sliding_report` data}, all of one
    card, so their fault changes are the first's)."""
    import numpy as np

    from harness.results.identification_plots import sliding_png

    def values(data: dict, key: str) -> np.ndarray:
        return np.array([np.nan if w[key] is None else w[key] for w in data["windows"]],
                        dtype=float)

    def named(label: str, data: dict) -> str:
        return label if data["law"] in (label, "") else f"{label} ({data['law']})"

    series = {named(label, d): {
        "t_s": values(d, "centre_s"), "delay_s": values(d, "common_delay_margin_s"),
        "delay_std_s": values(d, "common_delay_margin_std_s"), "alpha": values(d, "disk_alpha"),
        "alpha_std": values(d, "disk_alpha_std"),
        "changed": np.array([w["fault_change_inside"] for w in d["windows"]], dtype=bool),
        "model_delay_s": values(d, "model_common_delay_margin_s"),
        "model_alpha": values(d, "model_disk_alpha")}
        for label, d in runs.items()}
    linear = {named(label, d): {"delay_s": d["linear"]["common_delay_margin_s"],
                                "alpha": d["linear"]["disk_alpha"]}
              for label, d in runs.items() if d["linear"] is not None}
    first = next(iter(runs.values()))
    onsets = [(c["t_s"], c["faults"]) for c in first["fault_changes"]]
    span = first["window_periods"] * first["window_s"]
    return sliding_png(series, f"windows of {span:g} s every {first['step_s']:g} s", onsets,
                       linear, title)


def _sliding(args: argparse.Namespace) -> int:
    from controllers.identification.sliding_window import DEFAULT_PERIODS
    from harness.core.files import write_bytes, write_text
    from harness.flight.identified_run import sliding_with_model

    periods = DEFAULT_PERIODS if args.window_periods is None else args.window_periods
    result = sliding_with_model(args.run, periods, args.step_s, args.draws, args.estimator)
    data = sliding_report(result)
    if not args.no_plots:
        title = f"{data['card']}/{data['controller']}: plant-input margins over sliding windows"
        write_bytes(args.run / SLIDING_FILE, sliding_plot({data["controller"]: data}, title))
        write_text(args.run / SLIDING_DATA, jsonio.dumps(data, indent=1) + "\n")
    return _show(args, data, _print_sliding, f"plot: {args.run / SLIDING_FILE}")
