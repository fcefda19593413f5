"""Flight test cards: the YAML format, its schema, and loading with precise problem reports.

A card says what to fly (flight condition, controllers, duration), what the pilot does
(programmed test inputs per axis, `harness.cards.inputs`), what the test conductor injects (fault
schedule, `harness.cards.faults`), the air and sensors (`harness.aircraft.disturbances`, seeded from the
card), when to knock it off (`harness.cards.limits`) and how to judge the runs (pass criteria,
`harness.cards.criteria`, on `harness.results.metrics`). Units are in the field names (``alt_ft``,
``amplitude_deg_s``); everything a `Card` method returns is SI / radians.

`load_card` reports every problem as one line ``file:line: field.path: message``; the
runner needs only the `Card` methods: `controllers`, `duration_s`, `pilot_command(t)`,
`fault_state(t)`, `knock_it_off(frame)`, `random_stream(name)`, `sensor_errors()`,
`turbulence(...)`, `evaluate_criteria(runs)`. Flying a card is then, per frame of `dt`::

    tp = trim(**card.condition.trim_kwargs())
    cm_a, alpha_ref = linearize.cm_alpha(tp), radians(tp.alpha_deg)
    fifo = ChannelDelay(dt); fifo.reset(tp.surfaces_rad)
    sensors, turb = card.sensor_errors(), card.turbulence(dt, V_trim, h_trim, span)
    for k in range(round(card.duration_s / dt)):
        t = k * dt
        faults = card.fault_state(t)      # apply_to(sim, cm_a, alpha_ref) when it changes
        meas = sensors.apply(frame.as_array())
        u = law(t, meas, card.pilot_command(t))          # over the link
        u = fifo.push(u, faults.latency_s) + faults.feedback_surfaces(...)  # method: feedback
        frame = sim.step(u, throttle)     # before: gust_properties(turb.step(), ...) to sim
        record the row (harness.results.metrics columns)
        if (koi := card.knock_it_off(frame)): verdict = koi.verdict; break
    metrics = run_metrics(history, card.fault_onsets_s, verdict, card.metric_settings)
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    Field,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from controllers.design import AIRSTAR, CHANNEL_SET_NAMES, FLIGHT, GAIN_SET_NAMES
from controllers.errors import ControllerInputError
from controllers.law import check_gains
from harness.aircraft import disturbances
from harness.aircraft.sim import FRAME_DT
from harness.cards import faults as fault_schedule
from harness.cards import inputs as test_inputs
from harness.cards import law_names, metric_names
from harness.cards.criteria import Criterion, CriterionError, CriterionResult
from harness.cards.dispersions import Dispersions
from harness.cards.limits import KnockItOff, Limits
from harness.cards.problems import (
    CardError,
    LineMap,
    Problem,
    data_path,
    format_path,
    model_json_schema,
    pydantic_message,
)
from harness.core import jsonio
from harness.core.errors import HarnessError
from harness.core.inputfiles import (
    FORMAT_CONFIG,
    LAW_NAME_MAX,
    LAW_NAME_PATTERN,
    MAX_CSV_BYTES,
    MAX_YAML_BYTES,
    Bounded,
    CardId,
    ControllerName,
    YamlLimitError,
    parse_yaml,
    read_capped,
)
from harness.core.signing_key import load_signing_key

CARD_SUFFIXES = (".yaml", ".yml")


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
    # the design's independent channels (controllers.design.CHANNEL_SETS): the AirSTAR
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


class SensorSettings(_Model):
    """Scales on NASA's T2 sensor noise and bias (1 = as estimated from flight data)."""

    noise_scale: float = Field(default=1.0, ge=0.0, le=10.0)
    bias_scale: float = Field(default=1.0, ge=0.0, le=10.0)


