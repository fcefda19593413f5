"""Flight test cards: the YAML format and its schema. A card is data.

A card says what to fly (flight condition, controllers, duration), what the pilot does
(programmed test inputs per axis, `harness.cards.inputs`), what the test conductor injects (fault
schedule, `harness.cards.faults`), the air and sensors (`harness.cards.environment`, seeded from
the card), when to knock it off (`harness.cards.limits`) and how to judge the runs (pass criteria,
`harness.cards.criteria`, on the metrics of `harness.flight.metrics`). Units are in the field
names (``alt_ft``, ``amplitude_deg_s``).

Loading (`harness.cards.loading.load_card`) reports every problem as one line
``file:line: field.path: message``. This module imports no physics, link, flight or results
code: what a flight needs from a card (pilot command sampled per frame, fault states per change
frame, limits, random streams, sensor errors, turbulence) is compiled from it by
`harness.flight.plan.compile_plan(card, cond, dt)`, and the flight layer reads that plan.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from pydantic import (
    BaseModel,
    Field,
    PrivateAttr,
    ValidationInfo,
    field_validator,
    model_validator,
)

from controllers.channel_sets import AIRSTAR, CHANNEL_SET_NAMES
from controllers.design import FLIGHT, GAIN_SET_NAMES
from controllers.errors import ControllerInputError
from controllers.law import check_gains
from harness.cards import excitation as plant_excitation
from harness.cards import faults as fault_schedule
from harness.cards import inputs as test_inputs
from harness.cards import law_names
from harness.cards.criteria import Criterion, CriterionError
from harness.cards.dispersions import Dispersions
from harness.cards.environment import Environment
from harness.cards.limits import Limits
from harness.core.errors import HarnessError
from harness.core.frame import FRAME_DT
from harness.core.inputfiles import (
    FORMAT_CONFIG,
    LAW_NAME_MAX,
    LAW_NAME_PATTERN,
    Bounded,
    CardId,
    ControllerName,
)
from harness.core.signing_key import load_signing_key


class _Model(BaseModel):
    model_config = FORMAT_CONFIG


class Condition(_Model):
    """Trim flight condition: altitude and either alpha or true airspeed; configuration."""

    alt_ft: float = Field(gt=0.0, le=40000.0, description="pressure altitude (ft)")
    alpha_deg: float | None = Field(default=None, ge=-5.0, le=15.0,
                                    description="trim angle of attack (deg)")
    airspeed_ft_s: float | None = Field(default=None, gt=0.0, le=400.0,
                                        description="trim true airspeed (ft/s)")
    flaps_deg: float = Field(default=0.0, ge=0.0, le=30.0)
    gear: Literal["up", "down"] = "up"

    @model_validator(mode="after")
    def _one_trim_target(self) -> Condition:
        if (self.alpha_deg is None) == (self.airspeed_ft_s is None):
            raise ValueError("give exactly one of alpha_deg and airspeed_ft_s")
        return self

    def trim_kwargs(self) -> dict[str, float | None]:
        """Keyword arguments of `harness.aircraft.trim.trim` for this condition."""
        return {"alt_ft": self.alt_ft, "alpha_deg": self.alpha_deg,
                "airspeed_ft_s": self.airspeed_ft_s}


class ControllerSpec(_Model):
    """A controller to fly: a run name (used in criteria and reports), its law, overrides.

    `law` names a control law (`harness.cards.law_names`): an entry point of the group
    ``airstar_harness.laws`` - the shipped ``baseline`` (robust-servo LQR-PI), ``dfmrac_alr``
    (DF-MRAC with ALR, eqs 153-155), ``dfmrac`` (the same with kappa_m = 0), ``mrac`` (eq 7)
    and the seed's other laws (README, "The seed's laws on the T2"), or a user's plug-in - or
    ``module:factory`` for a factory on PYTHONPATH. `gains` are the law's parameters, passed to
    its factory (for the shipped laws: fields of `DFMRACParams` or `MRACParams`, e.g.
    ``kappa_m``, ``tau_s``). `gain_set` names the design's DF-MRAC parameter set the shipped
    DF-MRAC laws start from: ``flight`` (the rule of `controllers.analysis.flight_gain_set`
    at the card's condition) or ``seed-gtm`` (the seed's printed Section 4.7 gains).
    """

    name: ControllerName
    law: str = Field(pattern=LAW_NAME_PATTERN, max_length=LAW_NAME_MAX)
    description: str = ""
    design: dict[str, Any] = Field(default_factory=dict,
                                   description="overrides of the design step (free form)")
    gain_set: Literal[GAIN_SET_NAMES] = Field(
        default=FLIGHT, description="DF-MRAC's named gain set (flight, seed-gtm, seed-gtm-rad)")
    # the design's independent channels (controllers.channel_sets.CHANNEL_SETS): the AirSTAR
    # six (elevator, aileron, rudder left/right or upper/lower) or the seed's Section 4.7 set
    channels: Literal[CHANNEL_SET_NAMES] = Field(
        default=AIRSTAR, description="the design's channel set (airstar, seed-gtm-6)")
    gains: dict[str, Bounded | list[Bounded]] = Field(
        default_factory=dict, description="the law's parameters")

    @field_validator("law")
    @classmethod
    def _loadable_law(cls, law: str) -> str:
        try:
            law_names.load_factory(law)  # unknown entry points, import errors: one line here
        except HarnessError as exc:
            raise ValueError(str(exc)) from None
        return law

    @model_validator(mode="after")
    def _known_gains(self) -> ControllerSpec:
        allowed = law_names.param_names(self.law)
        unknown = sorted(set(self.gains) - set(allowed)) if allowed is not None else []
        if unknown:
            known = ", ".join(allowed) if allowed else "none"
            raise ValueError(f"law {self.law!r} has no gain(s) {', '.join(unknown)} "
                             f"(its gains: {known})")
        try:
            check_gains(self.law, FRAME_DT, **self.law_params())
        except ControllerInputError as exc:
            raise ValueError(f"gains: {exc}") from None
        return self

    def law_params(self) -> dict[str, float | tuple[float, ...]]:
        """`gains` as keyword arguments of the law's factory (lists as tuples)."""
        return {k: tuple(v) if isinstance(v, list) else v for k, v in self.gains.items()}


