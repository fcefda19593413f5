"""Margins over sliding windows of whole OMS periods (issue 35, margins while the law adapts): the
numerics on a switched linear loop flown by python-control, `harness identify --sliding` on a
flown T2 card with a fault onset, its hostile input, and the identification figures in
`harness report`."""

from __future__ import annotations

import json
from pathlib import Path

import control
import numpy as np
import pytest

from controllers.identification import IdentificationInputError
from controllers.identification.oms import design_oms
from controllers.identification.sliding_window import sliding_margins, window_starts
from harness.cards.loading import load_card
from harness.cli import main
from harness.core.paths import REPO_ROOT
from harness.flight import record
from tests.cli_support import one_error_line
from tests.identification_systems import DT, times

# --- numerics: a loop whose gain halves mid-record (a loss of control effectiveness) ---------

GAINS = (6.0, 3.0)   # k of l = k / ((s + 1)(0.3 s + 1)(0.1 s + 1)): crossovers 3.7 and 2.2 rad/s
WINDOW_S, WINDOWS, SWITCH_WINDOW = 20.0, 6, 3   # the gain switches at the start of window 3
DENSE = np.logspace(-1, 1.5, 800)   # rad/s, about both crossovers


def _plant() -> control.StateSpace:
    s = control.tf("s")
    return control.ss(1.0 / ((s + 1.0) * (0.3 * s + 1.0) * (0.1 * s + 1.0)))


def _closed_loop(k: float) -> control.StateSpace:
    """From r added at the plant input to u = r - k G u, in the plant's own states (so the state
    carries over the switch): x' = (A - k B C) x + B r, u = -k C x + r."""
    g = _plant()
    return control.ss(g.A - k * g.B @ g.C, g.B, -k * g.C, np.eye(1))


def _known_margins(k: float) -> tuple[float, float]:
    """python-control's delay margin (s) and disk margin alpha of l = k G."""
    loop = k * _plant()
    _, pm, _, _, wgc, _ = control.stability_margins(loop)
    return np.radians(pm) / wgc, float(control.disk_margins(loop, DENSE)[0])


@pytest.fixture(scope="module")
def switched():
    """(design, u) of the OMS flown through the loop with gain GAINS[0], then GAINS[1] from
    the first frame of window SWITCH_WINDOW on, the state carried over."""
    design = design_oms(WINDOW_S, DT, [0.2], band_hz=(0.1, 2.0), windows=WINDOWS)
    t, r = times(design), design.signals[:, 0]
    n = SWITCH_WINDOW * design.window_frames
    first = control.forced_response(_closed_loop(GAINS[0]), t[:n + 1], r[:n + 1],
                                    return_x=True)
    second = control.forced_response(_closed_loop(GAINS[1]), t[n:] - t[n], r[n:],
                                     X0=first.states[:, -1])
    u = np.concatenate([first.outputs.ravel()[:n], second.outputs.ravel()])
    return design, u


def test_sliding_margins_before_and_after_a_gain_switch_are_each_loops(switched) -> None:
    design, u = switched
    n = design.window_frames
    # the record from the end of window 0 (its start transient dropped, as harness identify)
    windows = sliding_margins(design.signals[n:WINDOWS * n], u[n:WINDOWS * n, None], DT, n,
                              design.harmonics, periods=2, t0_s=WINDOW_S, draws=20)
    assert [w.start_s for w in windows] == pytest.approx([20.0, 40.0, 60.0, 80.0])
    assert [w.centre_s for w in windows] == pytest.approx([40.0, 60.0, 80.0, 100.0])
    assert [w.end_s for w in windows] == pytest.approx([60.0, 80.0, 100.0, 120.0])
    switch_s = SWITCH_WINDOW * WINDOW_S
    for w in windows:
        if w.end_s <= switch_s:
            k = GAINS[0]
        elif w.start_s >= switch_s + WINDOW_S:   # one period for the switch's transient
            k = GAINS[1]
        else:
            continue
        delay, alpha = _known_margins(k)
        # 3 %: the crossings interpolated between lines 0.05 Hz apart, the loop sampled at 50 Hz
        # with inputs linear between frames (tests/test_identification_margins.py)
        assert w.margins.common_delay_margin_s == pytest.approx(delay, rel=0.03), (k, w.start_s)
        assert w.margins.loops[0].delay_margin_s == pytest.approx(delay, rel=0.03)
        assert w.margins.disk_alpha == pytest.approx(alpha, rel=0.03), (k, w.start_s)
        assert w.margins.common_delay_margin_std_s < 1e-6   # noise-free


