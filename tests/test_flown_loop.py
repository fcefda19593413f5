"""The loop as flown at 200 Hz (`harness.flight.flown_loop`): its airframe tends to the
continuous model, its chain counts the harness's frames, and a clean OMS flight identifies it
where the design's continuous loop differs by the frame's timing (issue 35)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from controllers.design import Design
from controllers.identification.loop_margins import single_loops
from controllers.margins import plant_response
from harness.aircraft.discrete_airframe import DiscreteAirframe
from harness.aircraft.linearize import linearize
from harness.aircraft.sim import T2Sim
from harness.aircraft.trim import trim
from harness.campaigns.suite import fly_card
from harness.cards.loading import load_card, parse_card
from harness.cli import main
from harness.flight import record
from harness.flight.flown_loop import NO_CARD, FlownChain, flown_card_plant
from harness.flight.identification import DESIGN_FILE
from harness.flight.identified_run import identify_folder
from tests.cli_support import one_error_line

# calm air, no sensor noise or bias, 0.1 deg: the loop's small-signal response alone
CLEAN_CARD = """
id: oms-clean
title: "OMS, calm air, no sensor noise"
objective: "Identify the loop the harness flies."
condition: {alt_ft: 800, alpha_deg: 3.0}
controllers:
  - {name: baseline, law: baseline}
duration_s: 17
excitation: {kind: oms, channels: [roll, pitch, yaw], amplitude_deg: 0.1, window_s: 5.0,
             windows: 3, start_s: 1.0, band_hz: [0.4, 3.0]}
environment: {seed: 5, sensors: {noise_scale: 0.0, bias_scale: 0.0}}
"""


@pytest.fixture(scope="module")
def trimmed():
    sim = T2Sim()
    tp = trim(800.0, alpha_deg=3.0, sim=sim)
    return tp, linearize(tp, sim)


def test_discrete_airframe_tends_to_the_continuous_model(trimmed) -> None:
    tp, model = trimmed
    w = np.logspace(-1, 2, 25)
    states = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi")
    idx = [model.states.index(s) for s in states]
    b = model.B[:, :5]
    continuous = plant_response(model.A[np.ix_(idx, idx)], b[idx], w)[:, :6]
    errors = [np.abs(DiscreteAirframe(model, tp, b, dt).response(w) - continuous).max()
              / np.abs(continuous).max() for dt in (1e-4, 1e-6)]
    assert errors[1] < 1e-6                      # the continuous limit
    assert errors[0] == pytest.approx(100 * errors[1], rel=0.05)   # first order in T


def test_the_chain_counts_the_harness_frames() -> None:
    # 5 ms uplink + 10 ms actuator command delay + 15 ms sensor bus, and the lockstep's frame
    assert FlownChain().frames() == 7
    assert FlownChain(uplink=False).frames() == 6
    assert FlownChain(sensor_path=False).frames() == 4
    assert FlownChain(pipeline=True).frames() == 8        # the link's one-frame pipeline
    card = parse_card(CLEAN_CARD.replace("duration_s: 17", "duration_s: 17\nlink: {pipeline: "
                                         "true}\nlatencies: {uplink: false}"), "c.yaml")
    assert FlownChain.of_card(card) == FlownChain(uplink=False, pipeline=True)
    assert FlownChain.of_card(None) == FlownChain()
    w = np.array([1e-7])
    assert abs(FlownChain().response(w)[0] - 1.0) < 1e-6  # lag and filter: unit DC gain
    f = 2.0                                               # Hz: 7 frames and the two lags
    lag = np.angle(FlownChain().response(np.array([2 * np.pi * f]))[0])
    assert np.degrees(lag) < -360 * f * 7 * 0.005


@pytest.fixture(scope="module")
def clean_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("flown")
    fly_card(parse_card(CLEAN_CARD, "oms-clean.yaml"), out, "in_process", telemetry=None)
    return record.run_dir(out, "oms-clean", "baseline")


def _medians(folder: Path, flown: bool) -> tuple[np.ndarray, str]:
    r = identify_folder(folder, 2, at_mean_airspeed=True, flown_loop=flown)
    est = r.response
    l_id, l_lin = single_loops(r.margins.return_ratio), single_loops(r.linear.return_ratio)
    meds = [np.median(np.abs(l_id[est.measured[:, i], i] / l_lin[est.measured[:, i], i] - 1))
            for i in range(len(est.input_names))]
    return np.array(meds), r.linear_loop


def test_a_clean_oms_flight_identifies_the_flown_loop(clean_run) -> None:
    flown, label = _medians(clean_run, True)
    continuous, _ = _medians(clean_run, False)
    assert "as flown at 200 Hz" in label
    # measured 0.1-0.5 % against 4-7 % (docs/guide/flight-test-identification.md)
    assert np.all(flown < 0.01), flown
    assert np.all(continuous > 0.02), continuous


def test_identify_prints_the_flown_loop_and_refuses_it_with_sliding(clean_run, capsys) -> None:
    code = main(["identify", str(clean_run), "--flown-loop", "--json", "--no-plots",
                 "--draws", "2"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert "as flown at 200 Hz" in out["linear_loop"]
    assert "as flown at 200 Hz" in out["model_loop"]
    code = main(["identify", str(clean_run), "--sliding", "--flown-loop"])
    assert "--flown-loop" in one_error_line(capsys, code)


def test_the_research_comparison_prints_both_loops(clean_run, tmp_path, capsys) -> None:
    from harness.research.flown_loop import main as research

    assert research([str(clean_run), "--draws", "2"]) == 0
    out = capsys.readouterr().out
    assert "continuous:" in out and "flown     :" in out
    assert research([str(tmp_path), "--draws", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err


def test_the_chain_follows_the_card_and_a_run_without_its_card_says_so(tmp_path) -> None:
    # the sensor path off (no filter, no bus) and the link pipelined: 2 + 1 + 1 + 1 frames;
    # measured 0.10, 0.27, 0.06 % against the continuous loop's 20-22 %
    path = tmp_path / "switched.yaml"
    path.write_text(CLEAN_CARD.replace("id: oms-clean", "id: oms-switched").replace(
        "duration_s: 17", "duration_s: 17\nlink: {pipeline: true}\n"
        "latencies: {sensor_path: false}"))
    fly_card(load_card(path), tmp_path / "out", "in_process", telemetry=None)
    folder = record.run_dir(tmp_path / "out", "oms-switched", "baseline")
    flown, label = _medians(folder, True)
    assert np.all(flown < 0.01), flown
    assert NO_CARD not in label
    # a card that cannot be read (`identified_run.card_of` gives None): assumed, and said
    design = Design.from_json((folder / DESIGN_FILE).read_text())
    sim = T2Sim()
    plant = flown_card_plant(design, trim(800.0, alpha_deg=3.0, sim=sim), sim, None, 8.5)
    assert NO_CARD in plant.label() and plant.chain == FlownChain()
