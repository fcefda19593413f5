"""A run folder read as `harness identify` reads it: `identification.identify_run` with the
simulation's truth of the derivatives, the linear loop of the card's faults at mid-record,
and the margins of the design's law around the identified model
(`harness.flight.identified_model`).
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd

from controllers.design import Design
from controllers.identification.equation_error import ESTIMATORS
from controllers.identification.errors import IdentificationInputError
from controllers.identification.time_delay import path_delays
from harness.aircraft.sim import FT, SEGMENTS, T2Sim
from harness.aircraft.trim import TrimPoint, trim
from harness.cards.excitation import channel_directions
from harness.cards.loading import load_card
from harness.core.errors import HarnessError
from harness.flight import record
from harness.flight.design import command_path
from harness.flight.faulted_loop import card_plant, design_plant
from harness.flight.flown_loop import FlownChain, flown_card_plant, model_plant
from harness.flight.identification import (
    DESIGN_FILE,
    LINEAR_LAWS,
    ModelMargins,
    RunExcitation,
    RunIdentification,
    design_channel_set,
    estimate_derivatives,
    identify_run,
    run_column,
)
from harness.flight.identification_truth import trim_geometry, trim_of, true_derivatives
from harness.flight.identified_model import (
    MODEL_DRAWS,
    ModelPrior,
    closed_loop_instruments,
    model_margins,
    model_prior,
)
from harness.flight.sliding_identification import SlidingIdentification, sliding_run


def card_of(folder: Path, manifest: dict):
    """The card the run flew (its faults set the truth and the linear loop): the copy the run
    kept, else the manifest's card file; None if neither can be read."""
    for path in (folder / record.CARD_TEXT_FILE, manifest.get("card_file")):
        if path and Path(path).is_file():
            try:
                return load_card(path)
            except HarnessError:
                continue
    return None


def surface_delays(history: pd.DataFrame, ex: RunExcitation, trim_deg: dict, design: Design,
                   actuator_hz: float, folder: Path = Path(".")) -> np.ndarray:
    """(n,) s: the measured delay of each excitation channel from its command at the plant
    input (``u_plant_<ch>``) to its surfaces' positions (``<segment>_pos`` from trim, projected
    on the channel as the command is), over the analysed windows at the channel's own lines,
    the first-order actuator at `actuator_hz` (Hz) taken out."""
    n0, n1 = ex.analysed
    column = partial(run_column, history, folder=folder, n1=n1)
    projection = np.linalg.pinv(channel_directions(list(ex.channels),
                                                   design_channel_set(design)))   # (n, 16)
    trim = np.radians([trim_deg[s] for s in SEGMENTS])
    pos = np.column_stack([column(f"{s}_pos")[n0:n1] for s in SEGMENTS])
    u = np.column_stack([column(f"u_plant_{c}")[n0:n1] for c in ex.channels])
    try:
        return path_delays(u, (pos - trim) @ projection.T, ex.dt_s, ex.window_frames,
                           ex.harmonics, actuator_hz)
    except IdentificationInputError as exc:
        raise HarnessError(f"run {folder}: {exc}") from None


def _check_estimator(estimator: str) -> None:
    """One-line HarnessError for an estimator not in `ESTIMATORS`."""
    if estimator not in ESTIMATORS:
        raise HarnessError(f"estimator {estimator!r}: one of {', '.join(ESTIMATORS)}")