def test_a_window_may_start_anywhere_on_the_period(switched) -> None:
    """Whole periods from any frame keep the lines exact: windows started half a period into
    the record and one period in, both before the switch, each see the first loop."""
    design, u = switched
    n = design.window_frames
    half = n // 2
    end = SWITCH_WINDOW * n
    windows = sliding_margins(design.signals[half:end], u[half:end, None], DT, n,
                              design.harmonics, periods=2, step_frames=half, draws=4)
    assert [w.start_frame for w in windows] == [0, half]
    delay, alpha = _known_margins(GAINS[0])
    for w in windows:
        assert w.margins.common_delay_margin_s == pytest.approx(delay, rel=0.03)
        assert w.margins.disk_alpha == pytest.approx(alpha, rel=0.03)


@pytest.mark.parametrize("periods, step, message", [
    (0, 10, "window periods must be a whole number >= 1"),
    (2, 0, "step must be a whole number >= 1"),
    (2, -3, "step must be a whole number >= 1"),
    (2.5, 10, "window periods must be a whole number"),
    (True, 10, "window periods must be a whole number"),
    (5, 10, "longer than the OMS record"),
])
def test_bad_sliding_windows_are_refused(periods, step, message) -> None:
    with pytest.raises(IdentificationInputError, match=message):
        window_starts(400, 100, periods, step)


def test_window_starts_fit_the_record() -> None:
    assert list(window_starts(400, 100, 2, 100)) == [0, 100, 200]
    assert list(window_starts(400, 100, 2, 150)) == [0, 150]
    assert list(window_starts(400, 100, 4, 1)) == [0]


# --- a flown T2 card: the OMS through a fault onset ------------------------------------------

# 4 s periods from 1 s, 5 windows: the analysed record is 5-21 s (4 periods); the change at
# 13 s, a period boundary
CARD = """
id: oms-onset-short
title: "OMS through a C_m_alpha change"
objective: "Read the sliding-window margins through a fault onset."
condition: {alt_ft: 800, alpha_deg: 3.0}
controllers:
  - {name: baseline, law: baseline}
duration_s: 22
excitation: {kind: oms, channels: [roll, pitch, yaw], amplitude_deg: 1.0, window_s: 4.0,
             windows: 5, start_s: 1.0, band_hz: [0.5, 4.0]}
faults:
  - {kind: cm_alpha, start_s: 13.0, fraction: -0.5, method: aero}
environment: {seed: 35, turbulence: {intensity: light, model: dryden}}
"""


DRAWS = ("--draws", "20")   # the margins' Monte-Carlo draws: fewer than the default, for speed


@pytest.fixture(scope="module")
def flown(tmp_path_factory) -> tuple[Path, Path]:
    """(results folder, the baseline's run folder) of CARD flown in-process by `harness run`."""
    base = tmp_path_factory.mktemp("sliding")
    card = base / "oms-onset-short.yaml"
    card.write_text(CARD)
    results = base / "results"
    assert main(["run", str(card), "--transport", "in_process", "--results", str(results),
                 "--no-progress", "--no-telemetry"]) == 0
    return results, record.run_dir(results, "oms-onset-short", "baseline")


