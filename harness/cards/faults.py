"""The fault schedule of a card as data, evaluated in sim time; and the input-channel FIFO.

Fault kinds (each with ``start_s`` and an optional ``end_s``; active on [start_s, end_s)):

- ``latency``: a transport delay of ``delay_s`` on the listed input channels (surface-command
  segments or groups, or ``all``). Several latency faults make steps; per channel the most
  recently started active one wins. The runner applies it with `ChannelDelay` (a FIFO in sim
  time, whole frames).
- ``cm_alpha``: change of the pitch stiffness as a ``fraction`` of the nominal C_m_alpha
  (-0.5 = "C_m_alpha reduced by 50 %"): dCm_alpha = fraction * Cm_alpha_nominal (per rad).
- ``cl_p``: ``increment`` added to the roll damping C_l_p (per unit p b / (2V)); +0.2 with a
  negative nominal C_l_p removes roll damping.
- ``surface``: segment failure: ``missing`` (effectiveness 0), ``effectiveness`` (0..1) or
  ``stuck`` at ``stuck_deg`` (omitted: where the surface is at the onset).
- ``damage``: one of NASA's six `dC6_damage` cases (number 1..6 or its name); the T2 model
  itself removes the case's lost surfaces, changes mass, cg and inertia.

Each of ``cm_alpha`` and ``cl_p`` is applied with ``method``:

- ``aero``: in the JSBSim aero model through the properties the T2 model exposes
  (`FaultState.sim_properties`): ``fault/dCm_alpha`` (per rad, dCm = dCm_alpha (alpha -
  alpha_ref) with ``fault/alpha_ref-rad``) and ``fault/dCl_p`` (dCl = dCl_p p b / (2V)).
- ``feedback``: "AirSTAR-style" (seed Section 4.8: "additional feedback loops to change
  stability derivatives ... induced by introducing additional feedback of alpha and p"): the
  same moments produced by surface increments (`FaultState.feedback_surfaces`):
  d_elev = dCm_alpha (alpha - alpha_ref) / Cm_delta_e on all four elevator segments and
  d_ail = dCl_p (p b / 2V) / Cl_delta_a antisymmetric (left + d_ail, right - d_ail), from the
  sensed alpha and p. The runner adds them to the surface commands after the input-channel
  FIFO, at the actuator input (they emulate a change of the airframe, not of the law).
  `FeedbackDerivatives.from_trim` gives the derivatives at the card's trim. Measured on the T2
  at 800 ft, alpha 3 deg (tests/test_faults.py): the elevator loop reproduces dCm within 1 %;
  the aileron loop gives 93 % of dCl and a pitch cross-coupling (dCm = -0.006 at 30 deg/s of
  roll rate) that the aero-model method does not have, as flying it through real ailerons
  would.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
from pydantic import AfterValidator, BaseModel, Field, field_validator, model_validator

from harness.aircraft.sim import DAMAGE_CASES
from harness.aircraft.surfaces import SEGMENT_INDEX, SEGMENTS, SURFACE_GROUPS, expand_channels
from harness.cards.inputs import MAX_TIME_S
from harness.core.inputfiles import FORMAT_CONFIG

DEG = np.pi / 180.0
N_SEG = len(SEGMENTS)
MAX_LATENCY_S = 1.0  # the longest input latency a card may give (s)
DAMAGE_CASE_NAMES: dict[int, str] = dict(enumerate(DAMAGE_CASES, start=1))
_ELEVATOR = np.array([SEGMENT_INDEX[seg] for seg in SURFACE_GROUPS["elevator"]])
_AILERON_L, _AILERON_R = SEGMENT_INDEX["aileron_l"], SEGMENT_INDEX["aileron_r"]


class _Fault(BaseModel):
    model_config = FORMAT_CONFIG

    start_s: float = Field(ge=0.0, le=MAX_TIME_S, description="sim time the fault is injected (s)")
    end_s: float | None = Field(default=None, ge=0.0, le=MAX_TIME_S,
                                description="sim time it is removed (s)")

    @model_validator(mode="after")
    def _end_after_start(self):
        if self.end_s is not None and self.end_s <= self.start_s:
            raise ValueError(f"end_s ({self.end_s}) must be after start_s ({self.start_s})")
        return self

    def active(self, t: float) -> bool:
        """True while the fault is injected at sim time `t` (s)."""
        return self.start_s <= t and (self.end_s is None or t < self.end_s)


def _check_channels(value: str | list[str]) -> str | list[str]:
    expand_channels(value)  # raises ValueError naming an unknown channel
    return value


Channels = Annotated[str | list[str], AfterValidator(_check_channels)]


class Latency(_Fault):
    """Transport delay on input (surface-command) channels."""

    kind: Literal["latency"]
    delay_s: float = Field(ge=0.0, le=MAX_LATENCY_S,
                           description="delay (s), rounded to whole frames")
    channels: Channels = Field(
        default="all", description="'all', group names (elevator, aileron, ...) or segments")


class CmAlpha(_Fault):
    """Change of C_m_alpha as a fraction of its nominal value."""

    kind: Literal["cm_alpha"]
    fraction: float = Field(ge=-2.0, le=2.0, description="-0.5 = C_m_alpha reduced by 50 %")
    method: Literal["aero", "feedback"]


class ClP(_Fault):
    """Increment of the roll-damping derivative C_l_p (per unit p b / 2V)."""

    kind: Literal["cl_p"]
    increment: float = Field(ge=-2.0, le=2.0)
    method: Literal["aero", "feedback"]


class SurfaceFailure(_Fault):
    """Failure of one or more surface segments."""

    kind: Literal["surface"]
    channels: Channels
    mode: Literal["missing", "effectiveness", "stuck"]
    effectiveness: float | None = Field(default=None, ge=0.0, le=1.0)
    stuck_deg: float | None = Field(default=None, ge=-90.0, le=90.0,
                                    description="where it sticks (deg)")

    @model_validator(mode="after")
    def _mode_fields(self) -> SurfaceFailure:
        if self.mode == "effectiveness" and self.effectiveness is None:
            raise ValueError("mode 'effectiveness' needs the field effectiveness (0..1)")
        if self.mode != "effectiveness" and self.effectiveness is not None:
            raise ValueError(f"effectiveness is only used with mode 'effectiveness', "
                             f"not {self.mode!r}")
        if self.mode != "stuck" and self.stuck_deg is not None:
            raise ValueError(f"stuck_deg is only used with mode 'stuck', not {self.mode!r}")
        return self


class Damage(_Fault):
    """One of NASA's dC6_damage cases (1..6 or its name, e.g. 'Vertical Tail Off')."""

    kind: Literal["damage"]
    case: int | str

    @field_validator("case")
    @classmethod
    def _known_case(cls, value: int | str) -> int | str:
        if isinstance(value, int) and value in DAMAGE_CASE_NAMES:
            return value
        if isinstance(value, str) and value in DAMAGE_CASE_NAMES.values():
            return value
        known = "; ".join(f"{k} = {v}" for k, v in DAMAGE_CASE_NAMES.items())
        raise ValueError(f"unknown damage case {value!r} (known: {known})")

    @property
    def case_number(self) -> int:
        """NASA's damage case number 1..6."""
        if isinstance(self.case, int):
            return self.case
        return next(k for k, v in DAMAGE_CASE_NAMES.items() if v == self.case)


