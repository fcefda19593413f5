"""The undamaged OMS card over turbulence seeds: how far one maneuver's margins scatter.

Flies `test_cards/identification/oms_undamaged.yaml` with the baseline alone, once per
turbulence seed (and once in calm air), and reads each run as `harness identify` does: the
common delay margin read off the measured loop (with its 1 sigma) and that of the identified
model (the design's law around the T2 with the estimated derivatives,
`harness.flight.identified_model`): on the measured body rates by least squares and by
instrumental variables, and on the aero model's air-relative rates by least squares.
Against the flown bisection's margin it counts the seeds within 15 % (issue 35's target),
and it prints which row's estimates move the model's margin.

    python -m harness.research.identification_seeds OUT [--seeds 3501 3511 ...] [--draws N]
        [--json]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.core import jsonio
from harness.core.errors import HarnessError
from harness.flight.identification import MARGIN_DRAWS

CARD = Path(__file__).resolve().parents[2] / "test_cards" / "identification" / "oms_undamaged.yaml"
# the seeds of the guide's table (docs/guide/flight-test-identification.md)
SEEDS = (3501, 3511, 3521, *range(4000, 4012))
FLOWN_S = 0.185      # the flown bisection's common delay margin of the baseline (the guide)
TOLERANCE = 0.15


@dataclass(frozen=True)
class SeedReading:
    """One run's common delay margins (s; None: no crossing) and their 1 sigma."""

    seed: int | None            # None: calm air
    loop_s: float | None
    loop_std_s: float | None
    model_s: float | None
    model_std_s: float | None


def fly_seeds(out: Path, seeds: tuple[int, ...] = SEEDS) -> dict[int | None, Path]:
    """{seed (None: calm): the baseline's run folder} of the card flown in-process into
    `out`, with the baseline its only controller and the card's turbulence under each seed."""
    import yaml

    from harness.campaigns.suite import fly_card
    from harness.cards.loading import parse_card
    from harness.flight import record

    base = yaml.safe_load(CARD.read_text())
    base["controllers"] = [c for c in base["controllers"] if c["law"] == "baseline"]
    base["pass_criteria"] = [c for c in base.get("pass_criteria", [])
                             if c["expr"].startswith("baseline.")]
    folders = {}
    for seed in (*seeds, None):
        doc = dict(base, id="oms-calm" if seed is None else f"oms-seed-{seed}")
        doc["environment"] = ({"seed": base["environment"]["seed"]} if seed is None else
                              dict(base["environment"], seed=seed))
        card = parse_card(yaml.safe_dump(doc, sort_keys=False), f"{doc['id']}.yaml")
        fly_card(card, out, "in_process", telemetry=None)
        folders[seed] = record.run_dir(out, doc["id"], "baseline")
    return folders


# the readings: (name, air-relative rates, estimator)
READINGS = (("measured_iv", False, "iv"), ("measured_ols", False, "ols"),
            ("air_relative_ols", True, "ols"))


def read_seeds(folders: dict[int | None, Path], air_relative: bool = False,
               draws: int = MARGIN_DRAWS, estimator: str = "iv") -> list[SeedReading]:
    """Each run read as `harness identify` reads it (`identify_folder`) with `draws` draws,
    the derivatives by `estimator`."""
    from harness.flight.identified_run import identify_folder

    out = []
    for seed, folder in folders.items():
        r = identify_folder(folder, draws, air_relative=air_relative, estimator=estimator)
        model = r.model
        out.append(SeedReading(seed, r.margins.common_delay_margin_s,
                               r.margins.common_delay_margin_std_s,
                               None if model is None else model.prediction.common_delay_margin_s,
                               None if model is None else model.common_delay_margin_std_s))
    return out


