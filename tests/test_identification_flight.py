"""The plant-input OMS on the T2 (issue 35): card fields, the injection at the loop break, its
record, determinism over the link, `harness identify` end to end and identified criteria."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.aircraft.sim import SEGMENTS
from harness.campaigns.suite import fly_card
from harness.cards.excitation import channel_directions
from harness.cards.loading import parse_card
from harness.cards.problems import CardError
from harness.cli import main
from harness.flight import record
from tests.cli_support import one_error_line

EXCITATION = ("excitation: {kind: oms, channels: [roll, pitch, yaw], amplitude_deg: 1.0, "
              "window_s: 2.0, windows: 2, start_s: 0.5, band_hz: [1.0, 4.0]}")
CARD = f"""
id: oms-wiring
title: "OMS wiring"
objective: "Check the plant-input injection."
condition: {{alt_ft: 800, alpha_deg: 3.0}}
controllers:
  - {{name: baseline, law: baseline}}
duration_s: 5
inputs:
  q:
    - {{kind: doublet, start_s: 0.5, width_s: 0.5, amplitude_deg_s: 2.0}}
{EXCITATION}
environment: {{seed: 11, turbulence: {{intensity: light, model: dryden}}}}
"""
# long enough for margins: 2 analysed windows of 4 s (0.25 Hz lines), the crossovers in band
IDENTIFY_CARD = CARD.replace("id: oms-wiring", "id: oms-identify").replace(
    "duration_s: 5", "duration_s: 13").replace(
    "window_s: 2.0, windows: 2, start_s: 0.5, band_hz: [1.0, 4.0]",
    "window_s: 4.0, windows: 3, start_s: 1.0, band_hz: [0.5, 4.0]").replace(
    "inputs:\n  q:\n    - {kind: doublet, start_s: 0.5, width_s: 0.5, amplitude_deg_s: 2.0}\n",
    "").replace("environment:", """pass_criteria:
  - expr: "baseline.identified.delay_margin_s >= 0.12"
    why: "gate on the measured margin"
  - expr: "baseline.identified.model_delay_margin_s >= 0.12"
    why: "and on the identified model's"
