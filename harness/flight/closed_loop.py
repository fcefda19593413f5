"""Closed-loop flight of a plant with a control law, in-process or over the MAVLink link.

Both ways run the same code: the aircraft-side lockstep client, the codec (so the law always
sees the float32 wire precision) and the ground protocol; only the transport differs (an
in-memory call into a `GroundProtocol` in this process, or UDP to a `harness ground`
subprocess or an already running one). That is why an in-process run and a link run give
bit-identical time histories.

`ControlLink` (`harness.flight.control_link`) is the per-frame call a runner uses inside its
own loop; `fly` is a minimal closed loop on top of it. Per frame k (period dt, sim time t_k = k dt):
    y_seen = what the ground's receiver holds of y_k      (a card's link faults, else y_k)
    u_k    = ground law(t_k, y_seen, pilot(t_k))          (over the link)
    u_app  = what the aircraft's receiver holds of u_k    [u_(k-1) first with `pipeline`]
    y_k+1  = plant.step(u_app, throttle(t_k))

`pipeline=True` lets the aircraft and the ground work in parallel with an explicit
one-frame transport delay on the surface commands (the trim command is applied in frame 0);
the in-process run then has exactly the same delay, so the two stay bit-identical.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from harness.cards.limits import DIVERGED, nonfinite
from harness.core import interrupt, jsonio
from harness.core.columns import write_parquet
from harness.core.errors import HarnessError
from harness.core.heap import collector_paused
from harness.flight.control_link import ControlLink, LinkOptions
from harness.flight.link_faults import LinkFaultPlan, LinkSchedule
from harness.flight.live_display import LiveDisplay
from harness.flight.pacing import Pacer
from harness.flight.pilot import Stick
from harness.link import codec
from harness.link.latency import ChannelDelay
from harness.link.lockstep import GroundFault, LinkLost
from harness.link.telemetry import MAV_STATE_CRITICAL, GroundStationTelemetry

if TYPE_CHECKING:
    from harness.flight.in_flight_margins import InFlightMargins

COMPLETED = "completed"
SURFACE_NAMES = tuple(f"surface_{i}" for i in range(codec.N_SURFACES))  # FlightResult.table


class Plant(Protocol):
    """What the closed loop flies: `step(surfaces (16,) rad, throttle) -> sensor frame`."""

    def step(self, surface_cmd: np.ndarray, throttle: float): ...


@dataclass
class FlightResult:
    """Time histories (frame k: t_k, y_k, pilot_k, applied surfaces_k) and the verdict."""

    dt: float
    t: np.ndarray  # (K,) s
    measurements: np.ndarray  # (K, 17) aircraft-side sensor frames (not wire-quantised)
    pilot: np.ndarray  # (K, 3) rad/s
    surfaces: np.ndarray  # (K, 16) rad, applied to the plant in frame k
    verdict: str = COMPLETED
    link: dict = field(default_factory=dict)
    events: list[tuple[float, str]] = field(default_factory=list)  # (t, text) card events
    declared: dict | None = None  # what the ground declared it hosts (LawDeclaration)
    stick: np.ndarray | None = None  # (K, len(pilot.STICK_COLUMNS)) of a piloted run
    pacing: dict | None = None  # `harness.flight.pacing.Pacer.stats` of a real-time run
    in_flight_margins: list[dict] | None = None  # the estimates sent (`in_flight_margins`)

    @property
    def completed(self) -> bool:
        return self.verdict == COMPLETED

    def table(self):
        import pandas as pd

        cols = {"t": self.t}
        for i, name in enumerate(codec.MEASUREMENT_FIELDS[1:], start=1):
            cols[name] = self.measurements[:, i]
        for i, name in enumerate(("p_cmd", "q_cmd", "r_cmd")):
            cols[name] = self.pilot[:, i]
        for i, name in enumerate(SURFACE_NAMES):
            cols[name] = self.surfaces[:, i]
        return pd.DataFrame(cols)

    def save(self, directory: str | Path) -> Path:
        """Write `time_history.parquet` and `flight.json` (verdict, link counters)."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        write_parquet(self.table(), out / "time_history.parquet")
        summary = {"verdict": self.verdict, "frames": len(self.t), "dt": self.dt,
                   "events": self.events, "link": self.link}
        (out / "flight.json").write_text(jsonio.dumps(summary, indent=1, default=str))
        return out


