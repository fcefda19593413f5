"""Aircraft sub-commands: trim, linearize, generate-model."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from harness.core import jsonio
from harness.core.errors import HarnessError
from harness.core.paths import AIRCRAFT_ROOT, T2_MODEL_NAME, shared_data_dir


def _add_condition(p: argparse.ArgumentParser) -> None:
    p.add_argument("--alt-ft", type=float, required=True, help="altitude [ft]")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--alpha-deg", type=float, help="angle of attack [deg]")
    g.add_argument("--airspeed-ft-s", type=float, help="true airspeed [ft/s]")
    p.add_argument("--damage", type=int, default=0,
                   help="NASA damage case 1..6 (0 = none): Rudder Off, Vertical Tail Off, "
                        "Left Outboard Flap Off, Left Wingtip(25%%) Off, Left Elevator Off, "
                        "Left Stabilizer Off")
    p.add_argument("--aircraft-dir", type=Path, default=None,
                   help="folder holding <model>/<model>.xml (default: the repo's aircraft/)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("trim", help="straight-and-level trim of the T2")
    _add_condition(p)
    p.set_defaults(func=_cmd_trim)
    p = subparsers.add_parser("linearize", help="trim, linearize, and list the modes")
    _add_condition(p)
    p.set_defaults(func=_cmd_linearize)
    p = subparsers.add_parser("generate-model",
                              help="regenerate aircraft/gtm_t2 from NASA's T2 data")
    p.add_argument("--data", type=Path, default=None,
                   help="NASA data folder (default ../shared/data/gtm_t2 or $GTM_T2_DATA)")
    p.add_argument("--out", type=Path, default=AIRCRAFT_ROOT / T2_MODEL_NAME,
                   help="folder the JSBSim model files are written to (default: the "
                        "harness's aircraft/gtm_t2, which a test checks against this output)")
    p.set_defaults(func=_cmd_generate)


def _solve(args: argparse.Namespace, with_model: bool) -> dict:
    from harness.aircraft.linearize import linearize, modes
    from harness.aircraft.sim import T2Sim
    from harness.aircraft.trim import trim

    sim = T2Sim(aircraft_dir=args.aircraft_dir)
    tp = trim(args.alt_ft, alpha_deg=args.alpha_deg, airspeed_ft_s=args.airspeed_ft_s,
              damage=args.damage, sim=sim)
    lm = linearize(tp, sim=sim)
    out = {"trim": tp.to_dict(), "states": list(lm.states), "inputs": list(lm.inputs),
           "A": lm.A.tolist(), "B": lm.B.tolist(), "modes": [m.to_dict() for m in modes(lm)]}
    if with_model:
        out.update({"outputs": list(lm.outputs), "C": lm.C.tolist(), "D": lm.D.tolist()})
    return out


def _print_trim(t: dict) -> None:
    print(f"Trim, straight and level at {t['alt_ft']:g} ft"
          + (f", damage case {t['damage_case']}" if t["damage_case"] else ""))
    rows = [("airspeed", t["airspeed_ft_s"], "ft/s"), ("alpha", t["alpha_deg"], "deg"),
            ("sideslip", t["beta_deg"], "deg"),
            ("theta", t["theta_deg"], "deg"), ("bank", t["phi_deg"], "deg"),
            ("elevator", t["elevator_deg"], "deg"), ("aileron", t["aileron_deg"], "deg"),
            ("rudder", t["rudder_deg"], "deg"), ("throttle", t["throttle"], "(0..1)"),
            ("residual", t["residual"], "(max |accel|, SI)")]
    for name, v, unit in rows:
        print(f"  {name:<10} {v:>12.6g} {unit}")


def _print_modes(ms: list[dict]) -> None:
    print("\nModes")
    print(f"  {'mode':<14} {'freq [Hz]':>10} {'damping':>9} {'time const [s]':>15}")
    for m in ms:
        if "freq_hz" in m:
            print(f"  {m['name']:<14} {m['freq_hz']:>10.4f} {m['damping']:>9.4f} {'':>15}")
        else:
            print(f"  {m['name']:<14} {'':>10} {'':>9} {m['time_constant_s']:>15.4f}")


def _print_matrix(name: str, M: list, rows: list[str], cols: list[str]) -> None:
    print(f"\n{name} (rows: {', '.join(rows)})")
    print("  " + " ".join(f"{c[:9]:>10}" for c in cols))
    for r, row in zip(rows, np.asarray(M), strict=True):
        print("  " + " ".join(f"{v:>10.4g}" for v in row) + f"  {r}")


def _report(args: argparse.Namespace, with_model: bool) -> int:
    """Trim (and, for `linearize`, the matrices) as text or as one JSON object."""
    out = _solve(args, with_model=with_model)
    if args.json:
        jsonio.dump(out, sys.stdout)
        print()
        return 0
    _print_trim(out["trim"])
    if with_model:
        print("\nStates: u v w [m/s], p q r [rad/s], phi theta psi [rad], h [m]; "
              "inputs: surfaces [rad], throttle [0..1]")
        _print_matrix("A", out["A"], out["states"], out["states"])
        _print_matrix("B", out["B"], out["states"], out["inputs"])
    _print_modes(out["modes"])
    return 0


def _cmd_trim(args: argparse.Namespace) -> int:
    return _report(args, with_model=False)


def _cmd_linearize(args: argparse.Namespace) -> int:
    return _report(args, with_model=True)


def _cmd_generate(args: argparse.Namespace) -> int:
    from harness.aircraft import modelgen

    data = args.data or shared_data_dir()
    if not (data / "t2_aero.npz").is_file():
        raise HarnessError(f"no NASA T2 data at {data} (t2_aero.npz missing)")
    files = modelgen.generate(data)
    modelgen.write(args.out, files)
    for rel, text in files.items():
        print(f"wrote {args.out / rel} ({len(text)} bytes)")
    return 0