environment:""")


def _history(results: Path, card_id: str) -> pd.DataFrame:
    return record.read_run(record.run_dir(results, card_id, "baseline"))[1]


@pytest.fixture(scope="module")
def wiring(tmp_path_factory) -> tuple[Path, Path]:
    """The wiring card flown in-process and over UDP."""
    base = tmp_path_factory.mktemp("oms")
    card = parse_card(CARD, "oms-wiring.yaml")
    fly_card(card, base / "mem", "in_process", telemetry=None)
    fly_card(card, base / "udp", "udp", telemetry=None)
    return base / "mem", base / "udp"


def test_oms_is_added_at_the_plant_input_after_the_law(wiring) -> None:
    manifest, h = record.read_run(record.run_dir(wiring[0], "oms-wiring", "baseline"))
    d = channel_directions(["roll", "pitch", "yaw"], "airstar")
    oms = h[["oms_roll", "oms_pitch", "oms_yaw"]].to_numpy()
    law = h[["u_law_roll", "u_law_pitch", "u_law_yaw"]].to_numpy()
    plant = h[["u_plant_roll", "u_plant_pitch", "u_plant_yaw"]].to_numpy()
    assert np.max(np.abs(plant - law - oms)) < 1e-12
    assert np.max(np.abs(oms)) == pytest.approx(np.radians(1.0))
    # the applied command is the received one plus the OMS's segment increments, one uplink
    # frame later (AirSTAR's 5 ms uplink delay, harness.aircraft.sensor_path)
    cmd = h[[f"{s}_cmd" for s in SEGMENTS]].to_numpy()
    applied = h[[f"{s}_applied" for s in SEGMENTS]].to_numpy()
    expected = cmd + oms @ d.T
    assert np.max(np.abs(applied[1:] - expected[:-1])) < 1e-12
    # the law's command is the recorded segment command projected on the channels
    trim = np.radians([manifest["trim"]["surfaces"][s] for s in SEGMENTS])
    assert np.max(np.abs((cmd - trim) @ np.linalg.pinv(d).T - law)) < 1e-6


def test_recorded_oms_is_orthogonal_across_channels_and_zero_at_window_ends(wiring) -> None:
    h = _history(wiring[0], "oms-wiring")
    oms = h[["oms_roll", "oms_pitch", "oms_yaw"]].to_numpy()
    start, n = 100, 400                      # 0.5 s and 2 s at 200 Hz
    assert np.all(oms[:start] == 0.0) and np.all(oms[start + 2 * n + 1:] == 0.0)
    for w in range(2):
        block = oms[start + w * n:start + (w + 1) * n]
        gram = block.T @ block
        off = gram - np.diag(np.diag(gram))
        assert np.max(np.abs(off)) < 1e-9 * np.max(np.diag(gram))
        assert abs(oms[start + w * n]).max() < 1e-12
    assert abs(oms[start + 2 * n]).max() < 1e-12


def test_in_process_and_udp_runs_are_bit_identical(wiring) -> None:
    mem, udp = (json.loads((record.run_dir(r, "oms-wiring", "baseline") / record.MANIFEST_FILE)
                           .read_text()) for r in wiring)
    assert mem["history_sha256"] == udp["history_sha256"]
    assert mem["excitation"] == udp["excitation"]
    assert "oms_pitch" in mem["columns"]


def test_recorded_columns_carry_units(wiring) -> None:
    import pyarrow.parquet as pq

    path = record.run_dir(wiring[0], "oms-wiring", "baseline") / "time_history.parquet"
    schema = pq.read_schema(path)
    for name in ("oms_pitch", "u_law_pitch", "u_plant_pitch"):
        assert schema.field(name).metadata[b"unit"] == b"rad"


@pytest.mark.parametrize("change, message", [
    ("amplitude_deg: 1.0", "amplitude_deg: .nan"),
    ("amplitude_deg: 1.0", "amplitude_deg: .inf"),
    ("band_hz: [1.0, 4.0]", "band_hz: [1.0, 150.0]"),
    ("band_hz: [1.0, 4.0]", "band_hz: [0.5, 4.0]"),
    ("channels: [roll, pitch, yaw]", "channels: [pitch, elevator_left]"),
    ("channels: [roll, pitch, yaw]", "channels: [roll, roll]"),
    ("channels: [roll, pitch, yaw]", "channels: [roll, flaps]"),
    ("windows: 2", "windows: 3"),
    ("windows: 2", "windows: 1"),
])
def test_hostile_excitation_is_one_line_exit_2(tmp_path: Path, capsys, change, message) -> None:
    card = tmp_path / "bad.yaml"
    card.write_text(CARD.replace(change, message))
    line = one_error_line(capsys, main(["validate", str(card)]))
    assert "excitation" in line


def test_identified_metrics_are_known_only_with_an_excitation() -> None:
    with_crit = IDENTIFY_CARD
    assert parse_card(with_crit, "a.yaml").excitation is not None
    without = with_crit.replace(EXCITATION.replace(
        "window_s: 2.0, windows: 2, start_s: 0.5, band_hz: [1.0, 4.0]",
        "window_s: 4.0, windows: 3, start_s: 1.0, band_hz: [0.5, 4.0]"), "")
    with pytest.raises(CardError, match="unknown metric 'identified.delay_margin_s'"):
        parse_card(without, "b.yaml")
    floor = with_crit.replace("identified.delay_margin_s", "identified.delay_margin_floor_s")
    expr = parse_card(floor, "f.yaml").pass_criteria[0].expr
    assert expr.endswith("identified.delay_margin_floor_s >= 0.12")
    with pytest.raises(CardError, match="unknown metric 'identified.gain'"):
        parse_card(with_crit.replace("identified.delay_margin_s", "identified.gain"), "c.yaml")


def _flown_baseline(tmp_path_factory, card_id: str, text: str) -> Path:
    """The baseline run folder of the card `text` (id `card_id`) flown in-process."""
    from harness.cards.loading import load_card

    base = tmp_path_factory.mktemp(card_id)
    card = base / f"{card_id}.yaml"
    card.write_text(text)
    result = fly_card(load_card(card), base / "results", "in_process", telemetry=None)
    assert result.runs["baseline"]["verdict"] == "completed"
    return record.run_dir(base / "results", card_id, "baseline")


@pytest.fixture(scope="module")
def identify_run(tmp_path_factory) -> Path:
    """The identify card flown in-process (its metrics hold the identified margins)."""
    return _flown_baseline(tmp_path_factory, "oms-identify", IDENTIFY_CARD)


def test_the_recorded_accelerations_go_with_the_next_rows_state(identify_run) -> None:
    """The premise of the equation error's pairing: JSBSim's frame propagates first, then
    computes the accelerations at the new state, so the rates of row k + 1 are those of row k
    advanced by pdot of row k - 1 (rectangular Euler, to rounding); the air-relative rates are
    recorded beside them with their units, and here (the harness's Dryden gusts are
    translational) equal the rates of the next row."""
    from harness.core.columns import history_column

    _, h = record.read_run(identify_run)
    p, pdot, dt = h["p"].to_numpy(), h["pdot"].to_numpy(), 1.0 / 200
    step = p[2:] - p[1:-1]
    assert np.max(np.abs(step - dt * pdot[:-2])) <= 1e-8 * np.max(np.abs(step))
    assert np.max(np.abs(step - dt * pdot[1:-1])) > 1e-3 * np.max(np.abs(step))  # not row k
    for axis in "pqr":
        assert history_column(f"{axis}_aero")[0] == "rad/s"
        assert np.array_equal(h[f"{axis}_aero"].to_numpy()[:-1], h[axis].to_numpy()[1:])


def test_identify_on_the_air_relative_rates_says_so(identify_run, capsys) -> None:
    assert main(["identify", str(identify_run), "--json", "--no-plots",
                 "--air-relative-rates"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["derivatives_rates"].startswith("the aero model's air-relative body rates")
    assert main(["identify", str(identify_run), "--json", "--no-plots"]) == 0
    measured = json.loads(capsys.readouterr().out)
    assert measured["derivatives_rates"].startswith("the measured body rates")
    # no rotational gusts on this card: the two readings are the same numbers
    assert [d["estimate"] for d in data["derivatives"]] == [
        d["estimate"] for d in measured["derivatives"]]
    code = main(["identify", str(identify_run), "--sliding", "--air-relative-rates"])
    assert "--air-relative-rates sets the block reading's derivatives" in (
        one_error_line(capsys, code))


def test_the_model_metrics_of_a_law_without_linearization_are_none(identify_run,
                                                                    monkeypatch) -> None:
    """A plug-in law has no linear loop: its identified model's metrics are None (a criterion
    on them fails as not available), decided before any JSBSim model is built."""
    from controllers.design import Design
    from harness.aircraft.sim import T2Sim
    from harness.flight import identified_run
    from harness.flight.identification_truth import trim_of

    manifest, history = record.read_run(identify_run)
    design = Design.from_json((identify_run / "design.json").read_text())
    tp = trim_of(manifest["trim"], T2Sim())

    def no_sim():
        raise AssertionError("a JSBSim model was built for a law with no linear loop")

    with monkeypatch.context() as patched:
        patched.setattr(identified_run, "T2Sim", no_sim)
        got = identified_run.model_metrics(history, manifest["excitation"], tp, design,
                                           "airstar_example_law:make_law", None, 11)
    assert got == {"model_delay_margin_s": None, "model_disk_alpha": None}
    linear = identified_run.model_metrics(history, manifest["excitation"], tp, design,
                                          "baseline", None, 11)
    assert linear["model_delay_margin_s"] > 0


def test_identify_by_instrumental_variables_says_so(identify_run, capsys) -> None:
    """The default, instrumental variables: the same record's derivatives with the undamaged
    model's closed-loop response to the OMS as instruments; each within 3 standard errors or
    10 % of the truth (the card's Dryden gusts are translational, so least squares, --estimator
    ols, is not biased here either)."""
    assert main(["identify", str(identify_run), "--json", "--no-plots", "--draws", "4"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["derivatives_estimator"].startswith("instrumental variables")
    assert main(["identify", str(identify_run), "--json", "--no-plots", "--estimator", "ols",
                 "--draws", "4"]) == 0
    ols = json.loads(capsys.readouterr().out)
    assert ols["derivatives_estimator"] == "least squares"
    for d, o in zip(data["derivatives"], ols["derivatives"], strict=True):
        assert abs(d["estimate"] - d["truth"]) <= max(3 * d["standard_error"],
                                                      0.1 * abs(d["truth"])), d["name"]
        assert d["estimate"] != o["estimate"]
    assert data["common_delay_margin_s"]["identified"] == ols["common_delay_margin_s"][
        "identified"]                                     # the loop does not depend on it
    with pytest.raises(SystemExit) as stop:
        main(["identify", str(identify_run), "--estimator", "wls"])
    assert stop.value.code == 2 and "invalid choice: 'wls'" in capsys.readouterr().err


def test_identify_prints_margins_and_derivatives_and_writes_plots(identify_run, capsys) -> None:
    assert main(["identify", str(identify_run), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    cdm = data["common_delay_margin_s"]
    # identified and linear: the same loop, one from flight data and one from the model
    assert cdm["identified"] == pytest.approx(cdm["linear"], rel=0.15)
    assert 0.0 < cdm["identified_std"] < cdm["identified"]  # a heavy-tailed spread (guide)
    # the floor: no larger than the estimate, at a crossing inside the excited band
    assert 0.0 < cdm["identified_floor"] <= cdm["identified"]
    assert 1.0 <= cdm["floor_crossing_hz"] <= 4.0 and cdm["floor_sigmas"] == 2.0
    assert [d["name"] for d in data["derivatives"]] == [
        "C_m_alpha", "C_m_q", "C_m_delta_e", "C_l_beta", "C_l_p", "C_l_r", "C_l_delta_a",
        "C_l_delta_r"]
    assert all(d["truth"] is not None for d in data["derivatives"])
    cma = data["derivatives"][0]
    assert abs(cma["estimate"] - cma["truth"]) <= max(3 * cma["standard_error"],
                                                      0.1 * abs(cma["truth"]))
    # the identified model: the design's law around the T2 with the estimated derivatives and
    # the command-to-surface delay measured from the surface positions (the design's 15 ms)
    assert cdm["model"] == pytest.approx(cdm["linear"], rel=0.1)
    assert 0.0 < cdm["model_std"] < 0.1 * cdm["model"] and data["model_draws"] == 100
    assert data["disk_margin"]["model_alpha"] == pytest.approx(
        data["disk_margin"]["linear_alpha"], rel=0.1)
    assert "the command-to-surface delays measured (roll 15.0 ms" in data["model_loop"]
    assert data["model_latency_s"] == pytest.approx(dict.fromkeys(("roll", "pitch", "yaw"), 0.0),
                                                    abs=5e-4)   # none beyond the design's
    assert [lp["model"]["delay_margin_s"] for lp in data["loops"]] == pytest.approx(
        [lp["linear"]["delay_margin_s"] for lp in data["loops"]], rel=0.15)
    for name in ("identified_bode.png", "identified_nyquist.png"):
        assert (identify_run / name).read_bytes()[:4] == b"\x89PNG"
    metrics = json.loads((identify_run / "metrics.json").read_text())
    assert metrics["identified"]["delay_margin_s"] == pytest.approx(cdm["identified"])
    # the runner's identified model is identify's (to the prior's last digits: JSBSim's
    # central differences move with the sim's state history)
    assert metrics["identified"]["model_delay_margin_s"] == pytest.approx(cdm["model"], rel=1e-9)
    assert metrics["identified"]["model_disk_alpha"] == pytest.approx(
        data["disk_margin"]["model_alpha"], rel=1e-9)
    assert metrics["identified"]["delay_margin_floor_s"] == pytest.approx(cdm["identified_floor"])
    assert main(["identify", str(identify_run), "--no-plots"]) == 0
    assert f"at least {cdm['identified_floor']:.3f} s (|lambda| within 2 sigma of 1 at" in (
        capsys.readouterr().out)


def test_identify_refuses_a_run_without_the_columns(identify_run, tmp_path: Path,
                                                    capsys) -> None:
    assert main(["identify", str(tmp_path / "nowhere")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    # a run whose manifest says no excitation was flown
    copy = tmp_path / "run"
    shutil.copytree(identify_run, copy)
    manifest = json.loads((copy / record.MANIFEST_FILE).read_text())
    del manifest["excitation"]
    (copy / record.MANIFEST_FILE).write_text(json.dumps(manifest))
    line = one_error_line(capsys, main(["identify", str(copy), "--no-plots"]))
    assert "no plant-input excitation" in line


# case 4's aero changes and a common input latency, from the start: the linear column of a
# faulted card (harness.flight.faulted_loop)
FAULT_LATENCY_S = 0.03
FAULTED_CARD = IDENTIFY_CARD.replace("id: oms-identify", "id: oms-identify-faulted").replace(
    """pass_criteria:
  - expr: "baseline.identified.delay_margin_s >= 0.12"
    why: "gate on the measured margin"
  - expr: "baseline.identified.model_delay_margin_s >= 0.12"
    why: "and on the identified model's"
