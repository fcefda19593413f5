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
campaigns and sweeps, which keep only metrics: nothing written, no replay. What a run's
metrics are is the caller's `Measure` (the results layer's, `harness.results.suite`, which
also flies whole suites of cards and judges them).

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
import math
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from harness.aircraft.disturbances import GUST_PROPERTIES, gust_ned_fps
from harness.aircraft.sensor_path import FrameDelay, SensorPath
from harness.aircraft.sim import (
    SEGMENTS,
    SENSOR_FIELDS,
    SensorFrame,
    T2Sim,
    model_params,
    reused_sim,
)
from harness.aircraft.trim import TrimPoint, trim
from harness.cards.card import Card, ControllerSpec
from harness.cards.faults import ChannelDelay, FaultState, FeedbackDerivatives
from harness.cards.limits import DIVERGED
from harness.core import interrupt, jsonio
from harness.core.errors import HarnessError
from harness.core.files import StagedFolder, write_text
from harness.flight import design_cache, record
from harness.flight.announce import announcements
from harness.flight.closed_loop import COMPLETED, FlightResult, LinkOptions, fly
from harness.flight.ground import ExternalGround
from harness.flight.live_display import LiveDisplay
from harness.flight.outside_view import stream_from
from harness.flight.pacing import Pacer
from harness.flight.pilot import STICK_COLUMNS, LiveStick, RecordedStick, StickScaling
from harness.flight.plan import FlightPlan, compile_plan, first_frame_at
from harness.link import codec
from harness.link import mavlink2 as wire
from harness.link.gcs import GcsUrl, endpoint
from harness.link.telemetry import DEFAULT_TELEMETRY

TRANSPORTS = ("udp", "in_process")
# What a run's record says about it: measure(plan, history, verdict) -> metrics (JSON-able
# dict with at least "verdict"), from the flight's compiled plan (fault onsets, metric
# thresholds, dt); the results layer's `harness.results.suite.card_metrics`.
Measure = Callable[[FlightPlan, pd.DataFrame, str], dict]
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
    display on stderr.
    """

    rate: float | None = None
    stick: StickScaling | None = None
    recorded_stick: np.ndarray | None = None
    flightgear: tuple[str, int] | None = None
    display: bool = False  # the live terminal display on stderr (`harness.flight.live_display`)


BATCH = LiveOptions()


@dataclass(frozen=True)
class FlightCondition:
    """What every controller of a card shares: trim, design and fault scaling data."""

    trim: TrimPoint
    design: dict  # controllers.design.Design as plain data
    cm_alpha: float  # nominal C_m_alpha about the cg at the trim [1/rad]
    feedback: FeedbackDerivatives


def prepare_condition(card: Card) -> FlightCondition:
    """Trim, linearize and design at the card's flight condition (once per condition and
    model in a process: `harness.flight.design_cache`)."""
    return design_cache.cached("flight-condition", card.condition.model_dump(mode="json"),
                               lambda: _prepare_condition(card))


def _prepare_condition(card: Card) -> FlightCondition:
    from harness.aircraft.linearize import cm_alpha
    from harness.flight.design import design_from_trim

    sim = T2Sim()  # fresh: the trim's JSBSim evaluations see no earlier run
    tp = trim(**card.condition.trim_kwargs(), sim=sim)
    design = design_from_trim(tp, sim)
    return FlightCondition(tp, design.to_dict(), cm_alpha(tp, sim),
                           FeedbackDerivatives.from_trim(tp, sim))


def controller_design(cond: FlightCondition, spec: ControllerSpec) -> dict:
    """The condition's design with the controller's named gain set (once per design and gain
    set in a process: `harness.flight.design_cache`). The card's `gains` are not in it: they travel
    as the law's parameters (`ControllerSpec.law_params`)."""
    if spec.design:
        raise HarnessError(f"controller {spec.name}: design overrides are not supported yet "
                           f"({', '.join(sorted(spec.design))})")
    key = {"design": cond.design, "gain_set": spec.gain_set}
    if spec.channels != "airstar":  # the default's key (and cache) as before channel sets
        key["channels"] = spec.channels
    return design_cache.cached("controller-design", key,
                               lambda: _controller_design(cond, spec))


