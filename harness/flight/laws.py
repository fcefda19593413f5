"""Naming and hosting control laws: the one door for shipped laws and plug-ins.

A law name in a card or on the command line is either

* an entry point of the group ``airstar_harness.laws`` (its name as the package declares it):
  the shipped laws are registered there by this project's pyproject.toml, a user's package
  registers its own the same way; or
* ``module:factory`` (dotted module path on PYTHONPATH, a colon, an attribute name).

Names are checked first (`harness.core.inputfiles.check_law_name`: pattern and length).

Either way the target is a factory ``factory(design: Design, **params) -> ControlLaw``
(`controllers.law`). The object it returns is checked against the contract (``name``,
``reset()``, ``update()``), so importing an arbitrary callable (``os:getcwd``) is refused
with one line. Every frame's output is checked as well (`CheckedLaw`): an exception, a wrong
shape or a non-finite value raises `LawFault` naming the law, which the link turns into the
run's verdict ``law-fault`` (exit 1, the record kept).
"""

from __future__ import annotations

import functools
import importlib
import inspect
from collections.abc import Callable
from importlib import metadata

import numpy as np

from controllers.design import Design
from controllers.law import ALIASES, ControlLaw
from harness.core.errors import HarnessError, LawFault
from harness.core.inputfiles import check_law_name

ENTRY_POINT_GROUP = "airstar_harness.laws"


def installed_laws() -> dict[str, metadata.EntryPoint]:
    """The entry points of the group ``airstar_harness.laws``, by name."""
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


@functools.lru_cache(maxsize=256)
def load_factory(name: str) -> Callable[..., ControlLaw]:
    """The factory a law name points at (see the module docstring); one-line errors."""
    check_law_name(name)
    if ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            module = importlib.import_module(module_name)
        except Exception as exc:  # a user's module may raise anything while importing
            raise HarnessError(f"cannot import control law {name!r}: "
                               f"{type(exc).__name__}: {_one_line(exc)}") from None
        factory = getattr(module, attr, None)
        if factory is None:
            raise HarnessError(f"cannot load control law {name!r}: module {module_name!r} "
                               f"has no attribute {attr!r}")
    else:
        key = ALIASES.get(name, name)
        laws = installed_laws()
        if key not in laws:
            known = ", ".join(sorted(laws) + sorted(ALIASES)) or "none installed"
            raise HarnessError(f"unknown control law {name!r} (entry points of "
                               f"{ENTRY_POINT_GROUP}: {known})")
        try:
            factory = laws[key].load()
        except Exception as exc:
            raise HarnessError(f"cannot load control law {name!r} ({laws[key].value}): "
                               f"{type(exc).__name__}: {_one_line(exc)}") from None
    if not callable(factory) or inspect.isclass(factory) and not _is_law_class(factory):
        raise HarnessError(f"control law {name!r} is not a law factory "
                           f"(factory(design, **params) -> ControlLaw)")
    return factory


def _is_law_class(cls: type) -> bool:
    return callable(getattr(cls, "update", None)) and callable(getattr(cls, "reset", None))


def param_names(name: str) -> tuple[str, ...] | None:
    """The parameters law `name` accepts (its factory's `param_names`, else its signature),
    or None when it takes any (**params)."""
    factory = load_factory(name)
    declared = getattr(factory, "param_names", None)
    if declared is not None:
        return tuple(declared)
    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError):
        return None
    ps = list(sig.parameters.values())[1:]  # after the design
    if any(p.kind is p.VAR_KEYWORD for p in ps):
        return None
    return tuple(p.name for p in ps if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD))


def build_law(name: str, design: Design, params: dict | None = None) -> CheckedLaw:
    """Law `name` built on `design` with `params`, checked against the contract."""
    factory = load_factory(name)
    try:
        law = factory(design, **(params or {}))
    except ValueError as exc:  # controllers' input errors: bad gains for this design
        raise HarnessError(f"control law {name!r}: {_one_line(exc)}") from None
    except Exception as exc:
        raise HarnessError(f"control law {name!r} failed to build: "
                           f"{type(exc).__name__}: {_one_line(exc)}") from None
    missing = [a for a in ("update", "reset") if not callable(getattr(law, a, None))]
    if missing:
        raise HarnessError(f"control law {name!r}: its factory returned "
                           f"{type(law).__name__}, not a ControlLaw (no {', '.join(missing)}())")
    return CheckedLaw(name, law, design.channels)


class CheckedLaw:
    """A law with its contract checked every frame: `update` returns finite (M,) channels or
    raises `LawFault` naming the law, the frame time and what was wrong."""

    def __init__(self, name: str, law: ControlLaw, channels: tuple[str, ...]) -> None:
        self.name = name
        self.law = law
        self.channels = channels
        self._signals = getattr(law, "signals", None)

    def reset(self) -> None:
        try:
            self.law.reset()
        except Exception as exc:
            raise LawFault(f"control law {self.name!r} raised in reset(): "
                           f"{type(exc).__name__}: {_one_line(exc)}") from None

    def update(self, t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        try:
            out = self.law.update(t, y, cmd)
            u = np.asarray(out, dtype=float)
        except Exception as exc:  # the plug-in boundary: whatever it raises ends the run
            raise LawFault(f"control law {self.name!r} raised at t={t:.3f} s: "
                           f"{type(exc).__name__}: {_one_line(exc)}") from None
        if u.shape != (len(self.channels),):
            raise LawFault(f"control law {self.name!r} returned shape {u.shape} at "
                           f"t={t:.3f} s, expected ({len(self.channels)},) channel deflections")
        if not np.isfinite(u).all():
            bad = int(np.flatnonzero(~np.isfinite(u))[0])
            raise LawFault(f"control law {self.name!r} returned {u[bad]} in channel "
                           f"{self.channels[bad]} at t={t:.3f} s")
        return u

    def signals(self) -> dict[str, float]:
        """The law's `signals()` if it has them (else none)."""
        if self._signals is None:
            return {}
        try:
            return {str(k): float(v) for k, v in self._signals().items()}
        except Exception as exc:
            raise LawFault(f"control law {self.name!r} raised in signals(): "
                           f"{type(exc).__name__}: {_one_line(exc)}") from None


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text[:300] if text else "(no message)"