def row_split(folders: dict[int | None, Path]) -> dict[str, list[float | None]]:
    """{rows: the identified model's common delay margin (s) per turbulence seed} with the
    least-squares estimates of the pitch row alone, the roll row alone and both (measured
    rates; the other row the prior's own): which row's estimates carry least squares' bias."""
    from controllers.design import Design
    from harness.aircraft.sim import T2Sim
    from harness.flight import record
    from harness.flight.design import command_path
    from harness.flight.identification import DESIGN_FILE, RunExcitation, estimate_derivatives
    from harness.flight.identification_truth import trim_geometry, trim_of
    from harness.flight.identified_model import model_margins, model_prior
    from harness.flight.identified_run import surface_delays

    sim = T2Sim()
    out: dict[str, list[float | None]] = {"pitch": [], "roll": [], "both": []}
    for seed, folder in folders.items():
        if seed is None:
            continue
        manifest, history = record.read_run(folder)
        ex = RunExcitation.from_manifest(folder, manifest)
        tp = trim_of(manifest["trim"], sim)
        rows = estimate_derivatives(history, ex, manifest["trim"], trim_geometry(tp, sim), folder)
        prior = model_prior(tp, sim)
        design = Design.from_json((folder / DESIGN_FILE).read_text())
        nominal, actuator_hz = command_path()                # as `harness identify` reads it
        latency = surface_delays(history, ex, manifest["trim"]["surfaces"], design,
                                 actuator_hz, folder) - nominal
        for name, keys in (("pitch", ("m",)), ("roll", ("l",)), ("both", ("m", "l"))):
            m = model_margins(design, "baseline", ex.channels, np.array([1.0]), prior,
                              {k: rows[k] for k in keys}, latency, draws=0)
            out[name].append(m.prediction.common_delay_margin_s)
    return out


def summary(readings: list[SeedReading], flown_s: float = FLOWN_S) -> dict[str, dict]:
    """Over the turbulence seeds: median, sd, range and the count within 15 % of `flown_s`
    and within 2 sigma of it, of the loop's and the model's margins."""
    out = {}
    for name in ("loop", "model"):
        pairs = [(getattr(r, f"{name}_s"), getattr(r, f"{name}_std_s")) for r in readings
                 if r.seed is not None]
        values = np.array([np.nan if v is None else v for v, _ in pairs])
        sigmas = np.array([np.nan if s is None else s for _, s in pairs])
        out[name] = {"median_s": float(np.nanmedian(values)),
                     "sd_s": float(np.nanstd(values, ddof=1)) if len(values) > 1 else None,
                     "min_s": float(np.nanmin(values)), "max_s": float(np.nanmax(values)),
                     "within_15_percent": int(np.sum(np.abs(values / flown_s - 1) <= TOLERANCE)),
                     "within_2_sigma": int(np.sum(np.abs(values - flown_s) <= 2 * sigmas)),
                     "seeds": len(values)}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m harness.research.identification_seeds",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("out", type=Path, help="results folder for the runs (created)")
    p.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    p.add_argument("--draws", type=int, default=MARGIN_DRAWS,
                   help=f"harness identify's --draws (default {MARGIN_DRAWS})")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if args.draws < 2:
        p.error(f"--draws must be at least 2, not {args.draws}")
    try:
        folders = fly_seeds(args.out, tuple(args.seeds))
        data = {}
        for name, air_relative, estimator in READINGS:
            readings = read_seeds(folders, air_relative, args.draws, estimator)
            data[name] = {"runs": [r.__dict__ for r in readings],
                          "summary": summary(readings)}
        data["rows"] = row_split(folders)
    except HarnessError as exc:
        print(f"identification_seeds: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(jsonio.dumps(data, indent=1))
        return 0
    for name, air_relative, estimator in READINGS:
        block = data[name]
        print(f"body rates: {'air-relative' if air_relative else 'measured'}, derivatives by "
              f"{estimator} (against the flown {FLOWN_S} s)")
        for r in block["runs"]:
            seed = "calm" if r["seed"] is None else str(r["seed"])
            print(f"  {seed:>6}  loop {_pm(r['loop_s'], r['loop_std_s'])}  model "
                  f"{_pm(r['model_s'], r['model_std_s'])}")
        for name, s in block["summary"].items():
            sd = "-" if s["sd_s"] is None else f"{s['sd_s']:.3f}"
            print(f"  {name:5s} median {s['median_s']:.3f} sd {sd} "
                  f"({s['min_s']:.3f}-{s['max_s']:.3f}); within 15 %: {s['within_15_percent']} "
                  f"of {s['seeds']}; within 2 sigma: {s['within_2_sigma']} of {s['seeds']}")
    print("identified model, measured rates, least squares, with the estimates of one row (the "
          "other the prior's):")
    for name, values in data["rows"].items():
        v = np.array([np.nan if x is None else x for x in values])
        print(f"  {name:5s} median {np.nanmedian(v):.3f} ({np.nanmin(v):.3f}-{np.nanmax(v):.3f}); "
              f"within 15 %: {int(np.sum(np.abs(v / FLOWN_S - 1) <= TOLERANCE))} of {v.size}")
    return 0


def _pm(x: float | None, s: float | None) -> str:
    return "none" if x is None else f"{x:.3f} +- {'-' if s is None else format(s, '.3f')}"


if __name__ == "__main__":
    sys.exit(main())
