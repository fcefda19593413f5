"""The linear model of a faulted run's loop, for the linear column of `harness identify`.

The design's loop at the plant input (`controllers.analysis`) assumes the undamaged airframe.
With a card's faults in force the law is unchanged (its gains, allocation, adaptive element
and `Design.loop` are the design's) but the aircraft it closes the loop around is not:

- aero-method C_m_alpha fraction and C_l_p increment (`harness.cards.faults`): the T2 is
  linearized again about the run's trim with the fault state set on JSBSim as the flight sets
  it (`linearized_under`, also `harness design`'s faulted plants); both changes vanish at the
  trim (alpha = alpha_ref, p = 0), so the trim holds;
- input latency (the card's ``latency`` faults, added after the plant-input break, before the
  actuators): the exact pure delay e^{-j w tau_c} on each design channel c, which must have
  one delay on all its segments.

Other faults (feedback-method changes, surface failures, damage cases, link faults) have no
linear model here: `faulted_plant` raises `UnmodelledFault` naming them, and the caller
reports no linear prediction rather than the undamaged one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.design import PLANT_STATES, Design, augment_with_integrators
from controllers.margins import plant_response
from harness.aircraft.linearize import LinearModel, cm_alpha, linearize
from harness.aircraft.sim import SEGMENTS, T2Sim
from harness.aircraft.trim import TrimPoint
from harness.flight.faults import FaultState, fault_state
from harness.flight.identification import UnmodelledFault


@dataclass(frozen=True)
class FaultedPlant:
    """The airframe the design's law flies under a fault state, in the design's coordinates.

    a (9, 9), b (9, M): the design model (plant + rate-error integrators, `Design.a`, `.b`)
    of the re-linearized T2; delay_s (M,): input latency per design channel (s)."""

    a: np.ndarray
    b: np.ndarray
    delay_s: np.ndarray
    description: str                    # the faults in force ("" for none)
    airspeed_m_s: float | None = None   # the airspeed linearized at (None: the run's trim)

    def label(self) -> str:
        """Which loop this is, in words (what `harness identify` prints)."""
        return loop_label("the design's law on the T2 re-linearized", self.description,
                          self.airspeed_m_s)

    def response(self, w: np.ndarray) -> np.ndarray:
        """(jw I - A)^-1 B e^{-jw tau} per channel, (len(w), 9, M), complex."""
        w = np.asarray(w, dtype=float)
        delay = np.exp(-1j * w[:, None] * self.delay_s[None, :])      # (N, M)
        return plant_response(self.a, self.b, w) * delay[:, None, :]


def loop_label(loop: str, description: str, airspeed_m_s: float | None) -> str:
    """`loop` in words with the faults in force (`describe`) and the airspeed linearized at
    when not the run's trim (None)."""
    if description:
        loop += f" with the card's faults at mid-record: {description}"
    if airspeed_m_s is not None:
        loop += f"; at {airspeed_m_s:.2f} m/s, the analysed windows' mean airspeed"
    return loop


def describe(state: FaultState) -> str:
    """The faults of `state` in words (degrees and percent at this report boundary)."""
    parts = []
    if state.cm_alpha_fraction != 0.0:
        parts.append(f"C_m_alpha {100 * state.cm_alpha_fraction:+.0f} % ({state.cm_alpha_method})")
    if state.cl_p_increment != 0.0:
        parts.append(f"C_l_p {state.cl_p_increment:+.2f} ({state.cl_p_method})")
    lat = state.latency_s
    if np.any(lat > 0.0):
        where = ("every segment" if np.all(lat == lat[0]) else
                 ", ".join(s for s, d in zip(SEGMENTS, lat, strict=True) if d > 0.0))
        parts.append(f"input latency {float(np.max(lat)):.3f} s on {where} (e^-s tau)")
    failed = [s for s, e, st in zip(SEGMENTS, state.effectiveness, state.stuck, strict=True)
              if e < 1.0 or st]
    if failed:
        parts.append(f"surface failures on {', '.join(failed)}")
    if state.damage_case:
        parts.append(f"damage case {state.damage_case}")
    return "; ".join(parts)


