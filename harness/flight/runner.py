"""The test-card runner: fly a card's controllers over the link and record each run.

Per card: trim the T2 at the card's condition, linearize, design (harness.flight.design; once
per condition and gain set in a process, `harness.flight.design_cache`), then per controller:
the worker's JSBSim T2 reset to the model as loaded (`harness.aircraft.sim.reused_sim`) with
`CardAircraft` (faults, input-channel latency, AirSTAR-style feedback, turbulence and sensor
errors on the aircraft side), the law in a ground process reached over MAVLink lockstep
(`harness.flight.closed_loop.fly`), knock-it-off limits checked every frame. After the flight
the law is replayed in-process on the exact frames it received (the codec is deterministic),
which must reproduce the commands it sent bit for bit (a run where it does not is kept, with
the verdict ``replay-mismatch`` saying where they first differ); the replay gives the
reference-model and adaptive signals for the record. `fly_unrecorded` is the same flight for
campaigns and sweeps, which keep only metrics: nothing written, no replay. A run's metrics
are `harness.flight.metrics.card_metrics` of its history and plan.

A run's folder is written in a temporary folder and renamed into place once complete
(`harness.core.files.StagedFolder`): a run folder that exists is a complete record, whatever
its verdict. A run stopped by SIGINT/SIGTERM (`harness.core.interrupt`) is recorded up to the
stop with the verdict ``interrupted``, then `Interrupted` ends the whole set; a run whose
state or commands turn non-finite ends ``diverged``; a run that flew no frame at all (ground
dead before its first frame, knock-it-off at frame 0) is recorded with its verdict and no
metrics.
"""

from __future__ import annotations

import hashlib
import itertools
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from harness.aircraft.sim import (
    SEGMENTS,
    SENSOR_FIELDS,
    T2Sim,
)
from harness.cards.card import Card, ControllerSpec
from harness.cards.limits import DIVERGED
from harness.core import interrupt, jsonio
from harness.core.errors import HarnessError
from harness.core.files import StagedFolder, write_text
from harness.flight import record
from harness.flight.card_aircraft import CardAircraft
from harness.flight.closed_loop import COMPLETED, FlightResult, fly
from harness.flight.condition import FlightCondition, controller_design
from harness.flight.control_link import LinkOptions
from harness.flight.live_display import LiveDisplay
from harness.flight.metrics import card_metrics
from harness.flight.outside_view import stream_from
from harness.flight.pacing import Pacer
from harness.flight.pilot import STICK_COLUMNS, LiveStick, RecordedStick, StickScaling
from harness.ground.kept import GroundSlot
from harness.ground.process import ExternalGround
from harness.link import codec
from harness.link import mavlink2 as wire
from harness.link.gcs import GcsUrl, endpoint
from harness.link.impair import PacketFaults
from harness.link.telemetry import DEFAULT_TELEMETRY

TRANSPORTS = ("udp", "in_process")
DESIGN_FILE = "design.json"
METRICS_FILE = "metrics.json"
INTERRUPTED = "interrupted"
# The verdict of a run whose law, replayed in-process on the frames it received, does not
# reproduce the commands it sent: the record is kept, the verdict says where they differ.
REPLAY_MISMATCH = "replay-mismatch"


@dataclass(frozen=True)
class LiveOptions:
    """How a run meets people: real-time pacing, a pilot's stick, an outside view.

    rate: real-time rate R (`harness.flight.pacing`; None: batch, as fast as the CPU allows).
    stick: fly the first ground station's MANUAL_CONTROL with this scaling (`harness.flight.pilot`;
    None: no pilot). recorded_stick: a recorded stick (`pilot.STICK_COLUMNS` rows) flown
    again instead (`harness replay`). flightgear: (host, port) JSBSim's FlightGear native-FDM
    output is sent to (`harness.flight.outside_view`; None: off). display: the live terminal
    display on stderr. estimate: on a card with an OMS excitation, its margins estimated
    while it flies, sent to the ground stations and shown (`--realtime`).
    """

    rate: float | None = None
    stick: StickScaling | None = None
    recorded_stick: np.ndarray | None = None
    flightgear: tuple[str, int] | None = None
    display: bool = False  # the live terminal display on stderr (`harness.flight.live_display`)
    estimate: bool = False  # the OMS's margins while it flies (`harness.flight.in_flight_margins`)
    knock_off_margin_s: float | None = None  # with `estimate`: knock off below this margin
    knock_off_floor: bool = False  # ... compared with the margin's floor, not its estimate