def identify_folder(folder: Path, draws: int, at_mean_airspeed: bool = False,
                    air_relative: bool = False, estimator: str = "iv",
                    flown_loop: bool = False) -> RunIdentification:
    """`identify_run` of a run folder with the truth of its derivatives, the linear loop of the
    card's faults at mid-record (at the analysed windows' mean airspeed with
    `at_mean_airspeed`; as flown at 200 Hz, `harness.flight.flown_loop`, with `flown_loop`),
    the derivatives on the air-relative body rates with `air_relative`,
    by `estimator` ("iv": instrumental variables with the prior's closed-loop response to
    the OMS as instruments, `identified_model.closed_loop_instruments`), and the identified
    model's margins (at most `MODEL_DRAWS` of `draws`)."""
    _check_estimator(estimator)
    folder = Path(folder)
    manifest, history = record.read_run(folder)
    ex = RunExcitation.from_manifest(folder, manifest)
    trim_deg = manifest.get("trim")
    if not isinstance(trim_deg, dict):
        raise HarnessError(f"run {folder}: the manifest has no trim")
    sim = T2Sim()
    tp = trim_of(trim_deg, sim)
    geometry = trim_geometry(tp, sim)
    card = card_of(folder, manifest)
    n0, n1 = ex.analysed
    t_mid = 0.5 * (n0 + n1) * ex.dt_s
    truth = true_derivatives(tp, sim, card, t_mid)
    prior = model_prior(tp, sim)
    faults = card.faults if card is not None else []
    lin_tp, v_mean = tp, None
    if at_mean_airspeed:
        if "V" not in history.columns or len(history) < n1:
            raise HarnessError(f"run {folder} has no airspeed column V over its windows")
        v_mean = float(np.mean(history["V"].to_numpy(dtype=float)[n0:n1]))  # m/s
        lin_tp = trim(float(trim_deg["alt_ft"]), airspeed_ft_s=v_mean / FT, sim=sim)
    instruments = None
    if estimator == "iv":
        instruments = closed_loop_instruments(_design_of(folder), prior, ex.channels)
    def plant_for(design: Design):
        if flown_loop:
            return flown_card_plant(design, lin_tp, sim, card, t_mid, v_mean)
        return card_plant(design, lin_tp, sim, faults, t_mid, v_mean)

    result = identify_run(folder, truth, geometry, draws, plant_for=plant_for,
                          air_relative=air_relative, instruments=instruments)
    plant_of = None
    if flown_loop:  # the identified model's loop as flown too, at the prior's trim
        chain = FlownChain.of_card(card)

        def plant_of(design, model, delay_s, text):
            return model_plant(design, model, tp, delay_s, text, chain)
    return with_model(result, manifest, history, prior, min(draws, MODEL_DRAWS), plant_of)


def _design_of(folder: Path) -> Design:
    """The run's design (`DESIGN_FILE`); one-line HarnessError without it."""
    if not (folder / DESIGN_FILE).is_file():
        raise HarnessError(f"run {folder}: the identified derivatives' instruments need the "
                           f"run's {DESIGN_FILE}")
    return Design.from_json((folder / DESIGN_FILE).read_text())


def with_model(result: RunIdentification, manifest: dict, history: pd.DataFrame,
               prior: ModelPrior, draws: int, plant_of=None) -> RunIdentification:
    """`result` with the margins of the design's law around the prior with the run's
    estimated derivatives and its measured command-to-surface delays beyond the design's
    (`model`; `plant_of`: its loop's airframe, as `identified_model.model_margins` has it),
    and what that loop is, in words (`model_loop`; or why there is none)."""
    design_file = result.folder / DESIGN_FILE
    if not result.rows:
        return replace(result, model_loop="none: no derivatives")
    if not design_file.is_file():
        return replace(result, model_loop=f"none: the run folder has no {DESIGN_FILE}")
    model, text = run_model(history, result.excitation, manifest["trim"]["surfaces"],
                            Design.from_json(design_file.read_text()), result.law,
                            (manifest.get("controller") or {}).get("gains"), result.rows, prior,
                            draws, int(manifest.get("seed", 0)), result.folder,
                            plant_of or design_plant)
    if model is not None and plant_of is not None:
        text += "; its loop as flown at 200 Hz (frames, JSBSim's integrators)"
    return replace(result, model=model, model_loop=text)


def run_model(history: pd.DataFrame, ex: RunExcitation, trim_deg: dict, design: Design,
              law: str, gains: dict | None, rows: dict, prior: ModelPrior, draws: int,
              seed: int, folder: Path, plant_of=design_plant,
              ) -> tuple[ModelMargins | None, str]:
    """`identified_model.model_margins` of a run (its history, excitation, trim surfaces in
    deg, design, law and gains, equation-error `rows`; `plant_of` as there) with the
    command-to-surface delays measured from its surface positions beyond the design's, and
    what that loop is in words (or why there is none)."""
    nominal, actuator_hz = command_path()
    delays = surface_delays(history, ex, trim_deg, design, actuator_hz, folder)
    w = 2.0 * np.pi * np.asarray(sorted(k for ks in ex.harmonics for k in ks), dtype=float) / (
        ex.window_frames * ex.dt_s)
    try:
        model = model_margins(design, law, ex.channels, w, prior, rows, delays - nominal,
                              gains, draws, seed, plant_of)
    except ValueError as exc:
        return None, f"none: {exc}"
    if model is None:
        return None, f"none: the law {law!r} has no linearization"
    measured = ", ".join(f"{c} {1e3 * d:.1f} ms" for c, d in zip(ex.channels, delays,
                                                                 strict=True))
    return model, model_text(model, f"({measured}; the design's {1e3 * nominal:.1f} ms)")