Fault = Annotated[Latency | CmAlpha | ClP | SurfaceFailure | Damage, Field(discriminator="kind")]


@dataclass(frozen=True)
class FeedbackDerivatives:
    """What AirSTAR-style feedback needs from the airframe model (per rad, SI).

    cm_delta_e: dCm per rad of all four elevator segments deflected together (negative, since
    + elevator is trailing edge down); cl_delta_a: dCl per rad of antisymmetric aileron
    (left + d, right - d; positive); span_m: reference span b.
    """

    cm_delta_e: float
    cl_delta_a: float
    span_m: float

    @classmethod
    def from_trim(cls, trim_point, sim, delta_rad: float = 0.02) -> FeedbackDerivatives:
        """Central differences of the aero moments about `trim_point` on a `T2Sim`.

        Cm per rad of all four elevator segments together and Cl per rad of antisymmetric
        aileron, from JSBSim's aero moments (``moments/m-aero-lbsft``, ``l-aero-lbsft``) at
        the trim state; re-initialises `sim` at the trim point afterwards.
        """
        state, base, thr = trim_point.state, trim_point.surfaces_rad, trim_point.throttle

        def coefficient(surfaces: np.ndarray, moment: str, length: str) -> float:
            sim.derivatives(state, surfaces, thr)
            return sim[moment] / (sim["aero/qbar-psf"] * sim["metrics/Sw-sqft"] * sim[length])

        def central(direction: np.ndarray, moment: str, length: str) -> float:
            plus = coefficient(base + delta_rad * direction, moment, length)
            minus = coefficient(base - delta_rad * direction, moment, length)
            return (plus - minus) / (2.0 * delta_rad)

        elev = np.zeros(N_SEG)
        for seg in SURFACE_GROUPS["elevator"]:
            elev[SEGMENT_INDEX[seg]] = 1.0
        ail = np.zeros(N_SEG)
        ail[SEGMENT_INDEX["aileron_l"]], ail[SEGMENT_INDEX["aileron_r"]] = 1.0, -1.0
        cm_de = central(elev, "moments/m-aero-lbsft", "metrics/cbarw-ft")
        cl_da = central(ail, "moments/l-aero-lbsft", "metrics/bw-ft")
        span_m = sim["metrics/bw-ft"] * 0.3048
        sim.initialize(state, base, thr)
        return cls(cm_delta_e=cm_de, cl_delta_a=cl_da, span_m=span_m)


