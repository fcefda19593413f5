"""The OMS's margins while the aircraft flies (`harness run --realtime` of a card with an
``excitation: {kind: oms}``): what a test conductor watches to knock it off when the margin
falls, as AirSTAR's and the UMN UAV Lab's real-time margin tools showed it.

Per frame, `controllers.identification.online.OnlineResponse` adds the frame's injected OMS
and plant input (the ``oms_<ch>`` and ``u_plant_<ch>`` of the time history, the same
numbers) to its recursive Fourier sums: a few tens of microseconds. At each OMS period's end
(past the first, dropped as offline) the window's response is formed there, and its margins
(`plant_input_margins`, `MARGIN_DRAWS` Monte-Carlo draws, seeded with the card's seed as
`harness identify`) are computed in one worker process, so that the pacing never waits for
them (they take seconds; a thread would hold the GIL the flight loop needs every frame). Each
estimate is handed to the flight loop at the first frame after it is ready, which sends it to
the ground stations (`NAMED_VALUES`, MAVLink NAMED_VALUE_FLOAT, ``time_boot_ms`` = the sim
time of the period end it is of) and shows it on the live display. At the run's end the
estimates still being computed are waited for (a completed run) or dropped. With a
knock-off threshold (`harness run --knock-off-margin-s`) each estimate is waited for at its
period's end instead, so that the run stops at the same frame on every flight.

An observer: it reads what the aircraft applied and writes nothing the flight reads, so the
time history is the same with and without it (tested). Which frame an estimate is sent at
depends on the worker's wall time (without a threshold), so the sending is not part of the
record's promise; the estimates are kept in the manifest's ``in_flight_margins``, beside the
pacing.
"""

from __future__ import annotations

import math
import os
import pickle
import subprocess
import sys
import threading
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

from controllers.identification.errors import IdentificationInputError
from controllers.identification.frequency_response import ResponseEstimate
from controllers.identification.loop_margins import IdentifiedMargins, plant_input_margins
from controllers.identification.online import OnlineResponse, Window
from harness.core import interrupt
from harness.flight.identification import MARGIN_DRAWS

if TYPE_CHECKING:
    from harness.flight.live_display import LiveDisplay
    from harness.link.telemetry import GroundStationTelemetry

# NAMED_VALUE_FLOAT names (MAVLink: <= 10 characters) -> what each carries (SI, deg, dB)
NAMED_VALUES = {
    "dm_s": "common delay margin of all channels, s (NaN: no crossing in the band)",
    "dm_sig_s": "its Monte-Carlo 1-sigma, s",
    "dm_floor_s": "its floor: the smallest delay of a crossing within 2 sigma, s",
    "disk_a": "balanced disk margin alpha of all channels",
    "disk_sig_a": "its Monte-Carlo 1-sigma",
    "disk_gm_db": "the disk margin's gain margin, dB (NaN: infinite)",
    "disk_pm_dg": "the disk margin's phase margin, deg",
    "est_per": "OMS periods the estimate analyses",
}


KNOCK_OFF = "knock-it-off:margin"  # the verdict of a run stopped by its in-flight margin


@dataclass(frozen=True)
class InFlightEstimate:
    """One window's margins: periods first..last of the OMS, ending at sim time `end_s`,
    handed to the flight loop at sim time `sent_s` (wall-time dependent: when the worker
    answered)."""

    window: Window
    end_s: float
    sent_s: float
    margins: IdentifiedMargins

    def values(self) -> dict[str, float]:
        """`NAMED_VALUES` -> value (NaN for a margin that is not there)."""
        m = self.margins
        return {"dm_s": _num(m.common_delay_margin_s),
                "dm_sig_s": _num(m.common_delay_margin_std_s),
                "dm_floor_s": _num(m.common_delay_margin_floor_s), "disk_a": m.disk_alpha,
                "disk_sig_a": m.disk_alpha_std, "disk_gm_db": _num(m.disk_gain_margin_db),
                "disk_pm_dg": m.disk_phase_margin_deg, "est_per": float(self.window.periods)}

    def line(self) -> str:
        """The live display's line."""
        m = self.margins
        dm = ("none in band" if m.common_delay_margin_s is None else
              f"{m.common_delay_margin_s:.3f} +- {_num(m.common_delay_margin_std_s):.3f} s"
              f" (at least {_num(m.common_delay_margin_floor_s):.3f})")
        return (f"OMS margins periods {self.window.first}-{self.window.last} (t {self.end_s:.1f}"
                f" s)  delay {dm}  disk alpha {m.disk_alpha:.3f} +- {m.disk_alpha_std:.3f}")

    def manifest(self) -> dict:
        return {"periods": [self.window.first, self.window.last], "end_s": self.end_s,
                "sent_s": self.sent_s,
                **{k: (None if math.isnan(v) else v) for k, v in self.values().items()}}