BATCH = LiveOptions()


def replay_law(law_name: str, design_data: dict, sensed: np.ndarray, pilot: np.ndarray,
               dt: float, params: dict | None = None,
               ) -> tuple[np.ndarray, list[dict[str, float]]]:
    """The law on the frames it received: the same codec round trip as the link.

    Returns the segment commands (K, 16) it computes and its signals per frame.
    """
    from controllers.design import Design
    from harness.ground.laws import build_law, segment_step

    design = Design.from_dict(design_data)
    law = build_law(law_name, design, params)
    step = segment_step(law, design)  # as the ground's hosted law
    packer = wire.Packer(codec.AIRCRAFT_SYSTEM_ID, codec.AIRCRAFT_COMPONENT_ID)
    parser = wire.Parser()
    assembler = codec.FrameAssembler()
    frame_usec = round(dt * 1e6)
    order = [codec.MEASUREMENT_FIELDS.index(f) for f in design.sensor_fields]
    commands = np.zeros((len(sensed), len(SEGMENTS)))
    signals = []
    for k in range(len(sensed)):
        data = codec.encode_downlink(packer, k * frame_usec, sensed[k], pilot[k])
        (frame,) = (codec.read_exact_downlink(parser, assembler, data)
                    or assembler.add_datagram(parser.parse(data)))  # the ground's own read
        commands[k] = step(frame.time_usec * 1e-6, frame.measurement[order],
                           frame.pilot_rates)
        signals.append(law.signals())
    return commands, signals


def _float_rows(rows: list, n: int, width: int) -> np.ndarray:
    """The first `n` of `rows` (sequences of `width` numbers: the true frames' tuples, the
    surface positions' lists) as an (n, width) float64 array: the numbers `np.array(...,
    dtype=float)` gives, read as one stream instead of element by element."""
    if n and len(rows[0]) != width:
        raise ValueError(f"rows of {len(rows[0])} numbers where {width} were expected")
    flat = itertools.chain.from_iterable(itertools.islice(rows, n))
    return np.fromiter(flat, dtype=float, count=n * width).reshape(n, width)


def ground_received(aircraft: CardAircraft, n: int) -> np.ndarray:
    """(n, 17) the measurements the ground's law received in the first n frames: those the
    aircraft sent, held where the card's link faults lost, delayed or reordered them."""
    sensed = np.array(aircraft.sensed[:n]).reshape(n, len(SENSOR_FIELDS))
    faults = aircraft.plan.link_faults
    return sensed if faults is None else faults.ground_received(sensed)