def unmodelled_faults(state: FaultState) -> list[str]:
    """What of `state` no linear model here has, in words (empty: all of it modelled)."""
    out = []
    if state.cm_alpha_fraction != 0.0 and state.cm_alpha_method != "aero":
        out.append(f"C_m_alpha by the {state.cm_alpha_method} method")
    if state.cl_p_increment != 0.0 and state.cl_p_method != "aero":
        out.append(f"C_l_p by the {state.cl_p_method} method")
    if np.any(state.effectiveness < 1.0) or np.any(state.stuck):
        out.append("surface failures")
    if state.damage_case:
        out.append(f"damage case {state.damage_case}")
    return out


def check_modelled(state: FaultState) -> None:
    """UnmodelledFault naming what of `state` has no linear model here."""
    missing = unmodelled_faults(state)
    if missing:
        raise UnmodelledFault(f"no linear model of {', '.join(missing)}")


def card_state(faults: list, t_s: float) -> FaultState:
    """The fault state of a card's fault list at sim time `t_s` (s); UnmodelledFault for
    link faults in force, which no linear model here has."""
    state = fault_state(faults, t_s)
    if any(faults[i].kind == "link" for i in state.active):
        raise UnmodelledFault("no linear model of link faults")
    return state


def channel_delays(design: Design, latency_s: np.ndarray) -> np.ndarray:
    """(M,) the latency (s) of each design channel from the per-segment latencies (16,);
    UnmodelledFault if a channel's segments have different delays."""
    out = np.zeros(len(design.channels))
    for j, name in enumerate(design.channels):
        delays = {float(latency_s[SEGMENTS.index(s)])
                  for s, m in zip(design.segments, design.mixing[:, j], strict=True) if m != 0.0}
        if len(delays) > 1:
            raise UnmodelledFault(f"channel {name}'s segments have different latencies "
                                  f"{sorted(delays)} s; no common pure delay to model")
        out[j] = delays.pop() if delays else 0.0
    return out


def linearized_under(tp: TrimPoint, sim: T2Sim, state: FaultState) -> LinearModel:
    """The T2 linearized at `tp` with `state` set on JSBSim about the trim's alpha and the
    nominal C_m_alpha there, as a card's flight sets it (`CardAircraft`); leaves `sim` with no
    faults set."""
    alpha_ref = math.radians(tp.alpha_deg)
    nominal = cm_alpha(tp, sim)
    try:
        state.apply_to(sim, nominal, alpha_ref)
        return linearize(tp, sim)
    finally:
        FaultState(t=0.0).apply_to(sim, nominal, alpha_ref)


def faulted_plant(design: Design, tp: TrimPoint, sim: T2Sim, state: FaultState,
                  airspeed_m_s: float | None = None) -> FaultedPlant:
    """The T2 at `tp` with `state`'s aero-method changes set, linearized, in the coordinates
    of `design` (its plant states, its channels' mixing, its integrators), and the state's
    input latency per channel. `airspeed_m_s`: the airspeed `tp` was trimmed at, when not
    the run's (for the label). Leaves `sim` with no faults set."""
    check_modelled(state)
    return design_plant(design, linearized_under(tp, sim, state),
                        channel_delays(design, state.latency_s), describe(state), airspeed_m_s)


def design_plant(design: Design, model: LinearModel, delay_s: np.ndarray, description: str,
                 airspeed_m_s: float | None = None) -> FaultedPlant:
    """A linearized T2 `model` (`harness.aircraft.linearize`) in the coordinates of `design`
    (its plant states, its channels' mixing, its integrators), with `delay_s` (M,) of input
    latency per design channel."""
    a_p, b_seg = model.subsystem(PLANT_STATES, design.segments)
    a, b, _ = augment_with_integrators(a_p, b_seg @ design.mixing)
    return FaultedPlant(a, b, np.asarray(delay_s, dtype=float), description, airspeed_m_s)


def card_plant(design: Design, tp: TrimPoint, sim: T2Sim, faults: list, t_s: float,
               airspeed_m_s: float | None = None) -> FaultedPlant | None:
    """`faulted_plant` of a card's fault list at sim time `t_s` (s); None when no fault is
    in force then and `tp` is the run's trim (`airspeed_m_s` None): the design's own loop
    holds."""
    state = card_state(faults, t_s)
    if not state.active and airspeed_m_s is None:
        return None
    return faulted_plant(design, tp, sim, state, airspeed_m_s)