def _controller_design(cond: FlightCondition, spec: ControllerSpec) -> dict:
    from controllers.design import AIRSTAR, SEED_GTM, SEED_GTM_RAD, Design

    if spec.channels == AIRSTAR:
        design = Design.from_dict(cond.design)
    else:  # the seed's channel set: designed again at the trim (harness.flight.seed_channels)
        from harness.flight.seed_channels import channel_set_design

        design = channel_set_design(cond.trim, spec.channels, T2Sim())
    if spec.gain_set == SEED_GTM:
        design = design.with_seed_gains()
    elif spec.gain_set == SEED_GTM_RAD:
        design = design.with_seed_gains_rad()
    return design.to_dict()


class CardAircraft:
    """The aircraft side of a card: JSBSim plus what the test conductor injects there.

    Flies the card's compiled `FlightPlan` (`harness.flight.plan`; compiled here unless
    given), indexing it by frame k. Each frame: the fault state of the plan when k is a change
    frame (set on the sim when the active faults change), AirSTAR's uplink delay and the test
    conductor's per-channel input latency ring buffer on the commanded surfaces,
    AirSTAR-style alpha and p feedback through the surfaces, the plan's Dryden gusts, one
    JSBSim step, the plan's sensor noise and bias and AirSTAR's sensor path
    (harness.aircraft.sensor_path) on what goes down the link. Keeps the true frames and
    everything applied, for the record.
    """

    def __init__(self, card: Card, cond: FlightCondition, sim: T2Sim | None = None,
                 plan: FlightPlan | None = None) -> None:
        self.card = card
        self.cond = cond
        self.sim = sim if sim is not None else reused_sim()
        tp = cond.trim
        self.frame = self.sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
        self.dt = self.sim.dt
        self.plan = plan if plan is not None else compile_plan(card, cond, self.dt)
        if self.plan.dt != self.dt:
            raise HarnessError(f"the flight plan is for dt = {self.plan.dt} s, the sim steps "
                               f"{self.dt} s")
        for name, value in self.plan.jsbsim_turbulence.items():
            self.sim[name] = value
        self.alpha_ref = math.radians(tp.alpha_deg)
        self.delay = ChannelDelay(self.dt)
        self.delay.reset(tp.surfaces_rad)
        self._bias, self._noise = self.plan.sensor_bias, self.plan.sensor_noise
        latencies = model_params()["loop_latencies"]
        self.sensor_path = (SensorPath(SENSOR_FIELDS, latencies, self.dt)
                            if card.latencies.sensor_path else None)
        self.uplink = FrameDelay(round(latencies["uplink_delay_s"] / self.dt)
                                 if card.latencies.uplink else 0)
        self.uplink.reset(tp.surfaces_rad)
        self._gusts = self.plan.gusts
        self._gust_setters = ([self.sim.setter(p) for p in GUST_PROPERTIES]
                              if self._gusts is not None else [])
        self._limit_check = self.plan.limit_check
        self._no_feedback = np.zeros(len(SEGMENTS))  # added when no feedback fault is in force
        self._faults: FaultState | None = None
        self._change_frames = frozenset(self.plan.change_frames)
        self._calls = announcements(card, lambda t: first_frame_at(t, self.dt))
        self.k = 0
        self.true_frames: list[SensorFrame] = [self.frame]
        self.sensed: list[np.ndarray] = []
        self.applied: list[np.ndarray] = []
        self.positions: list[np.ndarray] = []
        self.fault_rows: list[dict[str, float]] = []
        self.events: list[str] = []
        self._apply_faults(0)
        self.y0 = self._sense(self.frame)

    def _sense(self, frame: SensorFrame) -> np.ndarray:
        """The j-th sensed frame: true + bias + the plan's noise row j, then the sensor path."""
        j = len(self.sensed)
        y = np.array(frame, dtype=float)
        y += self._bias
        y += self._noise[j]
        if self.sensor_path is not None:
            if not j:
                self.sensor_path.reset(y)
            y = self.sensor_path.apply(y)
        self.sensed.append(y)
        return y

    def _apply_faults(self, k: int) -> None:
        """Frame k's fault state from the plan, set on the sim when the active faults change."""
        fs = self.plan.fault_states[k]
        if self._faults is None or fs.active != self._faults.active:
            fs.apply_to(self.sim, self.cond.cm_alpha, self.alpha_ref)
            if self._faults is not None or fs.active:
                names = [self.card.faults[i].kind for i in fs.active] or ["none"]
                self.events.append(f"t={k * self.dt:.3f}s faults: {', '.join(names)}")
        if fs is not self._faults:
            self._faults = fs
            self._latency = self.plan.latency_frames[k]
            self._record = fs.record()
            self._feedback = ((fs.cm_alpha_method == "feedback" and fs.cm_alpha_fraction != 0.0)
                              or (fs.cl_p_method == "feedback" and fs.cl_p_increment != 0.0))

    def step(self, surfaces: np.ndarray, throttle: float) -> np.ndarray:
        """Frame k: the commanded surfaces (16,) rad as received over the link -> sensed y."""
        k = self.k
        if k in self._change_frames:
            self._apply_faults(k)
        f = self.frame
        u = self.delay.push_frames(self.uplink.push(surfaces), self._latency)
        if self._feedback:
            u = u + self._faults.feedback_surfaces(f.alpha, f.p, f.V, self.alpha_ref,
                                                   self.cond.cm_alpha, self.cond.feedback)
        else:  # the same sum (a -0.0 command is applied as +0.0 either way)
            u = u + self._no_feedback
        if self._gusts is not None:
            for set_gust, value in zip(self._gust_setters,
                                       gust_ned_fps(self._gusts[k], f.phi, f.theta, f.psi),
                                       strict=True):
                set_gust(value)
        self.applied.append(u)
        self.fault_rows.append(self._record)  # shared by the frames of one fault state
        self.frame = self.sim.step(u, throttle)
        self.positions.append(self.sim.surface_positions())
        self.true_frames.append(self.frame)
        self.k = k + 1
        return self._sense(self.frame)

    def card_events(self, k: int, t: float) -> list[str]:
        """closed_loop's event hook: the test conductor's calls of frame k (events ahead and
        inputs starting, `harness.flight.announce`) and faults starting or ending (STATUSTEXT)."""
        calls = self._calls.get(k, [])
        if k not in self._change_frames:
            return calls
        active = self.plan.fault_states[k].active
        return calls + [f"fault {f.kind} {'on' if i in active else 'off'}"
                for i, f in enumerate(self.card.faults)
                if k in {first_frame_at(f.start_s, self.dt),
                         first_frame_at(f.end_s if f.end_s is not None else math.inf, self.dt)}]

    def knock_it_off(self, k: int, t: float, y: np.ndarray) -> str | None:
        """closed_loop's per-frame hook: the card's limits on the TRUE state of frame k (a
        non-finite value trips a limit and ends the run as diverged)."""
        hit = self._limit_check(self.true_frames[k])
        if hit is None:
            return None
        if not math.isfinite(hit.value):
            return f"{DIVERGED}: true state {hit.limit} is {hit.value} at t={hit.t:.3f} s"
        return f"{hit.verdict}: {hit}"


