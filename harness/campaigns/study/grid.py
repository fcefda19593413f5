"""A study's grid: the `--vary CONTROLLER.PARAM=V1,V2,...` options (`parse_vary`), every
point of the grid within the caps (`grid`), the check that every varied controller and
parameter exists on every card (`check_names`), and the cards of a grid point with the varied
gains set and validated (`point_card`). Hostile values are refused with one-line
HarnessErrors before anything flies.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from pydantic import ValidationError

from harness.core.errors import HarnessError, printable
from harness.core.inputfiles import MAX_MAGNITUDE

LEARNING_RATE_SCALE = "learning_rate_scale"
# The learning rates `learning_rate_scale` multiplies (fields of controllers.design.DFMRACParams).
LEARNING_RATES = ("gamma_kappa2", "kappa12", "kappa22")
# The grid's caps: a study of more points or flights is refused before anything flies.
MAX_VARY = 8
MAX_VALUES = 100
MAX_POINTS = 100
MAX_FLIGHTS = 2000  # cards x points x controllers (before the unvaried ones are shared)
MAX_VARY_CHARS = 4096


@dataclass(frozen=True)
class Vary:
    """One `--vary CONTROLLER.PARAM=V1,V2,...`: the values of one law parameter."""

    controller: str
    param: str
    values: tuple[float, ...]

    @property
    def name(self) -> str:
        return f"{self.controller}.{self.param}"


def parse_vary(text: str) -> Vary:
    """`CONTROLLER.PARAM=V1,V2,...` -> Vary; each value a finite number within
    +-MAX_MAGNITUDE (a learning-rate scale > 0), no repeats (one-line HarnessError)."""
    shown = printable(text[:80])
    if len(text) > MAX_VARY_CHARS:
        raise HarnessError(f"--vary {shown}...: longer than {MAX_VARY_CHARS} characters")
    name, sep, values_text = text.partition("=")
    controller, dot, param = name.partition(".")
    if not sep or not dot or not controller or not param:
        raise HarnessError(f"bad --vary {shown!r}: expected CONTROLLER.PARAM=V1,V2,... "
                           f"(e.g. adaptive.learning_rate_scale=1,2,4)")
    items = [v.strip() for v in values_text.split(",")]
    if not values_text.strip() or any(not v for v in items):
        raise HarnessError(f"--vary {printable(name)}: an empty value list or value")
    if len(items) > MAX_VALUES:
        raise HarnessError(f"--vary {printable(name)}: {len(items)} values, at most "
                           f"{MAX_VALUES}")
    values = []
    for item in items:
        try:
            v = float(item)
        except ValueError:
            raise HarnessError(f"--vary {printable(name)}: {printable(item[:40])!r} is not a "
                               f"number") from None
        if not math.isfinite(v) or abs(v) > MAX_MAGNITUDE:
            raise HarnessError(f"--vary {printable(name)}: {printable(item[:40])} is not a "
                               f"finite number within +-{MAX_MAGNITUDE:g}")
        if param == LEARNING_RATE_SCALE and not v > 0:
            raise HarnessError(f"--vary {printable(name)}: a learning-rate scale must be > 0, "
                               f"got {item}")
        values.append(v)
    if len(set(values)) != len(values):
        raise HarnessError(f"--vary {printable(name)}: a value is given twice")
    return Vary(controller, param, tuple(values))


def grid(varies: Sequence[Vary], n_cards: int, n_controllers: int) -> list[dict[str, float]]:
    """Every point of the grid ({NAME: value}, the first vary slowest), within the caps."""
    if not varies:
        raise HarnessError("say what to vary: --vary CONTROLLER.PARAM=V1,V2,...")
    if len(varies) > MAX_VARY:
        raise HarnessError(f"{len(varies)} --vary options, at most {MAX_VARY}")
    names = [v.name for v in varies]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise HarnessError(f"--vary {', '.join(twice)} is given twice")
    for v in varies:
        clash = [w.name for w in varies if w.controller == v.controller
                 and v.param == LEARNING_RATE_SCALE and w.param in LEARNING_RATES]
        if clash:
            raise HarnessError(f"--vary {v.name} scales {', '.join(clash)}: vary one or "
                               f"the other")
    n_points = math.prod(len(v.values) for v in varies)
    if n_points > MAX_POINTS:
        raise HarnessError(f"the grid has {n_points} points, at most {MAX_POINTS}")
    if n_points * n_cards * n_controllers > MAX_FLIGHTS:
        raise HarnessError(f"the study has {n_points} points x {n_cards} cards x "
                           f"{n_controllers} controllers = {n_points * n_cards * n_controllers} "
                           f"flights, at most {MAX_FLIGHTS}")
    return [dict(zip(names, combo, strict=True))
            for combo in itertools.product(*(v.values for v in varies))]


def check_names(cards: Sequence, varies: Sequence[Vary], reference: str) -> None:
    """Every varied controller and the reference on every card, every parameter its law's."""
    from harness.cards.law_names import param_names

    for card in cards:
        names = card.controller_names
        for who, what in [(v.controller, f"--vary {v.name}") for v in varies] + \
                [(reference, "--reference")]:
            if who not in names:
                raise HarnessError(f"{what}: card {card.id} has no controller {who!r} "
                                   f"(it flies {', '.join(names)})")
        for v in varies:
            spec = next(c for c in card.controllers if c.name == v.controller)
            allowed = param_names(spec.law)
            if v.param == LEARNING_RATE_SCALE:
                if allowed is None or not set(LEARNING_RATES) <= set(allowed):
                    raise HarnessError(f"--vary {v.name}: law {spec.law!r} of {card.id} has "
                                       f"no learning rates {', '.join(LEARNING_RATES)} to "
                                       f"scale")
            elif allowed is not None and v.param not in allowed:
                raise HarnessError(f"--vary {v.name}: law {spec.law!r} has no parameter "
                                   f"{v.param!r} (its gains: {', '.join(allowed) or 'none'})")


