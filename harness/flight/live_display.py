"""The test conductor's terminal: a few lines redrawn in place on stderr (plain ANSI, as the
progress bar's terminal) while a real-time run flies: the card's timeline and its next call,
each rate against its command, the distance to each knock-it-off limit, and the link's and
the stick's health, and on a card with an OMS the latest in-flight margin estimate
(`harness.flight.in_flight_margins`). Only on a terminal, only with `--realtime`; it reads the
run, never writes to it, so what is recorded does not depend on it.
"""

from __future__ import annotations

import math
import time
from typing import TextIO

import numpy as np

from harness.flight.announce import card_events
from harness.link import codec

REDRAW_S = 0.2  # wall seconds between redraws
_BAR = 30
_I = {name: i for i, name in enumerate(codec.MEASUREMENT_FIELDS)}


class _Frame:
    """A measurement vector with the attribute names `harness.cards.limits` reads."""

    def __init__(self, y: np.ndarray) -> None:
        for name, i in _I.items():
            setattr(self, name, float(y[i]))


def render(label: str, card, y: np.ndarray, command: np.ndarray, link: dict,
           stick_live: bool | None, width: int = 100, estimate: str | None = None
           ) -> list[str]:
    """The display's lines for measurement y (17,) and pilot command (3,) rad/s; `link`:
    the link's counters (`ControlLink.stats`); stick_live: None on an unpiloted run;
    estimate: the in-flight margins' line (None: no line)."""
    t = float(y[0])
    done = min(1.0, t / card.duration_s) if card.duration_s else 1.0
    ahead = [(t_e - t, name) for t_e, name, _ in card_events(card) if t_e > t]
    call = f"next: {ahead[0][1]} in {ahead[0][0]:.1f} s" if ahead else "no event ahead"
    bar = "#" * int(done * _BAR) + "-" * (_BAR - int(done * _BAR))
    lines = [f"{label}  t {t:6.2f}/{card.duration_s:g} s [{bar}]  {call}"]
    rates = "  ".join(f"{axis} {math.degrees(y[i + 1]):+7.2f} (cmd {math.degrees(c):+7.2f})"
                      for i, (axis, c) in enumerate(zip("pqr", command, strict=True)))
    lines.append(f"rates deg/s  {rates}")
    margins = card.limits.margins(_Frame(y)) if np.all(np.isfinite(y)) else []
    lines.append("to limits  " + "  ".join(f"{n} {m:.3g} {u}" for n, m, u in margins))
    aircraft = link.get("aircraft", {})
    stick = "" if stick_live is None else f"  stick {'live' if stick_live else 'NEUTRAL'}"
    lines.append(f"link  frames {aircraft.get('frames', 0)}  retransmissions "
                 f"{aircraft.get('retransmissions', 0)}  ignored {aircraft.get('ignored', 0)}"
                 f"{stick}")
    if estimate is not None:
        lines.append(estimate)
    return [line[:width] for line in lines]


class LiveDisplay:
    """``frame(y, command)`` each frame; redraws at most every `REDRAW_S` of wall time."""

    def __init__(self, label: str, card, stream: TextIO, link_stats=lambda: {},
                 stick=None) -> None:
        self.label = label
        self.card = card
        self.stream = stream
        self.link_stats = link_stats
        self.stick = stick
        self.estimate: str | None = None  # the in-flight margins' latest line
        self._drawn = 0
        self._last = -math.inf

    def frame(self, y: np.ndarray, command: np.ndarray) -> None:
        now = time.monotonic()
        if now - self._last < REDRAW_S:
            return
        self._last = now
        live = None if self.stick is None else self.stick.live
        lines = render(self.label, self.card, y, command, self.link_stats(), live,
                       estimate=self.estimate)
        up = f"\x1b[{self._drawn}F" if self._drawn else ""
        self.stream.write(up + "".join(f"\x1b[2K{line}\n" for line in lines))
        self.stream.flush()
        self._drawn = len(lines)