def history_table(aircraft: CardAircraft, flight: FlightResult,
                  signals: list[dict] | None) -> pd.DataFrame:
    """The run's time history (columns of harness.flight.metrics, plus the rest), one row a frame
    (none for a run that flew no frame); the law's reference-model and adaptive columns from
    its replayed `signals` (None: none)."""
    n, width = len(flight.t), len(SENSOR_FIELDS)
    true = _float_rows(aircraft.true_frames, n, width)
    sensed = np.array(aircraft.sensed[:n]).reshape(n, width)
    received = ground_received(aircraft, n)  # what the law ran on: its errors are of these
    cols: dict[str, np.ndarray] = {"t": flight.t}
    for i, name in enumerate(SENSOR_FIELDS[1:], start=1):
        cols[name] = true[:, i]
    for i, axis in enumerate(("p", "q", "r")):
        cols[f"{axis}_cmd"] = flight.pilot[:, i]
        cols[f"{axis}_meas"] = sensed[:, i + 1]
        if signals and f"e_{axis}" in signals[0]:  # a plug-in law may give no signals
            e = np.array([s[f"e_{axis}"] for s in signals[:n]], dtype=float)
            cols[f"{axis}_ref"] = np.float32(received[:, i + 1]).astype(float) - e
    applied = np.array(aircraft.applied[:n]).reshape(n, len(SEGMENTS))
    pos = _float_rows(aircraft.positions, n, len(SEGMENTS))
    for j, seg in enumerate(SEGMENTS):
        cols[f"{seg}_cmd"] = flight.surfaces[:, j]
        cols[f"{seg}_applied"] = applied[:, j]
        cols[f"{seg}_pos"] = pos[:, j]
    ex = aircraft.plan.excitation
    if ex is not None:  # what the plant-input analysis reads (harness.flight.identification)
        trim = aircraft.cond.trim.surfaces_rad
        law = (flight.surfaces[:n] - trim) @ ex.projection.T
        plant = (np.array(aircraft.injected[:n]).reshape(n, len(SEGMENTS)) - trim
                 ) @ ex.projection.T
        for j, ch in enumerate(ex.channels):
            cols[f"oms_{ch}"] = ex.signals[:n, j]
            cols[f"u_law_{ch}"] = law[:, j]
            cols[f"u_plant_{ch}"] = plant[:, j]
        acc = _float_rows(aircraft.accelerations, n, 6)
        for j, axis in enumerate("pqr"):
            cols[f"{axis}dot"] = acc[:, j]
            cols[f"{axis}_aero"] = acc[:, 3 + j]
    signals = signals or []
    extra = sorted(k for k in (signals[0] if signals else {}) if not k.startswith("e_"))
    for key in extra:
        cols[key] = np.array([s[key] for s in signals[:n]])
    for key in (aircraft.fault_rows[0] if aircraft.fault_rows else {}):
        cols[key] = np.array([r[key] for r in aircraft.fault_rows[:n]])
    if aircraft.plan.link_faults is not None:  # which frames the link lost, held, doubled
        cols.update(aircraft.plan.link_faults.columns(n))
    if flight.stick is not None:  # what the pilot did is data
        for j, name in enumerate(STICK_COLUMNS):
            cols[name] = flight.stick[:n, j]
    return pd.DataFrame(cols)


def fly_once(card: Card, cond: FlightCondition, spec: ControllerSpec, design_data: dict,
             transport: str, design_path: Path | None = None, tlog: Path | None = None,
             sim: T2Sim | None = None, telemetry: tuple[GcsUrl, ...] | None = None,
             system_id: int = codec.AIRCRAFT_SYSTEM_ID,
             ground: ExternalGround | None = None,
             live: LiveOptions = BATCH,
             kept_ground: GroundSlot | None = None) -> tuple[CardAircraft, FlightResult]:
    """One flight of `card` with `spec` (the law hosted from `design_data` in this process
    for the in-process transport, else from `design_path` by a ground subprocess, by the
    job slot's kept ground `kept_ground` or by the user's ground program `ground`),
    published to the ground stations `telemetry` (None: off) as MAVLink `system_id`, paced,
    piloted and viewed as `live` says."""
    from harness.ground.process import hosted_law

    if transport not in TRANSPORTS:
        raise HarnessError(f"unknown transport {transport!r}; use one of {', '.join(TRANSPORTS)}")
    if live.flightgear is not None:  # a new JSBSim: its output stays with the instance
        sim = T2Sim()
        stream_from(sim, *live.flightgear)
    aircraft = CardAircraft(card, cond, sim)
    dt = aircraft.dt
    params = spec.law_params()
    if ground is not None and transport != "udp":
        raise HarnessError(f"a ground program ({ground.label}) is reached over udp, not "
                           f"{transport}")
    packets = PacketFaults(loss=card.link.packet_loss, duplication=card.link.packet_duplication,
                           reorder=card.link.packet_reorder, seed=card.seed)
    options = LinkOptions(transport=transport, tlog=tlog, telemetry=telemetry,
                          downlink_faults=packets, uplink_faults=packets,
                          telemetry_system_id=system_id, pipeline=card.link.pipeline,
                          key_file=card.link.key_path,
                          attach=ground.address if ground else None,
                          launch=tuple(ground.command(design_path, spec.law, params))
                          if ground and ground.argv else (),
                          kept_ground=kept_ground if transport == "udp" and (
                              ground is None or bool(ground.argv)) else None)
    hosted = hosted_law(spec.law, design_data, params) if design_path is None else None
    stick = None
    if live.recorded_stick is not None:
        stick = RecordedStick(live.recorded_stick, system_id, dt, live.stick or StickScaling())
    elif live.stick is not None:
        if not telemetry:
            raise HarnessError("a piloted run needs a ground station (--telemetry) for its stick")
        stick = LiveStick(endpoint(telemetry[0]), system_id, dt, live.stick)
    estimator = None
    if live.estimate and aircraft.plan.excitation is not None:
        from harness.flight.in_flight_margins import InFlightMargins  # python-control: 1 s

        estimator = InFlightMargins(aircraft, card.seed, knock_off_s=live.knock_off_margin_s,
                                    knock_off_floor=live.knock_off_floor)
    display = LiveDisplay(f"{card.id}/{spec.name}", card, sys.stderr) if live.display else None
    if display is not None and estimator is not None:
        display.estimate = estimator.waiting()
    flight = fly(aircraft, aircraft.y0, int(round(card.duration_s / dt)), dt, spec.law,
                 design_path, pilot=aircraft.plan.pilot, throttle=cond.trim.throttle,
                 initial_surfaces=cond.trim.surfaces_rad, link=options,
                 link_faults=aircraft.plan.link_faults,
                 on_frame=aircraft.knock_it_off, events=aircraft.card_events, hosted=hosted,
                 params=params, pacer=Pacer(dt, live.rate) if live.rate else None,
                 stick=stick, display=display, estimator=estimator)
    return aircraft, flight