_first_frame_at = first_frame_at  # the name `announce` callers and tests know


def replay_law(law_name: str, design_data: dict, sensed: np.ndarray, pilot: np.ndarray,
               dt: float, params: dict | None = None,
               ) -> tuple[np.ndarray, list[dict[str, float]]]:
    """The law on the frames it received: the same codec round trip as the link.

    Returns the segment commands (K, 16) it computes and its signals per frame.
    """
    from controllers.design import Design
    from harness.flight.laws import build_law

    design = Design.from_dict(design_data)
    law = build_law(law_name, design, params)
    packer = wire.Packer(codec.AIRCRAFT_SYSTEM_ID, codec.AIRCRAFT_COMPONENT_ID)
    parser = wire.Parser()
    assembler = codec.FrameAssembler()
    frame_usec = round(dt * 1e6)
    order = [codec.MEASUREMENT_FIELDS.index(f) for f in design.sensor_fields]
    commands = np.zeros((len(sensed), len(SEGMENTS)))
    signals = []
    for k in range(len(sensed)):
        data = codec.encode_downlink(packer, k * frame_usec, sensed[k], pilot[k])
        (frame,) = assembler.add_datagram(parser.parse(data))
        channels = law.update(frame.time_usec * 1e-6, frame.measurement[order],
                              frame.pilot_rates)
        commands[k] = design.segment_commands(channels)
        signals.append(law.signals())
    return commands, signals


