"""The design's loop as the harness flies it, frame by frame, linearized: what a plant-input
OMS on a run identifies.

The design's linear loop (`controllers.analysis`, `harness identify`'s linear column) is
continuous: the airframe's six body states, the law's integrators as 1/s, and the vehicle's
`LoopDynamics` (first-order 5 Hz actuators and 16 Hz filter, one pure delay with half a frame
of hold). The harness flies a 200 Hz loop instead. Its linearization, per frame T:

- the airframe as JSBSim integrates it, attitude included (`DiscreteAirframe`);
- whole frames of pure delay from the law's command to the sensing it answers: AirSTAR's
  uplink, the actuators' command delay and the sensor bus (`t2_params.json`), and the
  lockstep's frame (a command computed from frame k's sensing is applied at the next step);
- the actuators' lag as JSBSim's `<lag>` discretizes it (bilinear:
  y_k = c_a (x_k + x_k-1) + c_b y_k-1, c_a = T a / (2 + T a), c_b = (2 - T a) / (2 + T a));
- the anti-aliasing filter as `harness.aircraft.sensor_path` steps it
  (y_k = e^(-T/tau) y_k-1 + (1 - e^(-T/tau)) x_k);
- the law's rate-error integrators as `controllers.baseline.RateServo` steps them (forward
  Euler: x_I(k+1) = x_I(k) + T (r - y), i.e. T / (z - 1) for 1/s);
- a card's input latency, whole frames on a channel, and its link's one-frame pipeline.

DF-MRAC's frozen adaptive element stays continuous (as `controllers.analysis` has it): only
the airframe, the vehicle's chain and the servo's integrators are the flown ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from controllers.design import Design
from harness.aircraft.discrete_airframe import DiscreteAirframe
from harness.aircraft.linearize import LinearModel
from harness.aircraft.model_params import model_params
from harness.aircraft.sim import FRAME_DT, T2Sim
from harness.aircraft.trim import TrimPoint
from harness.flight.faulted_loop import (
    card_state,
    channel_delays,
    check_modelled,
    describe,
    linearized_under,
    loop_label,
)
from harness.flight.faults import FaultState

# the label's faults for a run whose card cannot be read (`identified_run.card_of`: None)
NO_CARD = ("none known (the run's card could not be read): no faults, AirSTAR's latencies on "
           "and no link pipeline assumed")


@dataclass(frozen=True)
class FlownChain:
    """The flown loop's scalar chain besides airframe and law, as a card switches it: AirSTAR's
    uplink and sensor path (`harness.cards.card.InherentLatencies`) and the link's one-frame
    pipeline (`LinkSettings.pipeline`)."""

    uplink: bool = True
    sensor_path: bool = True
    pipeline: bool = False

    @classmethod
    def of_card(cls, card) -> FlownChain:
        """The chain of a `harness.cards.card.Card` (None: the defaults)."""
        if card is None:
            return cls()
        return cls(card.latencies.uplink, card.latencies.sensor_path, card.link.pipeline)

    def frames(self, dt_s: float = FRAME_DT) -> int:
        """Whole frames of pure delay besides the airframe's own step: the actuator command
        delay, uplink and sensor bus as switched, the lockstep's frame and the pipeline's."""
        p = model_params()
        lat = p["loop_latencies"]
        total = (p["actuators"]["command_delay_s"]
                 + (lat["uplink_delay_s"] if self.uplink else 0.0)
                 + (lat["sensor_bus_delay_s"] if self.sensor_path else 0.0))
        frames = round(total / dt_s)
        if not math.isclose(frames * dt_s, total, abs_tol=1e-9):
            raise ValueError(f"the loop's delays ({total} s) are not whole {dt_s} s frames")
        return int(frames) + 1 + int(self.pipeline)

    def response(self, w: np.ndarray, dt_s: float = FRAME_DT) -> np.ndarray:
        """(len(w),) at z = e^{jwT}: the frames of pure delay, JSBSim's bilinear actuator lag
        and (with the sensor path) its discrete filter."""
        p = model_params()
        z = np.exp(1j * np.asarray(w, dtype=float) * dt_s)
        lag = 2.0 * math.pi * p["actuators"]["bandwidth_hz"]                 # rad/s
        ca, cb = dt_s * lag / (2.0 + dt_s * lag), (2.0 - dt_s * lag) / (2.0 + dt_s * lag)
        out = z ** -self.frames(dt_s) * ca * (1.0 + 1.0 / z) / (1.0 - cb / z)
        if not self.sensor_path:
            return out
        pole = math.exp(-dt_s * 2.0 * math.pi * p["loop_latencies"]["anti_aliasing_hz"])
        return out * (1.0 - pole) / (1.0 - pole / z)


@dataclass(frozen=True)
class FlownPlant:
    """The airframe and chain the design's law flies at 200 Hz, in the design's coordinates
    (a `harness.flight.identification.LinearPlant`): `response(w)` (len(w), 9, M) is
    [u v w p q r x_I] per unit channel input, with the flown chain in place of
    `design.loop`, so that `controllers.analysis`'s loop gains give the flown loop."""

    design: Design
    airframe: DiscreteAirframe
    delay_s: np.ndarray                 # (M,) a card's input latency per design channel
    description: str                    # the faults in force ("" for none)
    chain: FlownChain = FlownChain()
    airspeed_m_s: float | None = None   # the airspeed linearized at (None: the run's trim)

    def response(self, w: np.ndarray) -> np.ndarray:
        w = np.asarray(w, dtype=float)
        t = self.airframe.dt_s
        z = np.exp(1j * w * t)
        body = self.airframe.response(w)                                  # (N, 6, M)
        integrators = (-t / (z - 1.0))[:, None, None] * body[:, 3:6]      # RateServo
        out = np.concatenate([body, integrators], axis=1)
        scalar = self.chain.response(w, t) / self.design.loop.response(w)
        latency = np.exp(-1j * w[:, None] * self.delay_s[None, :])        # (N, M)
        return out * scalar[:, None, None] * latency[:, None, :]

    def label(self) -> str:
        return loop_label("the design's law on the T2 as flown at 200 Hz (frames, JSBSim's "
                          "integrators)", self.description, self.airspeed_m_s)