def fly_unrecorded(card: Card, cond: FlightCondition, spec: ControllerSpec,
                   transport: str = "in_process", sim: T2Sim | None = None,
                   scratch_dir: str | Path | None = None,
                   reference: bool = False) -> tuple[dict, pd.DataFrame]:
    """Fly `card` with one controller and keep nothing on disk: its metrics and its time
    history (without the law's reference-model and adaptive columns unless `reference`).

    For campaigns and sweeps, which keep only metrics: no run folder, Parquet, tlog or
    manifest, and no in-process replay of the law (the check that protects a stored record).
    With `reference` the law is replayed on the frames it received for its signals (as
    `harness run` does), so the reference-model metrics (``rms_ref_error``) are measured.
    Over UDP the ground reads the design from a file in a temporary folder of `scratch_dir`.
    """

    design_data = controller_design(cond, spec)
    if transport == "udp":  # the ground subprocess reads the design from a file
        with tempfile.TemporaryDirectory(prefix="harness-run-", dir=scratch_dir) as tmp:
            design_path = Path(tmp) / "design.json"
            design_path.write_text(jsonio.cached_file_text(design_data))
            aircraft, flight = fly_once(card, cond, spec, design_data, transport,
                                        design_path, sim=sim)
    else:
        aircraft, flight = fly_once(card, cond, spec, design_data, transport, sim=sim)
    signals = None
    if reference:
        n = len(flight.t)
        _, signals = replay_law(spec.law, design_data, ground_received(aircraft, n),
                                flight.pilot, aircraft.dt, spec.law_params())
    history = history_table(aircraft, flight, signals)
    verdict, _ = _verdict(flight.verdict)
    return card_metrics(aircraft.plan, history, verdict), history


