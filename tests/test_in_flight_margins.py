"""The OMS's margins while the aircraft flies (issue 35, real-time part): the recursive
Fourier sums against a direct DFT, each window's estimate against the offline estimator, and a
`harness run --realtime` watched by a pymavlink ground station whose NAMED_VALUE_FLOAT are
the offline `harness identify` of the same periods, with the history of a run without it."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import control
import numpy as np
import pandas as pd
import pytest
from pymavlink import mavutil

from controllers.identification.frequency_response import estimate_response, fourier_at
from controllers.identification.loop_margins import plant_input_margins
from controllers.identification.oms import design_oms
from controllers.identification.online import OnlineResponse, RecursiveFourier
from harness.flight import record
from harness.flight.identification import MARGIN_DRAWS, RunExcitation, identify_run
from harness.flight.in_flight_margins import NAMED_VALUES
from harness.flight.live_display import render
from tests.test_identification_flight import IDENTIFY_CARD

# four 4 s windows from 1 s (the lowest line 0.5 Hz, below the loops' crossovers): estimates
# after periods 3 (periods 2-3, at 13 s) and 4 (2-4, at 17 s: what identify reads); one period
# alone has no unexcited lines near the excited ones to estimate the noise from
CARD = IDENTIFY_CARD.replace("id: oms-identify", "id: oms-live").replace(
    "windows: 3", "windows: 4").replace("duration_s: 13", "duration_s: 17")


def test_recursive_sums_equal_a_direct_dft() -> None:
    rng = np.random.default_rng(35)
    n, dt, denominator = 2000, 0.005, 6                     # a 10 s period at 200 Hz
    cycles = np.array([1, 5, 12, 37, 100, 899, 5999])      # f = c / (D T), not only harmonics
    x = rng.standard_normal((2 * n, 4))
    fourier = RecursiveFourier(cycles, denominator, n, dt, 4)
    closed = [s for s in (fourier.add(row) for row in x) if s is not None]
    assert len(closed) == 2
    i = np.arange(n)
    for p, sums in enumerate(closed):
        direct = dt * np.exp(-2j * np.pi * np.outer(cycles, i) / (denominator * n)) @ x[
            p * n:(p + 1) * n]
        assert np.max(np.abs(sums - direct)) <= 1e-12 * np.max(np.abs(direct))
    # a window of periods: the record's own DFT lines, as the offline estimator takes them
    on = OnlineResponse(dt, n, ((2, 5), (3, 7)), span=3, skip=0)
    y = rng.standard_normal((3 * n, 2))
    for k in range(3 * n):
        on.add(x[k % n, :2], y[k])
    bins = np.array([3, 4, 6, 15, 21, 22])
    offline = fourier_at(y, dt, bins, 3 * n)
    assert np.max(np.abs(on.transform(3, bins)[:, 2:] - offline)) <= 1e-12 * np.max(
        np.abs(offline))


def _loop_record(windows: int, seed: int) -> tuple:
    """A known 2-channel plant-input loop (python-control, not the T2) flown with an OMS:
    u = S r + noise, S = (1 + L)^-1 per channel; (design, r, u)."""
    dt = 0.01
    design = design_oms(4.0, dt, [1.0, 1.0], band_hz=(0.5, 4.0), windows=windows)
    r = design.signals[:-1]
    s = [control.feedback(1, control.tf([8.0], [1.0, 4.0, 0.0]) * gain) for gain in (1.0, 1.5)]
    t = np.arange(len(r)) * dt
    u = np.column_stack([control.forced_response(control.c2d(si, dt), t, r[:, j]).outputs
                         for j, si in enumerate(s)])
    u += 0.01 * np.random.default_rng(seed).standard_normal(u.shape)
    return design, r, u


@pytest.mark.parametrize("span", [2, 4])
def test_each_window_equals_the_offline_estimate(span: int) -> None:
    """span 4: the growing window of every period but the first; span 2: sliding."""
    design, r, u = _loop_record(5, seed=1)
    n = design.window_frames
    on = OnlineResponse(design.dt_s, n, design.harmonics, span=span, skip=1)
    windows = []
    for k in range(len(r)):
        w = on.add(r[k], u[k])
        if w is not None:
            windows.append((w, on.response))
    assert [(w.first, w.last) for w, _ in windows] == (
        [(2, 3), (3, 4), (4, 5)] if span == 2 else [(2, 3), (2, 4), (2, 5)])
    for w, online in windows:
        rows = slice((w.first - 1) * n, w.last * n)
        offline = estimate_response(r[rows], u[rows], design.dt_s, n, design.harmonics)
        for field in ("response", "std", "coherence"):
            a, b = getattr(online, field), getattr(offline, field)
            assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b)), field
        m_on, m_off = (plant_input_margins(e, draws=10) for e in (online, offline))
        for field in ("common_delay_margin_s", "common_delay_margin_std_s", "disk_alpha",
                      "disk_alpha_std"):
            assert getattr(m_on, field) == pytest.approx(getattr(m_off, field), rel=1e-9)


def test_the_ground_station_guide_lists_every_named_value() -> None:
    """docs/guide/ground-stations.md's table of the estimate's NAMED_VALUE_FLOAT: each name
    with its description, as sent, and their number in words."""
    import re

    from harness.core.paths import REPO_ROOT

    text = (REPO_ROOT / "docs" / "guide" / "ground-stations.md").read_text()
    rows = dict(re.findall(r"^\| `(\w+)` \| (.+?) \|$", text, flags=re.M))
    assert {k: rows.get(k) for k in NAMED_VALUES} == NAMED_VALUES
    words = ("zero one two three four five six seven eight nine ten eleven twelve").split()
    assert f"NAMED_VALUE_FLOAT, {words[len(NAMED_VALUES)]} messages" in " ".join(text.split())


def test_the_display_shows_the_estimate_line() -> None:
    from harness.cards.loading import parse_card
    from harness.link import codec

    card = parse_card(CARD, "oms.yaml")
    y = np.zeros(codec.N_MEASUREMENTS)
    y[0], y[codec.MEASUREMENT_FIELDS.index("V")] = 13.5, 50.0
    line = "OMS margins periods 2-3 (t 13.0 s)  delay 0.201 +- 0.127 s"
    lines = render("oms/baseline", card, y, np.zeros(3), {}, None, estimate=line)
    assert lines[-1] == line and len(lines) == 5
    assert len(render("oms/baseline", card, y, np.zeros(3), {}, None)) == 4


def _harness(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "harness.cli", "run", *args,
                             "--transport", "in_process", "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


@pytest.fixture(scope="module")
def watched(tmp_path_factory) -> dict:
    """The card flown `--realtime --rate 10` to a pymavlink udpin ground station."""
    base = tmp_path_factory.mktemp("live")
    card = base / "oms-live.yaml"
    card.write_text(CARD)
    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255)
    port = gcs.port.getsockname()[1]
    live = _harness(str(card), "--results", str(base / "live"), "--realtime", "--rate", "10",
                    "--telemetry", f"udp:127.0.0.1:{port}")
    received: list = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        msg = gcs.recv_match(type="NAMED_VALUE_FLOAT", blocking=True, timeout=0.2)
        if msg is not None:
            received.append((msg.time_boot_ms, msg.name, msg.value))
        elif live.poll() is not None:
            break
    gcs.close()
    out, err = live.communicate(timeout=120)
    assert live.returncode == 0, err
    return {"received": received, "live": record.run_dir(base / "live", "oms-live",
                                                          "baseline")}


@pytest.fixture(scope="module")
def batch() -> dict:
    """The card flown in batch in this process, without the estimator or telemetry: its
    flown columns and the flight's wall time."""
    from harness.cards.loading import parse_card
    from harness.flight.condition import controller_design, prepare_condition
    from harness.flight.runner import fly_once, history_table

    card = parse_card(CARD, "oms-live.yaml")
    cond = prepare_condition(card)
    spec = card.controllers[0]
    design = controller_design(cond, spec)
    t0 = time.perf_counter()
    aircraft, flight = fly_once(card, cond, spec, design, "in_process")
    flight_s = time.perf_counter() - t0
    return {"card": card, "aircraft": aircraft, "flight": flight, "flight_s": flight_s,
            "history": history_table(aircraft, flight, None)}