def _receiver(schedule: LinkSchedule | None, initial: np.ndarray,
              ) -> tuple[ChannelDelay, list[np.ndarray]] | None:
    """A link direction's receiver under a card's link faults: the queue of what was sent
    (counted in frames, filled with `initial`) and the age of the sample held per frame."""
    if schedule is None:
        return None
    initial = np.asarray(initial, dtype=float)
    queue = ChannelDelay(1.0, initial.size, max_delay_s=float(schedule.max_age))
    queue.reset(initial)
    return queue, schedule.age_rows(initial.size)


def _interrupted(t: float, signum: int) -> str:
    return f"interrupted at t={t:.3f} s by {interrupt.signal_name(signum)}"


@collector_paused()  # the frames fly without the cyclic collector's pauses (harness.core.heap)
def fly(
    plant: Plant,
    y0: np.ndarray,
    n_frames: int,
    dt: float,
    law: str,
    design_path: str | Path | None,
    pilot: Callable[[float], np.ndarray] | np.ndarray | None = None,
    throttle: float | Callable[[float], float] = 0.0,
    initial_surfaces: np.ndarray | None = None,
    link: LinkOptions | None = None,
    link_faults: LinkFaultPlan | None = None,
    on_frame: Callable[[int, float, np.ndarray], str | None] | None = None,
    events: Callable[[int, float], Sequence[str]] | None = None,
    out_dir: str | Path | None = None,
    hosted=None,
    params: dict | None = None,
    pacer: Pacer | None = None,
    stick: Stick | None = None,
    display: LiveDisplay | None = None,
    estimator: InFlightMargins | None = None,
) -> FlightResult:
    """Fly `n_frames` frames from measurement `y0` (sensor frame at t=0) with `law`.

    `pilot` is the pilot rate command [p, q, r] (rad/s): a function of sim time, or an
    (n_frames, 3) array sampled at the frame times (a card's compiled plan,
    `harness.flight.plan.FlightPlan.pilot`), read by frame.

    `on_frame(k, t, y)` runs before each frame (fault injection, abort limits); returning a
    string ends the run with that verdict. `events(k, t)` names the card events of frame k:
    they are recorded in the result and sent to the ground station as STATUSTEXT. The run
    also ends, before frame k is flown, with the verdict "diverged: ..." when the measurement
    y_k or the law's commands u_k are not finite, "interrupted at t=..." on a stop request
    (`harness.core.interrupt`, SIGINT/SIGTERM) and "link lost at t=..." on a lost link; whatever
    was flown is returned and, with `out_dir`, saved.
    `hosted` (a `harness.ground.process.HostedLaw`) skips building the law for in-process runs;
    `params` are the law's parameters (`harness.ground.laws.build_law`). A law that breaks its
    contract ends the run with the verdict "law-fault: <one line naming the law>".
    `pacer` releases each frame at its wall-clock deadline (`harness.flight.pacing`; None: as fast
    as the CPU allows); `stick` adds a pilot's stick (`harness.flight.pilot`, live or recorded) to
    the pilot command of each frame, and its record to the result; `display` is shown
    each frame (`harness.flight.live_display`; it only reads); `estimator` reads each flown
    frame (`harness.flight.in_flight_margins`) and publishes its estimates to the ground
    stations and the display; its `knocked_off` verdict ends the run.
    """
    options = link or LinkOptions()
    y = np.array(y0, dtype=float)  # a SensorFrame or any sequence in MEASUREMENT_FIELDS order
    if pilot is None:
        pilot_frames = np.zeros((max(n_frames, 1), 3))
    elif callable(pilot):
        pilot_frames = None
    else:
        pilot_frames = np.asarray(pilot, dtype=float)
        if pilot_frames.ndim != 2 or pilot_frames.shape[1] != 3 or (
                len(pilot_frames) < n_frames):
            raise ValueError(f"pilot: an ({n_frames}, 3) array of rate commands, got shape "
                             f"{pilot_frames.shape}")
        if not len(pilot_frames):  # no frame to fly: the channel starts at zero
            pilot_frames = np.zeros((1, 3))
    throttle_fn = throttle if callable(throttle) else (lambda t, c=float(throttle): c)
    control = ControlLink(law, design_path, dt, options, initial_surfaces, hosted, params)
    faults = link_faults or LinkFaultPlan()
    down_held = _receiver(faults.downlink, y)
    up_held = _receiver(faults.uplink, control.trim)
    control.duplicates = tuple(None if s is None else s.duplicated
                               for s in (faults.downlink, faults.uplink))


    ts = np.zeros(n_frames)
    ys = np.zeros((n_frames, codec.N_MEASUREMENTS))
    ps = np.zeros((n_frames, 3))
    us = np.zeros((n_frames, codec.N_SURFACES))
    telemetry: GroundStationTelemetry | None = None
    verdict = COMPLETED
    k = 0
    event_log: list[tuple[float, str]] = []
    lost = False
    try:
        control.open()
        if display is not None:
            display.link_stats, display.stick = control.stats, stick
        if options.telemetry or control.tlog is not None:
            telemetry = GroundStationTelemetry(
                dt, options.telemetry or (), options.telemetry_rate_hz,
                options.telemetry_system_id,
                control.tlog.record_packet if control.tlog is not None else None)
            telemetry.piloted = stick is not None
            telemetry.status(f"run start: law {law}")
            telemetry.frame(y, throttle_fn(0.0))
        for k in range(n_frames):
            t = k * dt
            if interrupt.received() is not None:
                verdict = _interrupted(t, interrupt.received())
                break
            if on_frame is not None:
                stop = on_frame(k, t, y)
                if stop:
                    verdict = stop
                    break
            if estimator is not None and estimator.knocked_off:  # at the frame after the period
                verdict = estimator.knocked_off
                break
            bad = nonfinite(y, codec.MEASUREMENT_FIELDS)
            if bad is not None:
                verdict = f"{DIVERGED}: measurement not finite ({bad}) at t={t:.3f} s"
                break
            if events is not None:
                for text in events(k, t):
                    event_log.append((t, text))
                    if telemetry is not None:
                        telemetry.status(text, "notice")
            if pacer is not None:
                pacer.wait(k)
            command = (pilot_frames[k] if pilot_frames is not None
                       else np.asarray(pilot(t), dtype=float))
            if stick is not None:  # the pilot's stick on top of the card's inputs, as AirSTAR
                rates, texts = stick.poll(k)
                command = command + rates
                for text in texts:
                    event_log.append((t, text))
                    if telemetry is not None:  # the RC receiver's health follows the stick
                        telemetry.stick_live = stick.live
                        telemetry.sys_status()
                        telemetry.status(text, "notice" if stick.live else "warning")
            pc = command
            y_down = y
            if down_held is not None:  # what the ground's receiver holds
                y_down = down_held[0].push_frames(y, down_held[1][k])
            u = control(k, y_down, pc)
            bad = nonfinite(u, SURFACE_NAMES)
            if bad is not None:
                verdict = f"{DIVERGED}: law's surface commands not finite ({bad}) at t={t:.3f} s"
                break
            if up_held is not None:  # what the aircraft's receiver holds
                u = up_held[0].push_frames(u, up_held[1][k])
            u_applied = u
            ts[k] = t
            ys[k] = y
            ps[k] = pc
            us[k] = u_applied
            thr = throttle_fn(t)
            y = np.asarray(plant.step(u_applied, thr), dtype=float)
            if telemetry is not None:
                telemetry.frame(y, thr)
            if estimator is not None:
                estimator.publish(estimator.frame(k), telemetry, display)
            if display is not None:
                display.frame(y, pc)
        else:
            k = n_frames
    except LinkLost as exc:
        verdict = str(exc)
        lost = True
    except KeyboardInterrupt:  # SIGINT without `interrupt.StopOnSignals`: the same verdict
        verdict = _interrupted(k * dt, 2)
    except GroundFault as exc:  # the law failed in frame k: nothing was applied for it
        verdict = str(exc)
    except HarnessError as exc:  # e.g. JSBSim stopped: end the run, keep what was flown
        verdict = f"aborted at t={k * dt:.3f} s: {exc}"
    finally:
        try:
            if estimator is not None:  # a completed run's last estimates, before its end
                estimator.publish(estimator.finish(wait=verdict == COMPLETED), telemetry, display)
            if telemetry is not None:  # before the link closes: the .tlog gets the end too
                if verdict != COMPLETED:
                    telemetry.state = MAV_STATE_CRITICAL
                    telemetry.heartbeat()
                telemetry.status(f"run end: {verdict}", "info" if verdict == COMPLETED
                                 else "critical")
                telemetry.close()
        finally:  # a full disk under the tlog must not leave the ground process running
            control.close(lost=lost)
        if lost and control.ground_exit:
            verdict += f" ({control.ground_exit})"
    link_stats = control.stats()
    if stick is not None:
        link_stats["stick"] = stick.counters()
    result = FlightResult(
        dt, ts[:k], ys[:k], ps[:k], us[:k], verdict, link_stats, event_log,
        declared=control.declared.to_dict() if control.declared is not None else None,
        stick=stick.record()[:k] if stick is not None else None,
        pacing=pacer.stats() if pacer is not None else None,
        in_flight_margins=None if estimator is None else [
            e.manifest() for e in estimator.estimates])
    if out_dir is not None:
        result.save(out_dir)
    return result