class TurbulenceSettings(_Model):
    """Dryden turbulence: a named intensity or W20 (kt), optional explicit sigma (ft/s).

    model ``dryden``: the harness's seeded Dryden gusts (`Card.turbulence`), linear gusts fed
    to the sim each frame; ``jsbsim``: JSBSim's own seeded milspec Dryden model, which also
    gives rotational gusts (`Card.jsbsim_turbulence_properties`, set once per run).
    """

    intensity: Literal["none", "light", "moderate", "severe"] = "none"
    w20_kt: float | None = Field(default=None, gt=0.0, le=100.0)
    sigma_ft_s: float | None = Field(default=None, gt=0.0, le=50.0)
    model: Literal["dryden", "jsbsim"] = "dryden"

    @model_validator(mode="after")
    def _jsbsim_fields(self) -> TurbulenceSettings:
        if self.model == "jsbsim" and self.sigma_ft_s is not None:
            raise ValueError("sigma_ft_s is not an input of JSBSim's model (use model: dryden)")
        return self

    @property
    def enabled(self) -> bool:
        return self.intensity != "none" or self.w20_kt is not None or self.sigma_ft_s is not None

    @property
    def w20(self) -> float:
        """Wind speed at 20 ft (kt): given, or the standard's value for the intensity."""
        if self.w20_kt is not None:
            return self.w20_kt
        return disturbances.W20_KT.get(self.intensity, disturbances.W20_KT["light"])

    @property
    def severity(self) -> int:
        """JSBSim's exceedance-curve index: the intensity's, else from W20 (kt)."""
        if self.intensity in disturbances.JSBSIM_SEVERITY:
            return disturbances.JSBSIM_SEVERITY[self.intensity]
        return 3 if self.w20 <= 15.0 else (4 if self.w20 <= 30.0 else 6)


class Environment(_Model):
    """Random disturbances; every stream is seeded from `seed`."""

    seed: int = Field(ge=0, lt=2**63)
    sensors: SensorSettings = SensorSettings()
    turbulence: TurbulenceSettings = TurbulenceSettings()


class LinkSettings(_Model):
    """How the control link runs the card (harness.flight.closed_loop.LinkOptions)."""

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

    _key_path: Path | None = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _read_key(self, info: ValidationInfo) -> LinkSettings:
        if self.key_file is not None:
            path = Path((info.context or {}).get("base_dir", ".")) / self.key_file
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
        out = self.model_copy(update={"controllers": specs})
        out._path, out._sha256 = self._path, self._sha256
        return out

    def with_key(self, key_file: Path | None) -> Card:
        """This card with its link signed with the key in `key_file` (`--key`; None: as
        the card says). The card file and its hash stay the same."""
        if key_file is None:
            return self
        link = self.link.model_copy()
        link._key_path = Path(key_file)
        out = self.model_copy(update={"link": link})
        out._path, out._sha256 = self._path, self._sha256
        return out

    def pilot_command(self, t: float | np.ndarray) -> np.ndarray:
        """Pilot rate command [p, q, r] (rad/s) at sim time t (s): (3,) or t.shape + (3,)."""
        return test_inputs.rate_command(
            {"p": self.inputs.p, "q": self.inputs.q, "r": self.inputs.r}, t)

    def fault_state(self, t: float) -> fault_schedule.FaultState:
        """Faults in force at sim time t (s)."""
        return fault_schedule.fault_state(self.faults, t)

    @property
    def fault_onsets_s(self) -> tuple[float, ...]:
        """Distinct fault start times (s): the metric window boundaries."""
        return fault_schedule.onset_times(self.faults)

    @property
    def fault_change_times_s(self) -> tuple[float, ...]:
        """Sim times (s) at which the fault state changes (apply it to the sim then)."""
        return fault_schedule.change_times(self.faults)

    def knock_it_off(self, frame) -> KnockItOff | None:
        """The knock-it-off limit `frame` (SensorFrame-like, SI) exceeds, or None."""
        return self.limits.check(frame)

    def random_stream(self, name: str) -> np.random.Generator:
        """The card's seeded random stream `name` (e.g. 'sensor_noise', 'turbulence')."""
        return disturbances.random_stream(self.environment.seed, name)

    def sensor_errors(self) -> disturbances.SensorErrors:
        """T2 sensor noise and bias on the 'sensor_noise' stream."""
        s = self.environment.sensors
        return disturbances.SensorErrors(self.random_stream("sensor_noise"),
                                         s.noise_scale, s.bias_scale)

    def turbulence(self, dt: float, airspeed_m_s: float, h_m: float,
                   span_m: float) -> disturbances.DrydenTurbulence | None:
        """Harness Dryden gusts ('turbulence' stream) at the trim condition; None if calm or
        if the card uses JSBSim's model."""
        tb = self.environment.turbulence
        if not tb.enabled or tb.model != "dryden":
            return None
        sigma = tb.sigma_ft_s * disturbances.FT if tb.sigma_ft_s is not None else None
        return disturbances.DrydenTurbulence(self.random_stream("turbulence"), dt,
                                             airspeed_m_s, h_m, span_m, tb.w20, sigma)

    def jsbsim_turbulence_properties(self) -> dict[str, float]:
        """JSBSim properties for its seeded turbulence (model: jsbsim), else {}.

        Set once after the sim is initialised; the seed comes from the 'turbulence' stream.
        """
        tb = self.environment.turbulence
        if not tb.enabled or tb.model != "jsbsim":
            return {}
        return disturbances.jsbsim_turbulence_properties(self.random_stream("turbulence"),
                                                         tb.w20, tb.severity)

    @property
    def metric_settings(self) -> metric_names.MetricSettings:
        return metric_names.MetricSettings(**self.metrics.model_dump())

    def evaluate_criteria(self, runs: Mapping[str, Mapping]) -> list[CriterionResult]:
        """Evaluate every pass criterion on {controller name: metrics dict}."""
        return [pc.criterion.evaluate(runs) for pc in self.pass_criteria]