def history_table(aircraft: CardAircraft, flight: FlightResult,
                  signals: list[dict] | None) -> pd.DataFrame:
    """The run's time history (columns of harness.results.metrics, plus the rest), one row a frame
    (none for a run that flew no frame); the law's reference-model and adaptive columns from
    its replayed `signals` (None: none)."""
    n, width = len(flight.t), len(SENSOR_FIELDS)
    true = np.array([f.as_array() for f in aircraft.true_frames[:n]]).reshape(n, width)
    sensed = np.array(aircraft.sensed[:n]).reshape(n, width)
    cols: dict[str, np.ndarray] = {"t": flight.t}
    for i, name in enumerate(SENSOR_FIELDS[1:], start=1):
        cols[name] = true[:, i]
    for i, axis in enumerate(("p", "q", "r")):
        cols[f"{axis}_cmd"] = flight.pilot[:, i]
        cols[f"{axis}_meas"] = sensed[:, i + 1]
        if signals and f"e_{axis}" in signals[0]:  # a plug-in law may give no signals
            e = np.array([s[f"e_{axis}"] for s in signals[:n]], dtype=float)
            cols[f"{axis}_ref"] = np.float32(sensed[:, i + 1]).astype(float) - e
    applied = np.array(aircraft.applied[:n]).reshape(n, len(SEGMENTS))
    pos = np.array(aircraft.positions[:n]).reshape(n, len(SEGMENTS))
    for j, seg in enumerate(SEGMENTS):
        cols[f"{seg}_cmd"] = flight.surfaces[:, j]
        cols[f"{seg}_applied"] = applied[:, j]
        cols[f"{seg}_pos"] = pos[:, j]
    signals = signals or []
    extra = sorted(k for k in (signals[0] if signals else {}) if not k.startswith("e_"))
    for key in extra:
        cols[key] = np.array([s[key] for s in signals[:n]])
    for key in (aircraft.fault_rows[0] if aircraft.fault_rows else {}):
        cols[key] = np.array([r[key] for r in aircraft.fault_rows[:n]])
    if flight.stick is not None:  # what the pilot did is data
        for j, name in enumerate(STICK_COLUMNS):
            cols[name] = flight.stick[:n, j]
    return pd.DataFrame(cols)


