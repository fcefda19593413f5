"""`harness design`: trim and linearize the T2, design the AirSTAR laws, write the design file.

    harness design --alt-ft 800 --alpha-deg 3 --out design.json [--json]

The design (controllers.design.Design, JSON) is what a ground process loads without JSBSim;
`load_design` reads one back and refuses a design for another aircraft with one line.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from controllers.analysis import adaptive_loop_margins
from controllers.design import AXES, DESIGN_STATES
from harness.core import jsonio
from harness.core.errors import HarnessError
from harness.flight.design import AIRSTAR_ALPHA_DEG, AIRSTAR_ALT_FT, DesignReport, design_report


def register(subparsers: argparse._SubParsersAction) -> None:
    """Register `harness design`."""
    p = subparsers.add_parser(
        "design", help="design baseline LQR-PI, DF-MRAC+ALR and MRAC from the T2 linearization",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--alt-ft", type=float, default=AIRSTAR_ALT_FT,
                   help="trim altitude, ft (default 800, the AirSTAR condition)")
    p.add_argument("--alpha-deg", type=float, default=AIRSTAR_ALPHA_DEG,
                   help="trim angle of attack, deg (default 3)")
    p.add_argument("--airspeed-ft-s", type=float, default=None,
                   help="trim airspeed, ft/s (instead of --alpha-deg)")
    p.add_argument("--gamma-scale", type=float, default=1.0,
                   help="multiply the flight gain set's Gamma_kappa2 of DF-MRAC (eq 153) by this "
                        "(default 1; the printed analysis shows the delay margin it leaves)")
    p.add_argument("--kappa-e", type=float, default=None,
                   help="kappa_12 = kappa_22 of eqs 154-155 (default: the seed's 0.05)")
    p.add_argument("--out", type=Path, default=None, help="write the design JSON here")
    p.add_argument("--json", action="store_true",
                   help="print exactly one JSON object (requirements, reference_model, "
                        "baseline, adaptive, fault_modes) instead")
    p.set_defaults(func=run_design)


def _finite(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def summary(report: DesignReport) -> dict:
    """The --json object: requirements [{name, value, limit, met, ...}], reference_model
    (poles as [re, im]), baseline (gains, margins), adaptive, fault_modes."""
    design = report.design
    poles = sorted(design.reference_poles, key=lambda z: (z.real, z.imag))
    return {
        "aircraft": design.aircraft,
        "condition": design.condition,
        "requirements": [r.to_dict() for r in report.requirements],
        "requirements_met": all(r.met for r in report.requirements),
        "gain_set": {"name": design.gain_set, "gamma_kappa2": list(design.gamma_kappa2())},
        "loop": {"actuator_hz": design.loop.actuator_hz, "delay_s": design.loop.delay_s,
                 "filter_hz": design.loop.filter_hz},
        "delay_margins_s": {"baseline": _finite(report.baseline_margin_s),
                            "dfmrac_alr": _finite(report.adaptive_margin_s)},
        "fault_modes": report.fault_modes,
        "reference_model": {"poles": [[float(z.real), float(z.imag)] for z in poles],
                            "states": list(DESIGN_STATES)},
        "baseline": {
            "k1": design.k1.tolist(),
            "allocation": {c: row for c, row in zip(design.channels, design.allocation.tolist(),
                                                    strict=True)},
            "margins": [{"loop": m.loop, "gain_margin_db": _finite(m.gain_margin_db),
                         "phase_margin_deg": _finite(m.phase_margin_deg),
                         "delay_margin_s": _finite(m.delay_margin_s),
                         "crossover_rad_s": _finite(m.crossover_rad_s)}
                        for m in design.margins],
            "margins_null_means": "no crossing: that margin is infinite",
            "axis_margins": [m.to_dict() for m in design.axis_margins],
            "disk_margins": {k: m.to_dict() for k, m in design.disk_margins.items()},
        },
        "adaptive": {law: {"disk_margin": adaptive_loop_margins(design, law)["disk"].to_dict()}
                     for law in ("dfmrac_alr", "mrac")},
    }


def _fmt(v: float | None, spec: str) -> str:
    return "inf" if v is None else format(v, spec)


def _print_text(report: DesignReport, out: Path | None) -> None:
    design = report.design
    c = design.condition
    print(f"AirSTAR design for {design.aircraft} at {c['alt_ft']:g} ft, alpha "
          f"{c['alpha_deg']:.2f} deg, {c['airspeed_ft_s']:.1f} ft/s")
    print("baseline LQR-PI gains K1 (u_n = -K1 x; rows roll pitch yaw, rad/s^2 per SI state):")
    print("        " + " ".join(f"{s:>8s}" for s in DESIGN_STATES))
    for axis, row in zip(AXES, design.k1, strict=True):
        print(f"  {axis:5s} " + " ".join(f"{v:8.3f}" for v in row))
    print("allocation G (rad of channel per rad/s^2 of roll pitch yaw):")
    for name, row in zip(design.channels, design.allocation, strict=True):
        print(f"  {name:15s} " + " ".join(f"{v:9.5f}" for v in row))
    print("reference model poles (A_m = A - B G K1):")
    for z in sorted(design.reference_poles, key=lambda z: (z.real, z.imag)):
        print(f"  {z.real:9.3f} {z.imag:+9.3f}j")
    print("loops broken at the plant input (one channel open, the others closed):")
    print(f"  {'loop':15s} {'GM dB':>8s} {'PM deg':>8s} {'wc rad/s':>9s} {'delay s':>8s}")
    for m in design.margins + design.axis_margins:
        print(f"  {m.loop:15s} {_fmt(m.gain_margin_db, '8.2f'):>8s} "
              f"{_fmt(m.phase_margin_deg, '8.1f'):>8s} {_fmt(m.crossover_rad_s, '9.3f'):>9s} "
              f"{_fmt(m.delay_margin_s, '8.3f'):>8s}")
    print("  (roll/pitch/yaw rows: loops broken at the effective control u_n)")
    for k, m in design.disk_margins.items():
        _print_disk(f"all {k} at once", m)
    print("baseline + adaptive element, linearized about trim (all channels at once):")
    for law in ("dfmrac_alr", "mrac"):
        _print_disk(law, adaptive_loop_margins(design, law)["disk"])
    print(f"vehicle loop: {design.loop.actuator_hz:g} Hz actuators, "
          f"{1000 * design.loop.delay_s:.1f} ms delay, {design.loop.filter_hz:g} Hz "
          f"anti-aliasing; DF-MRAC gain set {design.gain_set!r}, Gamma_kappa2 "
          + " ".join(f"{g:.4g}" for g in design.gamma_kappa2()))
    print("baseline closed-loop modes (zeta at omega rad/s), nominal and under the faults:")
    for label, modes in report.fault_modes.items():
        print(f"  {label:40s} " + "  ".join(
            f"{k} {m['damping']:.3f} at {m['omega_rad_s']:.2f}" for k, m in modes.items()))
    print("requirements:")
    for r in report.requirements:
        print(f"  {r.name:45s} {_fmt(r.value, '9.4f'):>9s} {r.sense} {r.limit:<8.4g} "
              f"{'met' if r.met else 'NOT MET'}")
    if out is not None:
        print(f"design written to {out}")


def _print_disk(label: str, m) -> None:
    print(f"  {label:20s} disk margin +-{_fmt(m.gain_margin_db, '.2f')} dB, "
          f"+-{m.phase_margin_deg:.1f} deg (alpha {m.alpha:.3f} at {m.critical_rad_s:.3g} rad/s,"
          f" each input independently; one coupled perturbation: alpha "
          f"{m.unstructured_alpha:.3f}, +-{_fmt(m.unstructured_gain_margin_db, '.2f')} dB, "
          f"+-{m.unstructured_phase_margin_deg:.1f} deg), common input delay margin "
          f"{_fmt(m.common_delay_margin_s, '.3f')} s")


def run_design(args: argparse.Namespace) -> int:
    report = design_report(args.alt_ft, args.alpha_deg, args.airspeed_ft_s,
                           gamma_scale=args.gamma_scale, kappa_e=args.kappa_e)
    design = report.design
    if args.out is not None:
        try:
            Path(args.out).write_text(jsonio.dumps(design.to_dict(), indent=1))
        except OSError as exc:
            raise HarnessError(f"cannot write {args.out}: {exc.strerror}") from None
    if args.json:
        print(jsonio.dumps(summary(report)))
    else:
        _print_text(report, args.out)
    return 0