""", f"""faults:
  - {{kind: cm_alpha, start_s: 0.0, fraction: -0.5, method: aero}}
  - {{kind: cl_p, start_s: 0.0, increment: 0.2, method: aero}}
  - {{kind: latency, start_s: 0.0, delay_s: {FAULT_LATENCY_S}, channels: all}}
""")


@pytest.fixture(scope="module")
def faulted_run(tmp_path_factory) -> Path:
    """The identify card with case 4's aero changes and a latency, flown in-process."""
    return _flown_baseline(tmp_path_factory, "oms-identify-faulted", FAULTED_CARD)


def test_faulted_linear_loop_moves_the_way_the_faults_do(faulted_run) -> None:
    from controllers.design import Design
    from harness.aircraft.sim import T2Sim
    from harness.cards.loading import load_card
    from harness.flight.faulted_loop import faulted_plant
    from harness.flight.faults import FaultState, fault_state
    from harness.flight.identification import DESIGN_FILE, linear_prediction
    from harness.flight.identification_truth import trim_of

    manifest, _ = record.read_run(faulted_run)
    design = Design.from_json((faulted_run / DESIGN_FILE).read_text())
    sim = T2Sim()
    tp = trim_of(manifest["trim"], sim)
    faults = load_card(manifest["card_file"]).faults
    # no fault in force: the re-linearization is the design's own model
    none = faulted_plant(design, tp, sim, FaultState(t=0.0))
    assert np.allclose(none.a, design.a, rtol=1e-6, atol=1e-9)
    assert np.allclose(none.b, design.b, rtol=1e-6, atol=1e-9) and not none.delay_s.any()
    aero = [f for f in faults if f.kind != "latency"]
    case4 = faulted_plant(design, tp, sim, fault_state(aero, 5.0))
    q, w, p = 4, 2, 3                                   # PLANT_STATES u v w p q r
    # C_m_alpha -50 %: M_w (the pitch stiffness) halves; C_l_p +0.2: less roll damping
    assert case4.a[q, w] / design.a[q, w] == pytest.approx(0.5, abs=0.02)
    assert design.a[p, p] < 0.0 and case4.a[p, p] > design.a[p, p] + 0.1 * abs(design.a[p, p])
    assert np.allclose(case4.b, design.b, rtol=1e-6, atol=1e-9)  # the surfaces are untouched
    both = faulted_plant(design, tp, sim, fault_state(faults, 5.0))
    assert np.all(both.delay_s == FAULT_LATENCY_S)
    channels = ("roll", "pitch", "yaw")
    w_grid = np.array([1.0])
    margin = {name: linear_prediction(design, "baseline", channels, w_grid, plant
                                      ).common_delay_margin_s
              for name, plant in (("undamaged", None), ("case4", case4), ("both", both))}
    assert margin["case4"] < 0.7 * margin["undamaged"]
    # a delay common to every channel takes its own length off the common delay margin
    assert margin["both"] == pytest.approx(margin["case4"] - FAULT_LATENCY_S, abs=1e-3)