@dataclass(frozen=True)
class FaultState:
    """Faults in force at one instant. Arrays are per segment in SEGMENTS order (16,)."""

    t: float
    latency_s: np.ndarray = field(default_factory=lambda: np.zeros(N_SEG))
    cm_alpha_fraction: float = 0.0
    cm_alpha_method: str = "aero"
    cl_p_increment: float = 0.0
    cl_p_method: str = "aero"
    effectiveness: np.ndarray = field(default_factory=lambda: np.ones(N_SEG))
    stuck: np.ndarray = field(default_factory=lambda: np.zeros(N_SEG, dtype=bool))
    stuck_rad: np.ndarray = field(default_factory=lambda: np.zeros(N_SEG))  # NaN: at onset
    damage_case: int = 0
    active: tuple[int, ...] = ()  # indices into the card's fault list

    def sim_properties(self, cm_alpha_nominal: float, alpha_ref_rad: float) -> dict[str, float]:
        """JSBSim property values for this state (aero-method derivatives only).

        cm_alpha_nominal: the model's nominal C_m_alpha (per rad) at the flight condition;
        alpha_ref_rad: the alpha about which the stiffness change acts (the trim alpha).
        """
        props = {
            "fault/dCm_alpha": (self.cm_alpha_fraction * cm_alpha_nominal
                                if self.cm_alpha_method == "aero" else 0.0),
            "fault/alpha_ref-rad": float(alpha_ref_rad),
            "fault/dCl_p": self.cl_p_increment if self.cl_p_method == "aero" else 0.0,
            "fault/damage-case": float(self.damage_case),
        }
        for i, seg in enumerate(SEGMENTS):
            props[f"fault/{seg}/effectiveness"] = float(self.effectiveness[i])
            props[f"fault/{seg}/stuck"] = 1.0 if self.stuck[i] else 0.0
            if not np.isnan(self.stuck_rad[i]):  # NaN = stuck where it is: the sim fills it
                props[f"fault/{seg}/stuck-rad"] = float(self.stuck_rad[i])
        return props

    def apply_to(self, sim, cm_alpha_nominal: float, alpha_ref_rad: float) -> None:
        """Set this state on a `harness.aircraft.sim.T2Sim` (idempotent; call when the state
        changes).

        A segment stuck without ``stuck_deg`` is frozen where the sim has it at that call.
        """
        p = self.sim_properties(cm_alpha_nominal, alpha_ref_rad)
        sim.set_damage(self.damage_case)
        sim.set_aero_increments(p["fault/dCm_alpha"], alpha_ref_rad, p["fault/dCl_p"])
        for i, seg in enumerate(SEGMENTS):
            sim.set_effectiveness(seg, float(self.effectiveness[i]))
            pos = None if np.isnan(self.stuck_rad[i]) else float(self.stuck_rad[i])
            sim.set_stuck(seg, bool(self.stuck[i]), pos if self.stuck[i] else 0.0)

    def feedback_surfaces(self, alpha_rad: float, p_rad_s: float, airspeed_m_s: float,
                          alpha_ref_rad: float, cm_alpha_nominal: float,
                          derivs: FeedbackDerivatives,
                          out: np.ndarray | None = None) -> np.ndarray:
        """Surface increments (rad, (16,)) of the feedback-method faults for sensed alpha, p:
        0.0 + the increment on each elevator segment and the left aileron, 0.0 - it on the
        right one, 0.0 elsewhere; written into `out` (a per-frame buffer) if given."""
        if out is None:
            out = np.zeros(N_SEG)
        else:
            out.fill(0.0)
        if self.cm_alpha_method == "feedback" and self.cm_alpha_fraction != 0.0:
            d_cm = self.cm_alpha_fraction * cm_alpha_nominal * (alpha_rad - alpha_ref_rad)
            out[_ELEVATOR] = 0.0 + d_cm / derivs.cm_delta_e
        if self.cl_p_method == "feedback" and self.cl_p_increment != 0.0:
            p_hat = p_rad_s * derivs.span_m / (2.0 * max(airspeed_m_s, 1.0))
            d_ail = self.cl_p_increment * p_hat / derivs.cl_delta_a
            out[_AILERON_L] = 0.0 + d_ail
            out[_AILERON_R] = 0.0 - d_ail
        return out

    def record(self) -> dict[str, float | int | bool]:
        """Scalar summary for the time history (the ``fault_*`` columns, `harness.core.columns`)."""
        return {
            "fault_active": bool(self.active),
            "fault_latency_max_s": float(np.max(self.latency_s)),
            "fault_cm_alpha_fraction": self.cm_alpha_fraction,
            "fault_cl_p_increment": self.cl_p_increment,
            "fault_damage_case": int(self.damage_case),
            "fault_surfaces_failed": int(np.sum((self.effectiveness < 1.0) | self.stuck)),
        }