def test_identify_sliding_json_table_and_plot(flown, capsys) -> None:
    run = flown[1]
    assert main(["identify", str(run), "--sliding", "--json", *DRAWS]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["window_periods"], data["window_s"], data["step_s"]) == (2, 4.0, 4.0)
    assert [w["start_s"] for w in data["windows"]] == pytest.approx([5.0, 9.0, 13.0])
    assert [w["centre_s"] for w in data["windows"]] == pytest.approx([9.0, 13.0, 17.0])
    assert [w["end_s"] for w in data["windows"]] == pytest.approx([13.0, 17.0, 21.0])
    assert data["fault_changes"] == [{"t_s": 13.0, "faults": "cm_alpha"}]
    # the change at 13 s is inside the middle window only (it starts the last one)
    assert [w["fault_change_inside"] for w in data["windows"]] == [False, True, False]
    assert data["linear"]["common_delay_margin_s"] > 0
    for w in data["windows"]:
        assert [lp["loop"] for lp in w["loops"]] == ["roll", "pitch", "yaw"]
        assert 0 < w["disk_alpha_std"] < w["disk_alpha"]
    # each window's identified model: its own derivatives; C_m_alpha halved in the last
    models = [(w["model_common_delay_margin_s"], w["model_disk_alpha"]) for w in data["windows"]]
    assert all(0.1 < m < 0.25 and 0.5 < a < 1.0 for m, a in models)
    assert models[0][0] > models[-1][0] and models[0][1] > models[-1][1]
    assert "measured over each window" in data["model_loop"]
    assert (run / "identified_margins_sliding.png").read_bytes()[:4] == b"\x89PNG"
    assert json.loads((run / "identified_margins_sliding.json").read_text()) == data
    # the table: one row a window, stamped with its span and centre
    assert main(["identify", str(run), "--sliding", "--step-s", "2", "--no-plots", *DRAWS]) == 0
    out = capsys.readouterr().out
    assert "faults from t = 13 s: cm_alpha" in out
    rows = [line for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == 5 and rows[0].split()[:2] == ["5.0-13.0", "9.0"]


def test_one_window_over_the_whole_record_is_the_block_estimate(flown, capsys) -> None:
    """The same record, draws and seed: the sliding reading with one window of every analysed
    period gives `harness identify`'s block margins."""
    run = flown[1]
    assert main(["identify", str(run), "--sliding", "--window-periods", "4", "--json",
                 "--no-plots", *DRAWS]) == 0
    (one,) = json.loads(capsys.readouterr().out)["windows"]
    assert main(["identify", str(run), "--json", "--no-plots", *DRAWS]) == 0
    block = json.loads(capsys.readouterr().out)
    assert one["common_delay_margin_s"] == block["common_delay_margin_s"]["identified"]
    assert one["common_delay_margin_std_s"] == block["common_delay_margin_s"]["identified_std"]
    assert one["disk_alpha"] == block["disk_margin"]["identified_alpha"]
    # and so does the identified model (to the prior's last digits, JSBSim's state history)
    assert one["model_common_delay_margin_s"] == pytest.approx(
        block["common_delay_margin_s"]["model"], rel=1e-9)
    assert one["model_disk_alpha"] == pytest.approx(block["disk_margin"]["model_alpha"],
                                                    rel=1e-9)


@pytest.mark.parametrize("args, message", [
    (["--step-s", "0"], "--step-s must be a positive finite"),
    (["--step-s", "-4"], "--step-s must be a positive finite"),
    (["--step-s", "nan"], "--step-s must be a positive finite"),
    (["--step-s", "inf"], "--step-s must be a positive finite"),
    (["--step-s", "0.0012"], "not a whole number of the run's 0.005 s frames"),
    (["--window-periods", "0"], "window periods must be a whole number >= 1"),
    (["--window-periods", "-1"], "window periods must be a whole number >= 1"),
    (["--window-periods", "5"], "longer than the OMS record analysed"),
    (["--draws", "1"], "--draws must be at least 2"),
])
def test_hostile_sliding_input_is_one_line_exit_2(flown, capsys, args, message) -> None:
    line = one_error_line(capsys, main(["identify", str(flown[1]), "--sliding", "--no-plots",
                                        *args]))
    assert message in line


def test_sliding_options_need_sliding(flown, capsys) -> None:
    line = one_error_line(capsys, main(["identify", str(flown[1]), "--step-s", "4"]))
    assert "add --sliding" in line


def test_a_window_of_no_whole_number_of_periods_is_a_usage_error(flown, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["identify", str(flown[1]), "--sliding", "--window-periods", "1.5"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "invalid int value: '1.5'" in err[0]


def test_report_includes_the_identified_plots(flown, capsys, tmp_path: Path) -> None:
    results, run = flown
    assert main(["identify", str(run), "--sliding", "--step-s", "2", *DRAWS]) == 0
    (run / "identified_bode.png").unlink(missing_ok=True)     # not identified as a block yet
    out = tmp_path / "report"
    assert main(["report", str(results), "--out", str(out)]) == 0
    capsys.readouterr()
    folder = out / "oms-onset-short"
    names = ("baseline_identified_bode.png", "baseline_identified_nyquist.png",
             "identified_margins_sliding.png")
    page = (out / "report.html").read_text()
    for name in names:
        assert (folder / name).read_bytes()[:4] == b"\x89PNG"
        assert f"oms-onset-short/{name}" in page
    assert page.count("<figure><img") == 3
    # computed by the report from the record: the plot `harness identify` then writes
    assert main(["identify", str(run), "--no-plots", *DRAWS]) == 0 and not (
        run / "identified_bode.png").exists()
    assert main(["identify", str(run), *DRAWS]) == 0
    assert (run / "identified_bode.png").read_bytes() == (folder / names[0]).read_bytes()


def test_the_onset_card_switches_at_a_period_boundary() -> None:
    card = load_card(REPO_ROOT / "test_cards/identification/oms_case4_onset.yaml")
    ex = card.excitation
    onsets = {f.start_s for f in card.faults}
    assert len(onsets) == 1
    (onset,) = onsets
    periods = (onset - ex.start_s) / ex.window_s
    assert periods == int(periods) and 2 <= periods <= ex.windows - 2
    assert {f.kind for f in card.faults} == {"cm_alpha", "cl_p"}
    assert all(f.method == "aero" for f in card.faults)
    assert [c.law for c in card.controllers] == ["baseline", "dfmrac", "dfmrac_alr"]