def fly_controller(card: Card, cond: FlightCondition, spec: ControllerSpec,
                   results_dir: Path, transport: str = "udp",
                   telemetry: tuple[GcsUrl, ...] | None = DEFAULT_TELEMETRY,
                   system_id: int = codec.AIRCRAFT_SYSTEM_ID,
                   ground: ExternalGround | None = None, live: LiveOptions = BATCH,
                   kept_ground: GroundSlot | None = None) -> dict:
    """Fly `card` with one controller; write its run folder; return its metrics.

    telemetry: the ground stations (None: off) the run is published to as `system_id`.
    `ground`: a user's ground program (any implementation of docs/link-protocol.md, attached
    to or launched) instead of a `harness ground` subprocess; the card's law is then only
    replayed in-process for the reference-model signals, and its largest difference from the
    commands received is recorded (``replay_max_abs_diff_rad``) instead of required to be 0.
    `live`: pacing, pilot and outside view (`LiveOptions`; the manifest records a real-time
    run's pacing and a piloted run's stick scaling). `kept_ground`: the job slot's kept
    ground (`harness.ground.process.GroundSlot`; None: a ground started for the run). The
    folder is written whole in a
    temporary folder and renamed into place. Raises `interrupt.Interrupted` before flying
    when a stop was requested, and after recording a run the stop ended."""
    if transport not in TRANSPORTS:
        raise HarnessError(f"unknown transport {transport!r}; use one of {', '.join(TRANSPORTS)}")
    check_not_stopped()
    with StagedFolder(record.run_dir(results_dir, card.id, spec.name)) as staged:
        metrics, detail = _fly_into(staged.path, card, cond, spec, transport, telemetry,
                                    system_id, ground, live, kept_ground)
        staged.publish()
    if metrics["verdict"] == INTERRUPTED:
        raise interrupt.Interrupted(
            f"{detail}; {card.id}/{spec.name} is recorded up to there with the verdict "
            f"'{INTERRUPTED}' in {staged.final}")
    return metrics


def _fly_into(folder: Path, card: Card, cond: FlightCondition, spec: ControllerSpec,
              transport: str, telemetry: tuple[GcsUrl, ...] | None,
              system_id: int, ground: ExternalGround | None,
              live: LiveOptions, kept_ground: GroundSlot | None = None) -> tuple[dict, str]:
    """Fly one controller, writing its run into `folder`; (metrics, verdict detail)."""

    design_data = controller_design(cond, spec)
    design_text = jsonio.cached_file_text(design_data)
    design_path = write_text(folder / DESIGN_FILE, design_text)
    given = {DESIGN_FILE: hashlib.sha256(design_text.encode()).hexdigest()}  # as flown
    aircraft, flight = fly_once(card, cond, spec, design_data, transport, design_path,
                                tlog=folder / "link.tlog", telemetry=telemetry,
                                system_id=system_id, ground=ground, live=live,
                                kept_ground=kept_ground)
    dt = aircraft.dt
    n = len(flight.t)
    verdict, detail = _verdict(flight.verdict)
    replayed, signals = replay_law(spec.law, design_data, ground_received(aircraft, n),
                                   flight.pilot, dt, spec.law_params())
    sent = np.float32(replayed).astype(float)
    if card.link.pipeline:  # frame k applies what was computed for frame k - 1
        sent = np.vstack([cond.trim.surfaces_rad[None, :], sent[:-1]])[:n]
    if aircraft.plan.link_faults is not None:  # what the aircraft's receiver held of them
        sent = aircraft.plan.link_faults.aircraft_received(sent, cond.trim.surfaces_rad)
    extra: dict = {}
    if aircraft.plan.excitation is not None:  # the OMS as designed: what identify reads
        extra["excitation"] = aircraft.plan.excitation.manifest()
    if flight.pacing is not None:  # wall-clock statistics: outside the manifest's promise
        extra["pacing"] = flight.pacing
    if flight.in_flight_margins is not None:  # what the ground stations were sent
        extra["in_flight_margins"] = flight.in_flight_margins
    if flight.stick is not None:
        scaling = live.stick or StickScaling()
        extra["pilot"] = {"system_id": system_id, "deadband": scaling.deadband,
                          "max_rates_deg_s": list(scaling.max_rates_deg_s),
                          "replayed": live.recorded_stick is not None,
                          "events": [f"t={t:.3f}s {text}" for t, text in flight.events
                                     if text.startswith("stick")]}
    # added to, never replaced: a real-time run against a user's ground keeps its pacing, a
    # piloted run that ends in a mismatch keeps the stick scaling its replay needs
    if ground is not None:
        diff = np.abs(sent - flight.surfaces) if n else np.zeros(1)
        extra["ground"] = ground.label
        extra["replay_max_abs_diff_rad"] = float(np.nanmax(diff)) if diff.size else 0.0
    elif n and not np.array_equal(sent, flight.surfaces, equal_nan=True):
        extra["replay_mismatch"] = replay_mismatch(sent, flight.surfaces, dt)
        flown = "" if verdict == COMPLETED else f"; the flight itself ended {verdict}"
        verdict, detail = REPLAY_MISMATCH, _mismatch_text(extra["replay_mismatch"]) + flown
    history = history_table(aircraft, flight, signals)
    metrics = card_metrics(aircraft.plan, history, verdict)
    if aircraft.plan.excitation is not None:  # and what the identified model gives
        from controllers.design import Design
        from harness.flight.identified_run import model_metrics

        metrics["identified"].update(model_metrics(
            history, extra["excitation"], cond.trim, Design.from_dict(design_data), spec.law,
            spec.model_dump(mode="json").get("gains"), aircraft.plan.seed))
    write_text(folder / METRICS_FILE, jsonio.dumps(metrics, indent=1, default=str) + "\n")
    card_record, card_files = record.write_card_record(folder, card)
    if card_record is not None:
        extra["card_record"] = card_record
    record.write_run(folder, card, spec.name, history, verdict, detail,
                     extra={"events": aircraft.events, "transport": transport,
                            "link_signed": card.link.key_path is not None,
                            "ground_declared": flight.declared,
                            "trim": cond.trim.to_dict(), **extra},
                     hashed_files=(METRICS_FILE, *card_files), given_files=given,
                     link_stats=flight.link)
    return metrics, detail