def fault_state(faults: list, t: float) -> FaultState:
    """Evaluate the schedule `faults` at sim time `t` (s): the most recently started wins."""
    order = sorted(range(len(faults)), key=lambda i: (faults[i].start_s, i))
    active = tuple(i for i in order if faults[i].active(t))
    latency = np.zeros(N_SEG)
    eff = np.ones(N_SEG)
    stuck = np.zeros(N_SEG, dtype=bool)
    stuck_rad = np.zeros(N_SEG)
    kw: dict = {}
    for i in active:
        f = faults[i]
        if isinstance(f, Latency):
            for seg in expand_channels(f.channels):
                latency[SEGMENT_INDEX[seg]] = f.delay_s
        elif isinstance(f, CmAlpha):
            kw.update(cm_alpha_fraction=f.fraction, cm_alpha_method=f.method)
        elif isinstance(f, ClP):
            kw.update(cl_p_increment=f.increment, cl_p_method=f.method)
        elif isinstance(f, SurfaceFailure):
            for seg in expand_channels(f.channels):
                j = SEGMENT_INDEX[seg]
                stuck[j] = f.mode == "stuck"
                if f.mode == "stuck":
                    stuck_rad[j] = np.nan if f.stuck_deg is None else f.stuck_deg * DEG
                else:
                    stuck_rad[j] = 0.0
                eff[j] = {"missing": 0.0, "effectiveness": f.effectiveness, "stuck": 1.0}[f.mode]
        elif isinstance(f, Damage):
            kw["damage_case"] = f.case_number
    return FaultState(t=float(t), latency_s=latency, effectiveness=eff, stuck=stuck,
                      stuck_rad=stuck_rad, active=active, **kw)