def _same_prefix(history: pd.DataFrame, batch: pd.DataFrame) -> bool:
    """Every flown column of `batch` equal, bit for bit, over the frames `history` has."""
    rows = len(history)
    return rows <= len(batch) and all(
        np.array_equal(history[c].to_numpy(), batch[c].to_numpy()[:rows], equal_nan=True)
        for c in batch.columns)


def _offline(folder: Path, first: int, last: int) -> dict[str, float]:
    """The offline estimator on periods first..last of a run's record."""
    manifest, history = record.read_run(folder)
    ex = RunExcitation.from_manifest(folder, manifest)
    rows = slice(ex.start_frame + (first - 1) * ex.window_frames,
                 ex.start_frame + last * ex.window_frames)
    r, u = (history[[f"{kind}_{c}" for c in ex.channels]].to_numpy()[rows]
            for kind in ("oms", "u_plant"))
    m = plant_input_margins(estimate_response(r, u, ex.dt_s, ex.window_frames, ex.harmonics),
                            draws=MARGIN_DRAWS, seed=manifest["seed"])
    return {"dm_s": m.common_delay_margin_s, "dm_sig_s": m.common_delay_margin_std_s,
            "disk_a": m.disk_alpha, "disk_sig_a": m.disk_alpha_std}


def test_ground_station_receives_the_offline_estimates(watched) -> None:
    by_time: dict[int, dict[str, float]] = {}
    for t_ms, name, value in watched["received"]:
        by_time.setdefault(t_ms, {})[name] = value
    assert sorted(by_time) == [13000, 17000]  # the ends of periods 3 and 4 (sim time, ms)
    assert all(set(values) == set(NAMED_VALUES) for values in by_time.values())
    assert [by_time[t]["est_per"] for t in sorted(by_time)] == [2.0, 3.0]
    final = identify_run(watched["live"]).margins  # what `harness identify` prints: 2-4
    for name, value in (("dm_s", final.common_delay_margin_s),
                        ("dm_sig_s", final.common_delay_margin_std_s),
                        ("dm_floor_s", final.common_delay_margin_floor_s),
                        ("disk_a", final.disk_alpha), ("disk_sig_a", final.disk_alpha_std),
                        ("disk_gm_db", final.disk_gain_margin_db),
                        ("disk_pm_dg", final.disk_phase_margin_deg)):
        assert by_time[17000][name] == pytest.approx(value, rel=1e-6), name
    for name, value in _offline(watched["live"], 2, 3).items():
        assert by_time[13000][name] == pytest.approx(value, rel=1e-6), name
    # the manifest keeps what was sent, in double precision
    manifest = json.loads((watched["live"] / record.MANIFEST_FILE).read_text())
    sent = manifest["in_flight_margins"]
    assert [e["periods"] for e in sent] == [[2, 3], [2, 4]]
    assert sent[-1]["dm_s"] == pytest.approx(final.common_delay_margin_s, rel=1e-9)
    assert sent[-1]["dm_sig_s"] == pytest.approx(final.common_delay_margin_std_s, rel=1e-9)