# ----- problems and loading -----------------------------------------------------------

def _semantic_problems(card: Card) -> list[tuple[tuple, str]]:
    """Cross-field checks pydantic cannot express field by field: (path, message)."""
    out: list[tuple[tuple, str]] = []
    # harness.aircraft.trim trims the clean configuration only (flaps 0, gear up).
    if card.condition.flaps_deg != 0.0:
        out.append((("condition", "flaps_deg"), "only flaps_deg: 0 can be trimmed (harness.aircraft.trim)"))
    if card.condition.gear != "up":
        out.append((("condition", "gear"), "only gear: up can be trimmed (harness.aircraft.trim)"))
    names = [c.name for c in card.controllers]
    for i, name in enumerate(names):
        if name in names[:i]:
            out.append((("controllers", i, "name"), f"controller name {name!r} used twice"))
    for axis in test_inputs.AXES:
        for i, pti in enumerate(getattr(card.inputs, axis)):
            if pti.start_s >= card.duration_s:
                out.append((("inputs", axis, i, "start_s"),
                            f"input starts at {pti.start_s:g} s, at or after the end of the "
                            f"card (duration_s = {card.duration_s:g} s)"))
            elif pti.end_s > card.duration_s + 1e-9:
                out.append((("inputs", axis, i),
                            f"input ends at {pti.end_s:g} s, after the end of the card "
                            f"(duration_s = {card.duration_s:g} s)"))
    for i, fault in enumerate(card.faults):
        if fault.start_s >= card.duration_s:
            out.append((("faults", i, "start_s"),
                        f"fault at {fault.start_s:g} s is at or after the end of the card "
                        f"(duration_s = {card.duration_s:g} s)"))
    n_onsets = len(card.fault_onsets_s)
    for i, pc in enumerate(card.pass_criteria):
        for ref in pc.criterion.references:
            if ref[0] not in names:
                out.append((("pass_criteria", i, "expr"),
                            f"unknown controller {ref[0]!r} (card flies {', '.join(names)})"))
            elif not metric_names.is_known_metric(ref[1:], n_onsets):
                out.append((("pass_criteria", i, "expr"),
                            f"unknown metric {'.'.join(ref[1:])!r} for this card"))
    return out