def model_text(model: ModelMargins, delays: str) -> str:
    """What the identified model's loop is, in words, with `delays` saying what was measured
    of the command-to-surface delays."""
    return (f"the design's law on the undamaged T2 at the trim with the identified "
            f"{', '.join(model.coefficients)}, and the command-to-surface delays measured "
            f"{delays}; {model.kept}")


MODEL_METRICS = ("model_delay_margin_s", "model_disk_alpha")   # of `IDENTIFIED`


def model_metrics(history: pd.DataFrame, excitation: dict, tp: TrimPoint, design: Design,
                  law: str, gains: dict | None, seed: int) -> dict[str, float | None]:
    """The identified model's ``identified.*`` metrics of a flown history (`MODEL_METRICS`:
    its common delay margin, s, and disk margin alpha, no draws; the derivatives by
    instrumental variables, as `identify_folder`'s default) with the plan's excitation
    manifest (`harness.flight.plan.PlantExcitation.manifest`) at the card's trim `tp`; all
    None when the run ended before the last window or the model cannot be made."""
    empty = dict.fromkeys(MODEL_METRICS)
    folder = Path(".")
    ex = RunExcitation.from_manifest(folder, {"excitation": excitation})
    if law not in LINEAR_LAWS or len(history) < ex.analysed[1]:  # before JSBSim is built
        return empty
    sim = T2Sim()
    trim_deg = tp.to_dict()
    try:
        prior = model_prior(tp, sim)
        rows = estimate_derivatives(history, ex, trim_deg, trim_geometry(tp, sim), folder,
                                    instruments=closed_loop_instruments(design, prior,
                                                                        ex.channels))
        model, _ = run_model(history, ex, trim_deg["surfaces"], design, law, gains, rows,
                             prior, 0, seed, folder)
    except (IdentificationInputError, HarnessError):
        return empty
    if model is None:
        return empty
    return {"model_delay_margin_s": model.prediction.common_delay_margin_s,
            "model_disk_alpha": model.prediction.disk_alpha}


def window_excitation(result: SlidingIdentification, i: int) -> RunExcitation:
    """The run's excitation with sliding window `i` as its analysed frames (the frames before
    it standing for the dropped first window)."""
    w, ex = result.windows[i], result.excitation
    return replace(ex, start_frame=ex.analysed[0] + w.start_frame - ex.window_frames,
                   windows=w.frames // ex.window_frames + 1)


def sliding_with_model(folder: Path, periods: int, step_s: float | None, draws: int,
                       estimator: str = "iv") -> SlidingIdentification:
    """`sliding_identification.sliding_run` of a run folder with each window's identified model
    (its derivatives, by `estimator` as in `identify_folder`, and command-to-surface delays
    estimated over the window, the model's central margins, no draws) and what that loop is
    (`model_loop`)."""
    _check_estimator(estimator)
    result = sliding_run(folder, periods, step_s, draws)
    manifest, history = record.read_run(result.folder)
    design_file = result.folder / DESIGN_FILE
    if not design_file.is_file():
        return replace(result, model_loop=f"none: the run folder has no {DESIGN_FILE}")
    design = Design.from_json(design_file.read_text())
    sim = T2Sim()
    tp = trim_of(manifest["trim"], sim)
    geometry = trim_geometry(tp, sim)
    prior = model_prior(tp, sim)
    instruments = (closed_loop_instruments(design, prior, result.excitation.channels)
                   if estimator == "iv" else None)
    gains = (manifest.get("controller") or {}).get("gains")
    models, text = [], "none: no window"
    for i in range(len(result.windows)):
        ex = window_excitation(result, i)
        try:
            rows = estimate_derivatives(history, ex, manifest["trim"], geometry, result.folder,
                                        instruments=instruments)
        except IdentificationInputError as exc:
            raise HarnessError(f"run {result.folder}: {exc}") from None
        model, text = run_model(history, ex, manifest["trim"]["surfaces"], design, result.law,
                                gains, rows, prior, 0, int(manifest.get("seed", 0)),
                                result.folder)
        models.append(model)
    made = [m for m in models if m is not None]
    if made:
        text = model_text(made[0], f"over each window (the design's "
                                   f"{1e3 * command_path()[0]:.1f} ms)")
    return replace(result, model_windows=tuple(models), model_loop=text)
