"""The aircraft side of a card's flight: the worker's JSBSim T2 with what the test conductor
injects there, read from the card's compiled plan (`harness.flight.plan`): faults, the
input-channel latency, AirSTAR-style feedback, turbulence, sensor errors and AirSTAR's own
loop latencies (`harness.aircraft.sensor_path`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from harness.aircraft import fast_paths
from harness.aircraft.disturbances import GUST_PROPERTIES, GustRotation
from harness.aircraft.sensor_path import SensorPath
from harness.aircraft.sim import (
    SEGMENTS,
    SENSOR_FIELDS,
    SensorFrame,
    T2Sim,
    model_params,
    reused_sim,
)
from harness.cards.card import Card
from harness.cards.faults import MAX_LATENCY_S
from harness.cards.limits import DIVERGED
from harness.core.errors import HarnessError
from harness.flight.announce import announcements
from harness.flight.condition import FlightCondition
from harness.flight.faults import FaultState
from harness.flight.plan import FlightPlan, compile_plan, first_frame_at
from harness.link.latency import ChannelDelay

ACCELERATIONS = tuple(f"accelerations/{a}dot-rad_sec2" for a in "pqr")
# and the body rates relative to the air mass the aero model used (the rates less JSBSim's
# rotational turbulence): the simulation's truth the equation error can be read against
AERO_RATES = tuple(f"velocities/{a}-aero-rad_sec" for a in "pqr")
RECORDED_WITH_OMS = ACCELERATIONS + AERO_RATES


class CardAircraft:
    """The aircraft side of a card: JSBSim plus what the test conductor injects there.

    Flies the card's compiled `FlightPlan` (`harness.flight.plan`; compiled here unless
    given), indexing it by frame k. Each frame: the fault state of the plan when k is a change
    frame (set on the sim when the active faults change), AirSTAR's uplink delay and the test
    conductor's per-channel input latency ring buffer on the commanded surfaces,
    the card's plant-input OMS (`harness.flight.plan.PlantExcitation`) added to the received
    commands, AirSTAR-style alpha and p feedback through the surfaces, the plan's Dryden gusts, one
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
        self._bias, self._noise = self.plan.sensor_bias, self.plan.sensor_noise
        latencies = model_params()["loop_latencies"]
        self.sensor_path = (SensorPath(SENSOR_FIELDS, latencies, self.dt)
                            if card.latencies.sensor_path else None)
        # what the C fast path of `_sense` fills and steps (row j: the j-th sensed frame)
        self._sensed_rows = np.empty(self._noise.shape)
        self._path_state = ((None, None) if self.sensor_path is None else
                            (self.sensor_path.workspace, self.sensor_path.counters))
        # AirSTAR's uplink delay (whole frames) and the card's input latency, one FIFO: the
        # command of frame k applied at k + uplink + latency (the trim before that)
        self.uplink_frames = (round(latencies["uplink_delay_s"] / self.dt)
                              if card.latencies.uplink else 0)
        self.delay = ChannelDelay(self.dt, len(SEGMENTS),
                                  max_delay_s=MAX_LATENCY_S + self.uplink_frames * self.dt)
        self.delay.reset(tp.surfaces_rad)
        # the plan's linear gusts [u_g, v_g, w_g] (m/s, body) by frame, contiguous rows
        self._gusts = (None if self.plan.gusts is None
                       else np.ascontiguousarray(self.plan.gusts[:, :3]))
        if self._gusts is not None:
            self._write_gusts = GustRotation(tuple(self.sim.setter(p) for p in GUST_PROPERTIES))
        self._limit_check = self.plan.limit_check
        self._limit_bounds = self._limit_check.native_bounds  # for the C check, every frame
        self._no_feedback = np.zeros(len(SEGMENTS))  # added when no feedback fault is in force
        self._increments = np.zeros(len(SEGMENTS))  # the feedback faults' (each frame anew)
        self._faults: FaultState | None = None
        self._change_frames = frozenset(self.plan.change_frames)
        self._events = self._events_by_frame()
        # the plant-input OMS: (N, 16) segment increments, added to the received commands
        ex = self.plan.excitation
        self._oms = None if ex is None else np.ascontiguousarray(ex.signals @ ex.directions.T)
        self.injected: list[np.ndarray] = []  # surface commands after the OMS (rad, (16,))
        # with an OMS, per frame the body angular accelerations JSBSim computed (at the state
        # it propagated to first, with the frame's surface positions) and the air-relative body
        # rates its aero used (`RECORDED_WITH_OMS`): the equation error's measured derivatives
        # and its truth of the rates (harness.flight.identification)
        self.accelerations: list[tuple[float, ...]] = []
        self._recorded_with_oms = tuple(self.sim.getter(n) for n in RECORDED_WITH_OMS)
        self.k = 0
        self.true_frames: list[SensorFrame] = [self.frame]
        self.sensed: list[np.ndarray] = []
        self.applied: list[np.ndarray] = []
        self.positions: list[list[float]] = []  # surface positions (rad) after each frame
        self.fault_rows: list[dict[str, float]] = []
        self.events: list[str] = []
        self._apply_faults(0)
        self.y0 = self._sense(self.frame)

    def _sense(self, frame: SensorFrame) -> np.ndarray:
        """The j-th sensed frame: true + bias + the plan's noise row j, then the sensor path
        (after the first frame, which starts the path, by the C fast path when it is built and
        does not decline: `harness.aircraft._frame`, the same operations)."""
        j = len(self.sensed)
        fast = fast_paths.frame
        if j and fast is not None and fast.sense(frame, j, self._bias, self._noise,
                                                 self._sensed_rows, *self._path_state):
            y = self._sensed_rows[j]
            self.sensed.append(y)
            return y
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
            self._latency = self.plan.latency_frames[k] + self.uplink_frames
            self._record = fs.record()
            self._feedback = ((fs.cm_alpha_method == "feedback" and fs.cm_alpha_fraction != 0.0)
                              or (fs.cl_p_method == "feedback" and fs.cl_p_increment != 0.0))

    def step(self, surfaces: np.ndarray, throttle: float) -> np.ndarray:
        """Frame k: the commanded surfaces (16,) rad as received over the link -> sensed y."""
        k = self.k
        if k in self._change_frames:
            self._apply_faults(k)
        f = self.frame
        if self._oms is not None:  # at the loop break: after the law, before the uplink FIFO
            surfaces = np.asarray(surfaces, dtype=float) + self._oms[k]
            self.injected.append(surfaces)
        # the delayed command plus the feedback faults' increments (none: + 0.0, the same sum,
        # so that a -0.0 command is applied as +0.0 either way)
        u = self.delay.push_frames(surfaces, self._latency, self._faults.feedback_surfaces(
            f.alpha, f.p, f.V, self.alpha_ref, self.cond.cm_alpha, self.cond.feedback,
            self._increments) if self._feedback else self._no_feedback)
        if self._gusts is not None:
            self._write_gusts(self._gusts[k], f.phi, f.theta, f.psi)
        self.applied.append(u)
        self.fault_rows.append(self._record)  # shared by the frames of one fault state
        self.frame = self.sim.step(u, throttle)
        self.positions.append(self.sim.surface_position_list())
        if self._oms is not None:
            self.accelerations.append(tuple(get() for get in self._recorded_with_oms))
        self.true_frames.append(self.frame)
        self.k = k + 1
        return self._sense(self.frame)

    def card_events(self, k: int, t: float) -> Sequence[str]:
        """closed_loop's event hook: the test conductor's calls of frame k (events ahead and
        inputs starting, `harness.flight.announce`) and faults starting or ending (STATUSTEXT)."""
        return self._events.get(k, ())

    def _events_by_frame(self) -> dict[int, list[str]]:
        """`card_events` of every frame that has any, from the plan."""
        calls = announcements(self.card, lambda t: first_frame_at(t, self.dt))
        out = {k: list(texts) for k, texts in calls.items()}
        for k in self.plan.change_frames:
            active = self.plan.fault_states[k].active
            faults = [f"fault {f.kind} {'on' if i in active else 'off'}"
                      for i, f in enumerate(self.card.faults)
                      if k in {first_frame_at(f.start_s, self.dt),
                               first_frame_at(f.end_s if f.end_s is not None else math.inf,
                                              self.dt)}]
            if faults:
                out[k] = out.get(k, []) + faults
        return out

    def knock_it_off(self, k: int, t: float, y: np.ndarray) -> str | None:
        """closed_loop's per-frame hook: the card's limits on the TRUE state of frame k (a
        non-finite value trips a limit and ends the run as diverged)."""
        frame = self.true_frames[k]
        fast = fast_paths.frame  # the limit check's expressions in C, when all are met
        if fast is not None and fast.within_limits(frame, self._limit_bounds):
            return None
        hit = self._limit_check(frame)
        if hit is None:
            return None
        if not math.isfinite(hit.value):
            return f"{DIVERGED}: true state {hit.limit} is {hit.value} at t={hit.t:.3f} s"
        return f"{hit.verdict}: {hit}"