def test_identify_reports_the_faulted_linear_loop(faulted_run, identify_run, capsys) -> None:
    assert main(["identify", str(faulted_run), "--json", "--no-plots"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert "re-linearized with the card's faults" in data["linear_loop"]
    assert "C_m_alpha -50 % (aero)" in data["linear_loop"]
    assert "input latency 0.030 s on every segment" in data["linear_loop"]
    assert main(["identify", str(identify_run), "--json", "--no-plots"]) == 0
    undamaged = json.loads(capsys.readouterr().out)
    assert undamaged["linear_loop"].startswith("the design's (undamaged")
    faulted, clean = (d["common_delay_margin_s"] for d in (data, undamaged))
    assert faulted["linear"] < clean["linear"] - FAULT_LATENCY_S
    # the faulted prediction is the loop that was flown: the identified margin agrees with it
    assert faulted["identified"] == pytest.approx(faulted["linear"], rel=0.3)
    # so does the identified model's: it holds case 4's changes in its derivatives and the
    # latency in its measured command-to-surface delays (the design's 15 ms + 30 ms)
    assert faulted["model"] == pytest.approx(faulted["linear"], rel=0.15)
    assert faulted["model"] < clean["model"] - FAULT_LATENCY_S
    assert data["model_latency_s"] == pytest.approx(
        dict.fromkeys(("roll", "pitch", "yaw"), FAULT_LATENCY_S), abs=1e-3)