def fly_once(card: Card, cond: FlightCondition, spec: ControllerSpec, design_data: dict,
             transport: str, design_path: Path | None = None, tlog: Path | None = None,
             sim: T2Sim | None = None, telemetry: tuple[GcsUrl, ...] | None = None,
             system_id: int = codec.AIRCRAFT_SYSTEM_ID,
             ground: ExternalGround | None = None,
             live: LiveOptions = BATCH) -> tuple[CardAircraft, FlightResult]:
    """One flight of `card` with `spec` (the law hosted from `design_data` in this process
    for the in-process transport, else from `design_path` by a ground subprocess, or by the
    user's ground program `ground`), published to the ground stations `telemetry` (None:
    off) as MAVLink `system_id`, paced, piloted and viewed as `live` says."""
    from harness.flight.ground import hosted_law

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
    options = LinkOptions(transport=transport, tlog=tlog, telemetry=telemetry,
                          telemetry_system_id=system_id, pipeline=card.link.pipeline,
                          key_file=card.link.key_path,
                          attach=ground.address if ground else None,
                          launch=tuple(ground.command(design_path, spec.law, params))
                          if ground and ground.argv else ())
    hosted = hosted_law(spec.law, design_data, params) if design_path is None else None
    stick = None
    if live.recorded_stick is not None:
        stick = RecordedStick(live.recorded_stick, system_id, dt, live.stick or StickScaling())
    elif live.stick is not None:
        if not telemetry:
            raise HarnessError("a piloted run needs a ground station (--telemetry) for its stick")
        stick = LiveStick(endpoint(telemetry[0]), system_id, dt, live.stick)
    flight = fly(aircraft, aircraft.y0, int(round(card.duration_s / dt)), dt, spec.law,
                 design_path, pilot=aircraft.plan.pilot, throttle=cond.trim.throttle,
                 initial_surfaces=cond.trim.surfaces_rad, link=options,
                 on_frame=aircraft.knock_it_off, events=aircraft.card_events, hosted=hosted,
                 params=params, pacer=Pacer(dt, live.rate) if live.rate else None,
                 stick=stick, display=LiveDisplay(f"{card.id}/{spec.name}", card, sys.stderr)
                 if live.display else None)
    return aircraft, flight


def fly_unrecorded(card: Card, cond: FlightCondition, spec: ControllerSpec,
                   transport: str = "in_process", sim: T2Sim | None = None,
                   scratch_dir: str | Path | None = None,
                   reference: bool = False, *, measure: Measure) -> tuple[dict, pd.DataFrame]:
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
            design_path.write_text(jsonio.file_text(design_data))
            aircraft, flight = fly_once(card, cond, spec, design_data, transport,
                                        design_path, sim=sim)
    else:
        aircraft, flight = fly_once(card, cond, spec, design_data, transport, sim=sim)
    signals = None
    if reference:
        n = len(flight.t)
        _, signals = replay_law(spec.law, design_data, np.array(aircraft.sensed[:n]),
                                flight.pilot, aircraft.dt, spec.law_params())
    history = history_table(aircraft, flight, signals)
    verdict, _ = _verdict(flight.verdict)
    return measure(aircraft.plan, history, verdict), history


def fly_controller(card: Card, cond: FlightCondition, spec: ControllerSpec,
                   results_dir: Path, transport: str = "udp",
                   telemetry: tuple[GcsUrl, ...] | None = DEFAULT_TELEMETRY,
                   system_id: int = codec.AIRCRAFT_SYSTEM_ID,
                   ground: ExternalGround | None = None, live: LiveOptions = BATCH, *,
                   measure: Measure) -> dict:
    """Fly `card` with one controller; write its run folder; return its metrics (`measure`).

    telemetry: the ground stations (None: off) the run is published to as `system_id`.
    `ground`: a user's ground program (any implementation of docs/link-protocol.md, attached
    to or launched) instead of a `harness ground` subprocess; the card's law is then only
    replayed in-process for the reference-model signals, and its largest difference from the
    commands received is recorded (``replay_max_abs_diff_rad``) instead of required to be 0.
    `live`: pacing, pilot and outside view (`LiveOptions`; the manifest records a real-time
    run's pacing and a piloted run's stick scaling). The folder is written whole in a
    temporary folder and renamed into place. Raises `interrupt.Interrupted` before flying
    when a stop was requested, and after recording a run the stop ended."""
    if transport not in TRANSPORTS:
        raise HarnessError(f"unknown transport {transport!r}; use one of {', '.join(TRANSPORTS)}")
    check_not_stopped()
    with StagedFolder(record.run_dir(results_dir, card.id, spec.name)) as staged:
        metrics, detail = _fly_into(staged.path, card, cond, spec, transport, telemetry,
                                    system_id, ground, live, measure)
        staged.publish()
    if metrics["verdict"] == INTERRUPTED:
        raise interrupt.Interrupted(
            f"{detail}; {card.id}/{spec.name} is recorded up to there with the verdict "
            f"'{INTERRUPTED}' in {staged.final}")
    return metrics