def test_the_estimate_leaves_the_history_unchanged(watched, batch) -> None:
    manifest, history = record.read_run(watched["live"])
    assert len(history) == len(batch["history"]) and _same_prefix(history, batch["history"])
    print(f"\nin-flight estimate at R=10: pacing {manifest['pacing']}")


def test_the_estimator_reads_the_recorded_columns_and_costs_little(watched, batch) -> None:
    """Given the batch flight's frames, the estimator's last window is the offline response of
    the real-time run's recorded ``oms_<ch>``/``u_plant_<ch>`` over periods 2-4; prints its
    per-frame cost against the flight's."""
    from harness.flight.in_flight_margins import InFlightMargins

    flight = batch["flight"]
    estimator = InFlightMargins(batch["aircraft"], batch["card"].seed)
    t0 = time.perf_counter()
    for k in range(len(flight.t)):
        estimator.frame(k)
    frames_s = time.perf_counter() - t0
    estimator.finish(wait=False)
    assert estimator.online.period == 4
    manifest, history = record.read_run(watched["live"])
    ex = RunExcitation.from_manifest(watched["live"], manifest)
    n0, n1 = ex.analysed
    r, u = (history[[f"{kind}_{c}" for c in ex.channels]].to_numpy()[n0:n1]
            for kind in ("oms", "u_plant"))
    offline = estimate_response(r, u, ex.dt_s, ex.window_frames, ex.harmonics)
    online = estimator.online.response
    assert np.max(np.abs(online.response - offline.response)) <= 1e-12 * np.max(
        np.abs(offline.response))
    n, flight_s = len(flight.t), batch["flight_s"]
    print(f"\nper frame: flight {flight_s / n * 1e6:.0f} us, estimator {frames_s / n * 1e6:.1f} us"
          f" (period ends included): ratio {(flight_s + frames_s) / flight_s:.3f}")


