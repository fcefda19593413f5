"""Hosting control laws: a named law built on a design, its contract checked every frame.

The name is resolved by `harness.cards.law_names` (entry point of ``airstar_harness.laws`` or
``module:factory``). The object the factory returns is checked against the contract
(``name``, ``reset()``, ``update()``), so importing an arbitrary callable (``os:getcwd``) is
refused with one line. Every frame's output is checked as well (`CheckedLaw`): an exception, a
wrong shape or a non-finite value raises `LawFault` naming the law, which the link turns into
the run's verdict ``law-fault`` (exit 1, the record kept).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from controllers.baseline import BaselineLaw
from controllers.design import Design
from controllers.law import ControlLaw
from harness.cards.law_names import load_factory
from harness.cards.law_names import one_line as _one_line
from harness.core.errors import HarnessError, LawFault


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
        # the sum in Python floats: cheaper than a numpy reduction and never a warning; inf and
        # NaN propagate into it (it may also overflow: then the exact check decides)
        if not math.isfinite(sum(u.tolist())) and not np.isfinite(u).all():
            raise self._nonfinite(u, int(np.flatnonzero(~np.isfinite(u))[0]), t)
        return u

    def _nonfinite(self, u: np.ndarray, bad: int, t: float) -> LawFault:
        return LawFault(f"control law {self.name!r} returned {u[bad]} in channel "
                        f"{self.channels[bad]} at t={t:.3f} s")

    def segments_step(self, design: Design) -> Callable[[float, np.ndarray, np.ndarray],
                                                        np.ndarray] | None:
        """``step(t, y, cmd)``: `update` and `design.segment_commands` of its channels, with
        the same checks, in one C call of the law's (`BaselineLaw.segments_frame`: the shipped
        laws, not their subclasses); None for a law that has none (then the two apart)."""
        if not isinstance(self.law, BaselineLaw):  # the shipped laws' (a user's: None)
            return None
        fast = self.law.segments_frame(design.mixing, design.segment_offset)
        if fast is None:
            return None
        frame, segments = fast
        channels = self.law.channels_out

        def step(t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
            ran = frame(y, cmd)
            if ran is True:
                return segments.copy()
            if ran is False:  # inputs its C frame does not take: the Python code
                return design.segment_commands(self.update(t, y, cmd))
            raise self._nonfinite(channels, ran, t)

        return step

    def signals(self) -> dict[str, float]:
        """The law's `signals()` if it has them (else none)."""
        if self._signals is None:
            return {}
        try:
            return {str(k): float(v) for k, v in self._signals().items()}
        except Exception as exc:
            raise LawFault(f"control law {self.name!r} raised in signals(): "
                           f"{type(exc).__name__}: {_one_line(exc)}") from None


def segment_step(law: CheckedLaw, design: Design) -> Callable[[float, np.ndarray, np.ndarray],
                                                              np.ndarray]:
    """``step(t, y, cmd) -> segments (16,) rad``: the law's frame and `design`'s mixing, as the
    ground flies it and a replay recomputes it (`CheckedLaw.segments_step` where the law has
    that one C call, else `update` then `segment_commands`)."""
    fast = law.segments_step(design)
    if fast is not None:
        return fast
    return lambda t, y, cmd: design.segment_commands(law.update(t, y, cmd))