def _fly_into(folder: Path, card: Card, cond: FlightCondition, spec: ControllerSpec,
              transport: str, telemetry: tuple[GcsUrl, ...] | None,
              system_id: int, ground: ExternalGround | None,
              live: LiveOptions, measure: Measure) -> tuple[dict, str]:
    """Fly one controller, writing its run into `folder`; (metrics, verdict detail)."""

    design_data = controller_design(cond, spec)
    design_text = jsonio.file_text(design_data)
    design_path = write_text(folder / DESIGN_FILE, design_text)
    given = {DESIGN_FILE: hashlib.sha256(design_text.encode()).hexdigest()}  # as flown
    aircraft, flight = fly_once(card, cond, spec, design_data, transport, design_path,
                                tlog=folder / "link.tlog", telemetry=telemetry,
                                system_id=system_id, ground=ground, live=live)
    dt = aircraft.dt
    n = len(flight.t)
    verdict, detail = _verdict(flight.verdict)
    replayed, signals = replay_law(spec.law, design_data, np.array(aircraft.sensed[:n]),
                                   flight.pilot, dt, spec.law_params())
    sent = np.float32(replayed).astype(float)
    if card.link.pipeline:  # frame k applies what was computed for frame k - 1
        sent = np.vstack([cond.trim.surfaces_rad[None, :], sent[:-1]])[:n]
    extra: dict = {}
    if flight.pacing is not None:  # wall-clock statistics: outside the manifest's promise
        extra["pacing"] = flight.pacing
    if flight.stick is not None:
        scaling = live.stick or StickScaling()
        extra["pilot"] = {"system_id": system_id, "deadband": scaling.deadband,
                          "max_rates_deg_s": list(scaling.max_rates_deg_s),
                          "replayed": live.recorded_stick is not None,
                          "events": [f"t={t:.3f}s {text}" for t, text in flight.events
                                     if text.startswith("stick")]}
    if ground is not None:
        diff = np.abs(sent - flight.surfaces) if n else np.zeros(1)
        extra = {"ground": ground.label,
                 "replay_max_abs_diff_rad": float(np.nanmax(diff)) if diff.size else 0.0}
    elif n and not np.array_equal(sent, flight.surfaces, equal_nan=True):
        extra = {"replay_mismatch": replay_mismatch(sent, flight.surfaces, dt)}
        flown = "" if verdict == COMPLETED else f"; the flight itself ended {verdict}"
        verdict, detail = REPLAY_MISMATCH, _mismatch_text(extra["replay_mismatch"]) + flown
    history = history_table(aircraft, flight, signals)
    metrics = measure(aircraft.plan, history, verdict)
    write_text(folder / METRICS_FILE, jsonio.dumps(metrics, indent=1, default=str) + "\n")
    record.write_run(folder, card, spec.name, history, verdict, detail,
                     extra={"events": aircraft.events, "transport": transport,
                            "link_signed": card.link.key_path is not None,
                            "ground_declared": flight.declared,
                            "trim": cond.trim.to_dict(), **extra},
                     hashed_files=(METRICS_FILE,), given_files=given, link_stats=flight.link)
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