def parse_card(text: str, file: str = "<card>", base_dir: Path | None = None) -> Card:
    """Parse and validate card text; CardError lists every problem (file:line: path: msg)."""
    try:
        node, data = parse_yaml(text)
    except YamlLimitError as exc:
        raise CardError([Problem(file, exc.line, "", f"refused: {exc}")]) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise CardError([Problem(file, mark.line + 1 if mark else None, "",
                                 f"not valid YAML: {what}")]) from None
    except ValueError as exc:  # e.g. binary junk PyYAML rejects while reading
        raise CardError([Problem(file, None, "", f"not valid YAML: {exc}")]) from None
    if not isinstance(data, dict):
        got = "an empty file" if data is None else f"a {type(data).__name__}"
        raise CardError([Problem(file, 1, "", f"a card must be a YAML mapping, got {got}")])
    lines = LineMap(node)
    problems = [Problem(file, ln, format_path(p), "key given twice")
                for p, ln in lines.duplicates]
    try:
        card = Card.model_validate(data, context={"base_dir": base_dir or Path(".")})
    except ValidationError as exc:
        found: list[tuple[tuple, dict]] = []
        for err in exc.errors():
            names_field = err["type"] in ("missing", "extra_forbidden")
            found.append((data_path(data, tuple(err["loc"]), names_field), err))
        # One line per field: a union reports each of its branches; keep the deepest.
        kept: list[tuple[tuple, dict]] = []
        for path, err in found:
            if any(p[:len(path)] == path for p, _ in found if len(p) > len(path)):
                continue
            if any(p == path for p, _ in kept):
                continue
            kept.append((path, err))
        problems += [Problem(file, lines.line(p), format_path(p), pydantic_message(e)) for p, e in kept]
        raise CardError(problems) from None
    problems += [Problem(file, lines.line(p), format_path(p), m)
                 for p, m in _semantic_problems(card)]
    if problems:
        raise CardError(problems)
    card._sha256 = hashlib.sha256(text.encode()).hexdigest()
    return card


def load_card(path: str | Path) -> Card:
    """Load and validate a card file; CardError (a HarnessError) lists every problem."""
    path = Path(path)
    try:
        raw = read_capped(path, "card", MAX_YAML_BYTES)
    except HarnessError as exc:
        raise CardError([Problem(str(path), None, "", str(exc))]) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise CardError([Problem(str(path), None, "", "not valid YAML: not UTF-8 text")]) from None
    card = parse_card(text, str(path), path.parent)
    digest = hashlib.sha256(raw)
    for axis in test_inputs.AXES:
        for pti in getattr(card.inputs, axis):
            if isinstance(pti, test_inputs.Trace):
                trace = path.parent / pti.file
                digest.update(read_capped(trace, "trace file", MAX_CSV_BYTES))
    card._path = path
    card._sha256 = digest.hexdigest()
    return card


def card_files(paths: Iterable[str | Path]) -> list[Path]:
    """Expand directories into their card files (sorted); files are kept as given."""
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(f for f in p.rglob("*") if f.suffix in CARD_SUFFIXES)
            if not found:
                raise HarnessError(f"no card files (*.yaml) in {p}")
            out += found
        else:
            out.append(p)
    return out


def load_cards(paths: Iterable[str | Path]) -> list[Card]:
    """Load every card under `paths`; CardError lists the problems of all of them."""
    cards, problems = [], []
    for f in card_files(paths):
        try:
            cards.append(load_card(f))
        except CardError as exc:
            problems += exc.problems
    first_file: dict[str, Path] = {}
    for card in cards:
        if card.id in first_file:
            problems.append(Problem(str(card.path), None, "id",
                                    f"card id {card.id!r} also used by {first_file[card.id]}"))
        first_file.setdefault(card.id, card.path)
    if problems:
        raise CardError(problems)
    return cards


def card_json_schema() -> dict:
    """JSON Schema of the card format."""
    return model_json_schema(Card, "Flight test card (airstar-harness)")


def card_json_schema_text() -> str:
    return jsonio.dumps(card_json_schema(), indent=2, sort_keys=True) + "\n"