def _num(v: float | None) -> float:
    """A margin as a number (NaN: not there)."""
    return math.nan if v is None else float(v)


def _margins(response: ResponseEstimate, draws: int, seed: int) -> IdentifiedMargins | str:
    """The worker's job: the margins of one window (a string: why there are none)."""
    try:
        return plant_input_margins(response, draws=draws, seed=seed)
    except IdentificationInputError as exc:
        return str(exc)


def serve(jobs: BinaryIO, results: BinaryIO) -> None:
    """The worker: (index, response, draws, seed) pickles in, (index, margins) pickles out,
    until its input ends."""
    warnings.simplefilter("ignore")  # numpy's on an empty Monte-Carlo spread: not the user's
    while True:
        try:
            index, response, draws, seed = pickle.load(jobs)
        except EOFError:
            return
        pickle.dump((index, _margins(response, draws, seed)), results)
        results.flush()


class MarginWorker:
    """`python -m harness.flight.in_flight_margins`, fed by `submit`; a thread reads its
    answers into `done` (it waits on a pipe, so it leaves the GIL to the flight loop)."""

    def __init__(self) -> None:
        root = str(Path(__file__).resolve().parents[2])  # the code this process runs
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(
            p for p in (root, os.environ.get("PYTHONPATH")) if p)}
        self.proc = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, env=env)
        self.done: dict[int, IdentifiedMargins | str] = {}
        self._answered = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self._next = 0

    def _read(self) -> None:
        while True:
            try:
                index, got = pickle.load(self.proc.stdout)
            except (EOFError, OSError, pickle.UnpicklingError):
                return
            self.done[index] = got
            self._answered.set()

    def wait(self, index: int) -> None:
        """Until answer `index` is in (or the worker ended, or a stop was requested)."""
        while index not in self.done and self.proc.poll() is None and (
                interrupt.received() is None):
            self._answered.wait(0.05)
            self._answered.clear()

    def submit(self, response: ResponseEstimate, draws: int, seed: int) -> int:
        """Job `index` (returned): the margins of `response`; a worker that ended never
        answers it."""
        index, self._next = self._next, self._next + 1
        try:
            pickle.dump((index, response, draws, seed), self.proc.stdin)
            self.proc.stdin.flush()
        except OSError:  # the worker ended: the flight goes on without its estimates
            pass
        return index

    def close(self, wait: bool) -> None:
        """End the worker: after its last answer (`wait`), or now."""
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        if wait:
            self._reader.join()
            self.proc.wait()
        else:
            self.proc.kill()
            self.proc.wait()


