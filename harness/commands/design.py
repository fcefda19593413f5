"""`harness design`: trim and linearize the T2, design the AirSTAR laws, write the design file.

    harness design --alt-ft 800 --alpha-deg 3 --out design.json [--json]

The design (controllers.design.Design, JSON) is what a ground process loads without JSBSim;
`load_design` reads one back and refuses a design for another aircraft with one line.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from controllers.analysis import adaptive_loop_margins
from controllers.design import AXES, DESIGN_STATES, Design, design_airstar
from controllers.errors import ControllerInputError
from harness.errors import HarnessError

AIRSTAR_ALT_FT = 800.0     # the AirSTAR flight-test condition (Section 4.8)
AIRSTAR_ALPHA_DEG = 3.0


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
                   help="multiply the seed's Gamma_kappa2 of DF-MRAC (eq 153) by this (default 1; "
                        "the printed analysis shows the delay margin it leaves)")
    p.add_argument("--kappa-e", type=float, default=None,
                   help="kappa_12 = kappa_22 of eqs 154-155 (default: the seed's 0.05)")
    p.add_argument("--out", type=Path, default=None, help="write the design JSON here")
    p.add_argument("--json", action="store_true",
                   help="print exactly one JSON object (reference_model, baseline) instead")
    p.set_defaults(func=run_design)


def t2_design(alt_ft: float = AIRSTAR_ALT_FT, alpha_deg: float | None = AIRSTAR_ALPHA_DEG,
              airspeed_ft_s: float | None = None, sim=None, gamma_scale: float = 1.0,
              kappa_e: float | None = None) -> Design:
    """Trim the T2, linearize it and build the design (raises HarnessError on bad input)."""
    from harness.trim import trim

    if airspeed_ft_s is not None:
        alpha_deg = None
    return design_from_trim(trim(alt_ft, alpha_deg=alpha_deg, airspeed_ft_s=airspeed_ft_s,
                                 sim=sim), sim, gamma_scale, kappa_e)


def design_from_trim(tp, sim=None, gamma_scale: float = 1.0, kappa_e: float | None = None,
                     **design_options) -> Design:
    """The design at a harness.trim.TrimPoint, from harness.linearize (HarnessError on failure).

    design_options go to controllers.design.design_airstar (channels, ganging, weights, ...).
    """
    from harness.linearize import linearize
    from harness.sim import SENSOR_FIELDS

    if not (gamma_scale > 0.0 and math.isfinite(gamma_scale)):
        raise HarnessError(f"--gamma-scale must be > 0, got {gamma_scale}")
    if kappa_e is not None and not (kappa_e > 0.0 and math.isfinite(kappa_e)):
        raise HarnessError(f"--kappa-e must be > 0 (eqs 142-143), got {kappa_e}")
    lm = linearize(tp, sim)
    condition = {"alt_ft": float(tp.alt_ft), "alpha_deg": float(tp.alpha_deg),
                 "airspeed_ft_s": float(tp.airspeed_ft_s), "theta_deg": float(tp.theta_deg),
                 "damage_case": int(tp.damage_case)}
    try:
        design = design_airstar(np.asarray(lm.A), np.asarray(lm.B), tuple(lm.states),
                                tuple(lm.inputs), _trim_plant(tp),
                                np.asarray(tp.surfaces, dtype=float), float(tp.throttle),
                                tuple(SENSOR_FIELDS), condition, **design_options)
        if gamma_scale != 1.0:
            gam = tuple(float(g) for g in gamma_scale * design.gamma_kappa2())
            design = design.with_params(dfmrac=replace(design.dfmrac, gamma_kappa2=gam))
        if kappa_e is not None:
            design = design.with_params(dfmrac=replace(design.dfmrac, kappa12=float(kappa_e),
                                                       kappa22=float(kappa_e)))
        return design
    except ControllerInputError as exc:
        raise HarnessError(f"design at {tp.alt_ft:g} ft: {exc}") from None


def _trim_plant(tp) -> np.ndarray:
    """u v w (m/s), p q r (rad/s) at the trim point (the first 6 of harness.sim.STATE_NAMES)."""
    from harness.sim import STATE_NAMES

    x = tp.state.as_array()
    return np.array([x[STATE_NAMES.index(s)] for s in ("u", "v", "w", "p", "q", "r")])


def load_design(path: Path, aircraft: str = "gtm_t2") -> Design:
    """Read a design file; one-line HarnessError if missing, malformed or for another aircraft."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise HarnessError(f"cannot read design {path}: {exc.strerror}") from None
    try:
        return Design.from_json(text, aircraft)
    except ControllerInputError as exc:
        raise HarnessError(f"{path}: {exc}") from None


def _finite(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def summary(design: Design) -> dict:
    """The --json object: reference_model (poles as [re, im]) and baseline (gains, margins)."""
    poles = sorted(design.reference_poles, key=lambda z: (z.real, z.imag))
    return {
        "aircraft": design.aircraft,
        "condition": design.condition,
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


def _print_text(design: Design, out: Path | None) -> None:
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
    if out is not None:
        print(f"design written to {out}")


def _print_disk(label: str, m) -> None:
    print(f"  {label:20s} disk margin +-{_fmt(m.gain_margin_db, '.2f')} dB, "
          f"+-{m.phase_margin_deg:.1f} deg (alpha {m.alpha:.3f} at {m.critical_rad_s:.3g} rad/s),"
          f" common input delay margin {_fmt(m.common_delay_margin_s, '.3f')} s")


def run_design(args: argparse.Namespace) -> int:
    design = t2_design(args.alt_ft, args.alpha_deg, args.airspeed_ft_s,
                       gamma_scale=args.gamma_scale, kappa_e=args.kappa_e)
    if args.out is not None:
        try:
            Path(args.out).write_text(design.to_json())
        except OSError as exc:
            raise HarnessError(f"cannot write {args.out}: {exc.strerror}") from None
    if args.json:
        print(json.dumps(summary(design)))
    else:
        _print_text(design, args.out)
    return 0