def learning_rates(cond, spec) -> dict[str, float | list[float]]:
    """The learning rates `spec` flies at `cond`: its gains' Gamma_kappa2, kappa_12, kappa_22,
    else those of its gain set (`harness.flight.condition.controller_design`)."""
    from controllers.design import Design
    from harness.flight.condition import controller_design

    design = Design.from_dict(controller_design(cond, spec))
    gains = spec.gains
    gamma = gains.get("gamma_kappa2") or design.gamma_kappa2().tolist()
    return {"gamma_kappa2": [float(g) for g in (gamma if isinstance(gamma, list) else
                                                [gamma] * len(design.channels))],
            "kappa12": float(gains.get("kappa12", design.dfmrac.kappa12)),
            "kappa22": float(gains.get("kappa22", design.dfmrac.kappa22))}


def point_card(card, cond, point: Mapping[str, float]):
    """`card` with each varied controller's gains set for grid `point` (same file, hash)."""
    from harness.cards.card import ControllerSpec

    specs = []
    for spec in card.controllers:
        gains = dict(spec.gains)
        for name, value in point.items():
            controller, _, param = name.partition(".")
            if controller != spec.name:
                continue
            if param == LEARNING_RATE_SCALE:
                for k, v in learning_rates(cond, spec).items():
                    gains[k] = [value * g for g in v] if isinstance(v, list) else value * v
            else:
                gains[param] = value
        if gains != spec.gains:
            try:
                spec = ControllerSpec.model_validate({**spec.model_dump(), "gains": gains})
            except ValidationError as exc:
                err = exc.errors()[0]
                where = ".".join(str(x) for x in err["loc"])
                raise HarnessError(f"--vary at {_point_text(point)}: {card.id} controller "
                                   f"{spec.name}{': ' + where if where else ''}: "
                                   f"{err['msg'].removeprefix('Value error, ')}") from None
        specs.append(spec)
    out = card.model_copy(update={"controllers": specs})
    out._path, out._sha256 = card._path, card._sha256
    return out


def _point_text(point: Mapping[str, float]) -> str:
    return ", ".join(f"{k}={v:g}" for k, v in point.items())