def test_a_margin_below_the_knock_off_threshold_stops_the_run(batch, tmp_path) -> None:
    """Every estimate of the card is below 1 s: the run stops at the frame after period 3's
    end, keeps what it flew (the batch run's first frames, bit for bit) and says why."""
    card = tmp_path / "oms-live.yaml"
    card.write_text(CARD)
    proc = _harness(str(card), "--results", str(tmp_path / "r"), "--realtime", "--rate", "20",
                    "--no-telemetry", "--knock-off-margin-s", "1.0")
    out, err = proc.communicate(timeout=120)
    folder = record.run_dir(tmp_path / "r", "oms-live", "baseline")
    manifest, history = record.read_run(folder)
    assert manifest["verdict"] == "knock-it-off:margin", (out, err)
    assert len(history) == 200 + 3 * 800  # the OMS from frame 200, periods of 800 frames
    assert _same_prefix(history, batch["history"])
    assert manifest["verdict_detail"].endswith("s < 1 s (OMS periods 2-3, t=13.000 s)")
    assert "did not complete: oms-live/baseline knock-it-off:margin" in err
    assert manifest["in_flight_margins"][0]["sent_s"] == 13.0  # waited for at the period end


@pytest.mark.parametrize("floor", [False, True])
def test_the_threshold_is_compared_with_the_estimate_or_its_floor(batch, floor) -> None:
    """Between the first window's floor and its estimate (periods 2-3) and below the second's
    (2-4, where the two agree): only the floor knocks the run off, at the first window."""
    from harness.flight.in_flight_margins import KNOCK_OFF, InFlightMargins

    def watch(threshold: float | None, floor: bool = False) -> InFlightMargins:
        estimator = InFlightMargins(batch["aircraft"], batch["card"].seed,
                                    knock_off_s=threshold, knock_off_floor=floor)
        for k in range(len(batch["flight"].t)):
            estimator.frame(k)
            if estimator.knocked_off:
                break
        estimator.finish(wait=True)
        return estimator

    first, second = (e.margins for e in watch(None).estimates)
    low, high = first.common_delay_margin_floor_s, first.common_delay_margin_s
    threshold = 0.5 * (low + high)
    assert low < threshold < min(high, second.common_delay_margin_floor_s)
    estimator = watch(threshold, floor)
    if floor:
        assert estimator.knocked_off == (
            f"{KNOCK_OFF}: identified common delay margin floor {low:.3f} s < {threshold:g} s "
            f"(OMS periods 2-3, t=13.000 s)")
        assert len(estimator.estimates) == 1
    else:
        assert estimator.knocked_off is None and len(estimator.estimates) == 2


@pytest.mark.parametrize("threshold", [None, 0.01])
def test_an_estimator_that_dies_is_said_and_with_a_threshold_knocks_the_run_off(
        batch, threshold, capsys) -> None:
    """The margin worker killed once the OMS has started: at its first window, a warning line
    without a threshold; with one the run is knocked off, since its margin is no longer
    watched."""
    import signal

    from harness.flight.in_flight_margins import KNOCK_OFF, InFlightMargins

    estimator = InFlightMargins(batch["aircraft"], batch["card"].seed, knock_off_s=threshold)
    killed = False
    for k in range(len(batch["flight"].t)):
        estimator.frame(k)
        if estimator._worker is not None and not killed:  # started with the OMS
            estimator._worker.proc.send_signal(signal.SIGKILL)
            estimator._worker.proc.wait()
            killed = True
        if estimator.knocked_off:
            break
    estimator.finish(wait=False)
    assert killed and estimator.lost and "exit -9" in estimator.lost
    err = capsys.readouterr().err
    if threshold is None:
        assert estimator.knocked_off is None and err.count("harness: warning:") == 1, err
    else:
        assert estimator.knocked_off.startswith(f"{KNOCK_OFF}: the in-flight margin estimator "
                                                f"ended (exit -9)"), estimator.knocked_off