class InFlightMargins:
    """`frame(k)` after frame k is flown -> the estimates that became ready; `finish(wait)` at
    the end. `aircraft`: the run's `harness.flight.card_aircraft.CardAircraft` (with an
    excitation); seed: the Monte-Carlo seed (the card's, as `harness identify`).

    knock_off_s: a common delay margin (s) below which the run is knocked off: the estimate's,
    or with `knock_off_floor` its floor (`loop_margins.delay_margin_floor`: the smallest delay
    of a crossing within 2 sigma, the conservative figure). Then each estimate is
    waited for at its period's end (the pacing stalls for the margin step), so that the run
    stops at the same frame on every flight of the card: `knocked_off` is the verdict from
    the frame after that period on."""

    def __init__(self, aircraft, seed: int, draws: int = MARGIN_DRAWS,
                 knock_off_s: float | None = None, knock_off_floor: bool = False) -> None:
        ex = aircraft.plan.excitation
        d = ex.design
        self.aircraft = aircraft
        self.signals, self.projection = ex.signals, ex.projection
        self.trim = aircraft.cond.trim.surfaces_rad
        self.start, self.end = ex.start_frame, ex.start_frame + d.windows * d.window_frames
        self.dt_s = d.dt_s
        # the windows `harness identify` reads: every period but the first, all of them
        self.online = OnlineResponse(d.dt_s, d.window_frames, d.harmonics,
                                     span=max(1, d.windows - 1), skip=1, names=ex.channels)
        self.draws, self.seed = draws, seed
        self.estimates: list[InFlightEstimate] = []
        self._pending: list[tuple[Window, float, int]] = []
        self._worker: MarginWorker | None = None  # started when the OMS starts
        self._now_s = 0.0  # sim time at the end of the last frame flown
        self.knock_off_s, self.knock_off_floor = knock_off_s, knock_off_floor
        self.knocked_off: str | None = None
        self.lost: str | None = None  # why the worker's estimates stopped (it ended)

    def waiting(self) -> str:
        """The live display's line before the first estimate."""
        ex = self.aircraft.plan.excitation.design
        on = self.online
        for p in range(on.skip + 1, ex.windows + 1):
            if not isinstance(on.layouts[min(p - on.skip, on.span)], str):
                t = (self.start + p * ex.window_frames) * self.dt_s
                return f"OMS margins: first estimate after period {p} (t {t:.1f} s)"
        return "OMS margins: none in flight (too few periods to estimate the noise)"

    def frame(self, k: int) -> list[InFlightEstimate]:
        """Frame k was flown: its samples into the sums; the estimates ready now."""
        if self.start <= k < self.end:
            if self._worker is None:
                self._worker = MarginWorker()
            u = (self.aircraft.injected[k] - self.trim) @ self.projection.T
            window = self.online.add(self.signals[k], u)
            if window is not None:
                index = self._worker.submit(self.online.response, self.draws, self.seed)
                self._pending.append((window, (k + 1) * self.dt_s, index))
                if self.knock_off_s is not None:
                    self._worker.wait(index)
        self._now_s = (k + 1) * self.dt_s
        out = self._collect(self._now_s)
        if self._pending and not self.lost and self._worker.proc.poll() is not None:
            self._worker_lost()
        return out

    def _worker_lost(self) -> None:
        """The worker ended with estimates unanswered: said on stderr; with a threshold, the
        run is knocked off (its margin can no longer be watched)."""
        window = self._pending[0][0]
        self.lost = (f"the in-flight margin estimator ended (exit {self._worker.proc.poll()}) "
                     f"before its estimate of OMS periods {window.first}-{window.last}")
        if self.knock_off_s is not None:
            self.knocked_off = (f"{KNOCK_OFF}: {self.lost}; the margin is no longer watched "
                                f"against {self.knock_off_s:g} s")
        else:
            print(f"harness: warning: {self.lost}; the run flies on without estimates",
                  file=sys.stderr)

    def finish(self, wait: bool) -> list[InFlightEstimate]:
        """The run ended: the estimates still computed (waited for when `wait`), then the
        worker stops."""
        if self._worker is None:
            return []
        self._worker.close(wait)
        out = self._collect(self._now_s) if wait else []
        self._pending = []
        return out

    @staticmethod
    def publish(estimates: list[InFlightEstimate], telemetry: GroundStationTelemetry | None,
                display: LiveDisplay | None) -> None:
        """`estimates` to the ground stations (NAMED_VALUE_FLOAT) and the live display."""
        for est in estimates:
            if telemetry is not None:
                telemetry.named_values(est.values(), est.end_s)
            if display is not None:
                display.estimate = est.line()

    def _check(self, est: InFlightEstimate) -> None:
        """The knock-off verdict when the estimate's common delay margin (or its floor) is
        below the threshold (no crossing in the band: not below)."""
        m, floor = est.margins, self.knock_off_floor
        dm = m.common_delay_margin_floor_s if floor else m.common_delay_margin_s
        if self.knock_off_s is None or self.knocked_off or dm is None or dm >= self.knock_off_s:
            return
        what = "floor" if floor else "estimate"
        self.knocked_off = (f"{KNOCK_OFF}: identified common delay margin {what} {dm:.3f} s < "
                            f"{self.knock_off_s:g} s (OMS periods {est.window.first}-"
                            f"{est.window.last}, t={est.end_s:.3f} s)")

    def _collect(self, now_s: float) -> list[InFlightEstimate]:
        """The estimates answered by sim time `now_s`, in period order."""
        out = []
        while self._pending and self._pending[0][2] in self._worker.done:
            window, end_s, index = self._pending.pop(0)
            got = self._worker.done.pop(index)
            if isinstance(got, IdentifiedMargins):
                out.append(InFlightEstimate(window, end_s, now_s, got))
                self._check(out[-1])
        self.estimates.extend(out)
        return out


if __name__ == "__main__":
    results, sys.stdout = sys.stdout.buffer, sys.stderr  # only the answers on the pipe
    serve(sys.stdin.buffer, results)