def onset_times(faults: list) -> tuple[float, ...]:
    """Distinct fault start times (s), ascending: the boundaries of the metric windows."""
    return tuple(sorted({f.start_s for f in faults}))


def change_times(faults: list) -> tuple[float, ...]:
    """Distinct start and end times (s), ascending: when the fault state can change."""
    ends = {f.end_s for f in faults if f.end_s is not None}
    return tuple(sorted({f.start_s for f in faults} | ends))


def delay_frames(delay_s: np.ndarray, dt: float,
                 max_delay_s: float = MAX_LATENCY_S) -> np.ndarray:
    """Per-channel delays `delay_s` (s) in whole frames of `dt` (int array); ValueError
    outside 0..max_delay_s."""
    frames = np.rint(np.asarray(delay_s, dtype=float) / dt).astype(int)
    if np.any(frames < 0) or np.any(frames > int(round(max_delay_s / dt))):
        raise ValueError(f"delay outside 0..{int(round(max_delay_s / dt)) * dt:g} s")
    return frames


class ChannelDelay:
    """Per-channel transport delay: a ring buffer of whole frames of `dt`, indexed by frame.

    `push_frames` stores this frame's commands and returns, per channel i, the command stored
    frames[i] frames earlier (`delay_frames`: the delays in frames, computed once per fault
    state, not per frame); `push` takes the delays in seconds. Before that much history exists
    the output is the value given to `reset` (the trim command), so a delay never invents a
    command. One delay on every channel reads one row of the buffer.
    """

    def __init__(self, dt: float, n_channels: int = N_SEG,
                 max_delay_s: float = MAX_LATENCY_S) -> None:
        if dt <= 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        self.dt = dt
        self.n_channels = n_channels
        self.max_delay_s = max_delay_s
        self.max_frames = int(round(max_delay_s / dt))
        self._n = self.max_frames + 1
        self._buf = np.zeros((self._n, n_channels))
        self._columns = np.arange(n_channels)
        self._k = 0
        self._last: np.ndarray | None = None  # the frames of the last call, and what
        self._uniform: int | None = None  # they are: one delay for all channels, or None

    def reset(self, initial: np.ndarray) -> None:
        """Fill the history with `initial` (n_channels,) and restart."""
        self._buf[:] = np.asarray(initial, dtype=float)
        self._k = 0

    def push(self, command: np.ndarray, delay_s: np.ndarray) -> np.ndarray:
        """Store `command` (n_channels,) for this frame; return the delayed commands."""
        return self.push_frames(command, delay_frames(delay_s, self.dt, self.max_delay_s))

    def push_frames(self, command: np.ndarray, frames: np.ndarray,
                    plus: np.ndarray | None = None) -> np.ndarray:
        """Store `command` (n_channels,); return per channel the command of frames[i] frames
        ago (frames: (n_channels,) int in 0..max_frames, from `delay_frames`), a new array,
        with `plus` (n_channels,) added if given."""
        if frames is not self._last:
            if np.any(frames < 0) or np.any(frames > self.max_frames):
                raise ValueError(f"delay outside 0..{self.max_frames * self.dt:g} s")
            self._last = frames
            first = int(frames[0]) if len(frames) else 0
            self._uniform = first if np.all(frames == first) else None
        k, n = self._k, self._n
        self._k = k + 1
        row = k % n
        self._buf[row] = command
        if self._uniform is not None:
            out = self._buf[(k - self._uniform) % n]
            return out.copy() if plus is None else out + plus
        out = self._buf[(k - frames) % n, self._columns]
        return out if plus is None else out + plus