def replay_mismatch(sent: np.ndarray, received: np.ndarray, dt: float) -> dict:
    """Where the replayed commands `sent` (K, 16) rad first differ from those `received`
    over the link (K, 16) rad: frame, time (s), segment, both values, the largest
    difference (rad) and the number of frames that differ."""
    differs = ~((sent == received) | (np.isnan(sent) & np.isnan(received)))
    rows = np.flatnonzero(differs.any(axis=1))
    k = int(rows[0])
    j = int(np.flatnonzero(differs[k])[0])
    return {"frame": k, "t_s": k * dt, "segment": SEGMENTS[j],
            "replayed_rad": float(sent[k, j]), "received_rad": float(received[k, j]),
            "max_abs_diff_rad": float(np.nanmax(np.abs(sent - received))),
            "frames_differing": int(rows.size)}


def _mismatch_text(m: dict) -> str:
    return (f"the law replayed in-process differs from the commands received over the link "
            f"from frame {m['frame']} (t={m['t_s']:.3f} s, {m['segment']}: replayed "
            f"{m['replayed_rad']!r} rad, received {m['received_rad']!r} rad; "
            f"{m['frames_differing']} frame(s) differ, by up to {m['max_abs_diff_rad']:.3g} rad)")


def check_not_stopped() -> None:
    """Raise `interrupt.Interrupted` when a stop (SIGINT/SIGTERM) was requested."""
    signum = interrupt.received()
    if signum is not None:
        raise interrupt.Interrupted(f"interrupted by {interrupt.signal_name(signum)}")


def _verdict(flight_verdict: str) -> tuple[str, str]:
    """(short verdict, detail): 'completed', 'knock-it-off:<limit>', 'law-fault', 'diverged',
    'link-lost', 'interrupted', 'aborted'."""
    if flight_verdict == COMPLETED:
        return COMPLETED, ""
    if flight_verdict.startswith("law-fault: "):
        return "law-fault", flight_verdict.partition(": ")[2]
    if flight_verdict.startswith("knock-it-off:"):
        short, _, detail = flight_verdict.partition(": ")
        return short, detail
    for prefix, short in ((DIVERGED, DIVERGED), ("link lost", "link-lost"),
                          (INTERRUPTED, INTERRUPTED)):
        if flight_verdict.startswith(prefix):
            return short, flight_verdict
    return "aborted", flight_verdict