class Inputs(_Model):
    """Programmed test inputs per rate axis (summed on an axis)."""

    p: list[test_inputs.TestInput] = Field(default_factory=list, description="roll rate")
    q: list[test_inputs.TestInput] = Field(default_factory=list, description="pitch rate")
    r: list[test_inputs.TestInput] = Field(default_factory=list, description="yaw rate")


class LinkSettings(_Model):
    """How the control link runs the card (harness.flight.control_link.LinkOptions)."""

    pipeline: bool = Field(
        default=False,
        description="let the aircraft step while the ground computes: the surface commands "
                    "of frame k are applied in frame k + 1 (an explicit, deterministic "
                    "one-frame transport delay; the trim in frame 0), the same in-process and "
                    "over UDP")
    key_file: str | None = Field(
        default=None, min_length=1, max_length=255,
        description="MAVLink 2 signing key file (64 hex digits or a passphrase), relative to "
                    "the card's folder: both sides sign every packet and drop unsigned or "
                    "wrongly signed ones (`harness run --key` replaces it); never recorded")

    packet_loss: float = Field(
        default=0.0, ge=0.0, le=0.5,
        description="probability a datagram is lost in flight, each way (seeded from the "
                    "card): the lockstep retransmits it, so the history is unchanged; "
                    "link_stats.json counts them. A frame the law must miss is a link fault")
    packet_duplication: float = Field(
        default=0.0, ge=0.0, le=0.5,
        description="probability a datagram is duplicated in flight, each way (as packet_loss)")
    packet_reorder: float = Field(
        default=0.0, ge=0.0, le=0.5,
        description="probability a datagram is overtaken by the next, each way (as "
                    "packet_loss)")

    _key_path: Path | None = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _read_key(self, info: ValidationInfo) -> LinkSettings:
        if self.key_file is not None:
            path = Path((info.context or {}).get("base_dir", ".")) / self.key_file
            if not (info.context or {}).get("key_given"):  # else --key replaces it, unread
                load_signing_key(path)  # a ValueError is the card's one-line problem
            self._key_path = path
        return self

    @property
    def key_path(self) -> Path | None:
        """The signing key file of the card's link (None: unsigned)."""
        return self._key_path


class InherentLatencies(_Model):
    """AirSTAR's own loop latencies besides the actuators' (harness.aircraft.sensor_path; values and
    sources in aircraft/gtm_t2/t2_params.json, loop_latencies). On by default."""

    sensor_path: bool = Field(
        default=True, description="INS 50 Hz hold + 40 ms on attitude, 16 Hz anti-aliasing "
                                  "on air data and inertial sensors, 15 ms sensor bus")
    uplink: bool = Field(default=True, description="5 ms uplink delay on the surface commands")


class MetricOptions(_Model):
    """Card-level thresholds of the recovery and saturation metrics."""

    recovery_band_deg_s: float = Field(default=2.0, gt=0.0, le=test_inputs.MAX_RATE_DEG_S)
    recovery_band_fraction: float = Field(default=0.1, ge=0.0, le=1.0)
    recovery_hold_s: float = Field(default=1.0, gt=0.0, le=test_inputs.MAX_TIME_S)
    saturation_tolerance_deg: float = Field(default=0.1, ge=0.0, le=90.0)
    settle_window_s: float = Field(default=2.0, gt=0.0, le=test_inputs.MAX_TIME_S)