def model_plant(design: Design, model: LinearModel, tp: TrimPoint, delay_s: np.ndarray,
                description: str, chain: FlownChain = FlownChain(),
                airspeed_m_s: float | None = None) -> FlownPlant:
    """The flown loop's plant of a linearized T2 `model` at `tp` (its trim velocity) in the
    coordinates of `design`, with `delay_s` (M,) of input latency per design channel and
    `chain` as the card switches it; `airspeed_m_s`: the airspeed `tp` was trimmed at, when
    not the run's (for the label)."""
    cols = [model.inputs.index(s) for s in design.segments]
    airframe = DiscreteAirframe(model, tp, model.B[:, cols] @ design.mixing, design.dt_s)
    return FlownPlant(design, airframe, np.asarray(delay_s, dtype=float), description, chain,
                      airspeed_m_s)


def flown_plant(design: Design, tp: TrimPoint, sim: T2Sim, state: FaultState,
                chain: FlownChain = FlownChain(),
                airspeed_m_s: float | None = None) -> FlownPlant:
    """The flown loop's plant at `tp` with `state`'s aero-method changes set on JSBSim (as
    `harness.flight.faulted_loop.faulted_plant`) and its input latency (`model_plant`'s other
    arguments); UnmodelledFault for what has no linear model. Leaves `sim` with no faults
    set."""
    check_modelled(state)
    return model_plant(design, linearized_under(tp, sim, state), tp,
                       channel_delays(design, state.latency_s), describe(state), chain,
                       airspeed_m_s)


def flown_card_plant(design: Design, tp: TrimPoint, sim: T2Sim, card, t_s: float,
                     airspeed_m_s: float | None = None) -> FlownPlant:
    """`flown_plant` of a card (`harness.cards.card.Card`: its faults at sim time `t_s` (s),
    its chain; None, a run whose card cannot be read: no faults and the default chain, said
    in the label)."""
    state = FaultState(t=t_s) if card is None else card_state(card.faults, t_s)
    plant = flown_plant(design, tp, sim, state, FlownChain.of_card(card), airspeed_m_s)
    return plant if card is not None else replace(plant, description=NO_CARD)