class PassCriterion(_Model):
    """An expression on metrics that must hold, and the finding it encodes; or, with
    `xfail`, a finding known not to hold, and why (`harness.cards.criteria.outcome`)."""

    expr: str = Field(max_length=2000)
    why: str = Field(min_length=1, description="the source of the criterion (seed finding)")
    xfail: str | None = Field(
        default=None, min_length=1, max_length=2000,
        description="an expected failure: why the criterion does not hold (measured). Reported "
                    "XFAIL while it fails; if it holds it is XPASS, which fails the run "
                    "(strict, as pytest's xfail(strict=True))")

    @field_validator("expr")
    @classmethod
    def _parses(cls, value: str) -> str:
        try:
            Criterion.parse(value)
        except CriterionError as exc:
            raise ValueError(f"bad criterion {value!r}: {exc}") from None
        return value

    @field_validator("xfail")
    @classmethod
    def _one_line(cls, value: str | None) -> str | None:
        """The reason as one line (a folded YAML block's line breaks become spaces), printable:
        it is printed in tables, on the terminal and in JUnit."""
        if value is None:
            return None
        line = " ".join(value.split())
        if not line:
            raise ValueError("xfail needs the reason the criterion is expected to fail")
        if not line.isprintable():
            raise ValueError("xfail: the reason must be printable text (no control characters)")
        return line

    @property
    def criterion(self) -> Criterion:
        return Criterion.parse(self.expr)


class Card(_Model):
    """A flight test card (see the module docstring and test_cards/README.md)."""

    id: CardId
    title: str = Field(min_length=1)
    objective: str = Field(min_length=1)
    source: str = Field(default="", description="where the case comes from (seed section)")
    notes: str = Field(default="", description="why the values the source leaves open were chosen")
    condition: Condition
    controllers: list[ControllerSpec] = Field(min_length=1, max_length=16)
    duration_s: float = Field(gt=0.0, le=test_inputs.MAX_TIME_S)
    inputs: Inputs = Inputs()
    excitation: plant_excitation.Excitation | None = Field(
        default=None, description="OMS added to the surface commands after the law, at the "
                                  "plant input (harness.cards.excitation)")
    faults: list[fault_schedule.Fault] = Field(default_factory=list)
    environment: Environment
    link: LinkSettings = LinkSettings()
    latencies: InherentLatencies = InherentLatencies()
    limits: Limits = Limits()
    metrics: MetricOptions = MetricOptions()
    pass_criteria: list[PassCriterion] = Field(default_factory=list)
    dispersions: Dispersions | None = Field(
        default=None, description="Monte Carlo dispersions (harness.cards.dispersions)")

    _path: Path | None = PrivateAttr(default=None)
    _sha256: str = PrivateAttr(default="")
    # the bytes the digest covers, by path relative to the card's folder (the card file first,
    # then its trace files), so that a run's record can keep them (`harness.flight.record`)
    _sources: dict[str, bytes] = PrivateAttr(default_factory=dict)

    # ----- what the runner needs -------------------------------------------------------
    @property
    def controller_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.controllers)

    @property
    def path(self) -> Path | None:
        """File the card was loaded from."""
        return self._path

    @property
    def sha256(self) -> str:
        """SHA-256 of the card file and any trace files it reads (hex)."""
        return self._sha256

    @property
    def sources(self) -> dict[str, bytes]:
        """{path relative to the card's folder: bytes} of the card file and the trace files
        its digest covers, card file first; {} for a card not loaded from a file."""
        return self._sources

    def _same_file(self, out: Card) -> Card:
        out._path, out._sha256, out._sources = self._path, self._sha256, self._sources
        return out

    @property
    def seed(self) -> int:
        return self.environment.seed

    def with_laws(self, overrides: Mapping[str, str]) -> Card:
        """This card with the law of controller RUN replaced (its gains dropped: they belong
        to the old law) or, for a new RUN, a controller added, for each RUN -> law of
        `overrides` (`harness run --law RUN=LAW`). The card file and its hash stay the same;
        a law that cannot be loaded is a one-line HarnessError."""
        if not overrides:
            return self
        for law in overrides.values():
            law_names.load_factory(law)
        given = {c.name: c for c in self.controllers}
        specs = [ControllerSpec(name=c.name, law=overrides[c.name],
                                description=f"{overrides[c.name]} in place of {c.law} (--law)")
                 if c.name in overrides else c for c in self.controllers]
        specs += [ControllerSpec(name=n, law=law, description=f"{law} (--law)")
                  for n, law in overrides.items() if n not in given]
        return self._same_file(self.model_copy(update={"controllers": specs}))

    def with_key(self, key_file: Path | None) -> Card:
        """This card with its link signed with the key in `key_file` (`--key`; None: as
        the card says). The card file and its hash stay the same."""
        if key_file is None:
            return self
        link = self.link.model_copy()
        link._key_path = Path(key_file)
        return self._same_file(self.model_copy(update={"link": link}))
