"""Report rendering, JSON shape, golden check with JUnit XML, the report CLI verbs."""

import json
import xml.etree.ElementTree as ET

import pytest
from synthetic import synthetic_history

from harness.cards.faults import onset_times
from harness.cards.loading import load_card
from harness.cli import main
from harness.core.paths import REPO_ROOT
from harness.flight import record
from harness.flight.metrics import run_metrics
from harness.results.plots import card_plots, overlay_figure, overlay_images
from harness.results.report_folder import write_reports
from harness.results.result_set import (
    RESULTS_FORMAT,
    card_result,
    results_from_json,
    results_to_json,
)
from harness.results.tables import INCOMPLETE_NOTE, card_table, summary_markdown, summary_table

CASE4 = REPO_ROOT / "test_cards" / "airstar" / "case4.yaml"


def case4_result(adaptive_err=(1.0, 1.0, 0.2), with_histories=True):
    """Case 4 with synthetic runs; its criteria without their xfail marks (the synthetic
    adaptive run holds the roll finding the card marks as not reproduced): these tests are
    about plain PASS/FAIL (tests/test_expected_failures.py tests the marks)."""
    card = load_card(CASE4)
    card = card.model_copy(update={"pass_criteria": [
        pc.model_copy(update={"xfail": None}) for pc in card.pass_criteria]})
    hb = synthetic_history(duration_s=21.0, error_deg_s=(4.0, 1.0, 0.2))
    ha = synthetic_history(duration_s=21.0, error_deg_s=adaptive_err)
    runs = {"baseline": run_metrics(hb, onset_times(card.faults)),
            "adaptive": run_metrics(ha, onset_times(card.faults))}
    hist = {"baseline": hb, "adaptive": ha} if with_histories else None
    return card_result(card, runs, hist)


def write_result_set(folder, *results):
    """What the runner writes: every run's folder (history, manifest), then the reports."""
    for result in results:
        card = load_card(CASE4).model_copy(update={"id": result.card_id})
        hists = result.histories or {n: synthetic_history(duration_s=21.0) for n in result.runs}
        for name in result.runs:
            run = record.run_dir(folder, card.id, name)
            record.write_run(run, card, name, hists[name], result.runs[name]["verdict"])
            result.records[name] = record.record_sha256(run)
    return write_reports(list(results), folder)


def test_card_table_rows_columns_and_ratio():
    r = case4_result()
    header, rows = card_table(r)
    assert header == ["metric", "unit", "baseline", "adaptive", "adaptive/baseline"]
    by_metric = {row[0]: row for row in rows}
    assert by_metric["rms_error.p"][1] == "deg/s"
    assert by_metric["rms_error.p"][2:] == pytest.approx([4.0, 1.0, 0.25])
    assert by_metric["flown_s"][1] == "s" and by_metric["verdict"][1] == ""
    assert by_metric["windows.fault_1.rms_error.p"][1] == "deg/s"
    assert by_metric["verdict"][2:4] == ["completed", "completed"]
    assert "windows.fault_1.rms_error.p" in by_metric and "rms_ref_error.p" not in by_metric
    assert "rms_surface_rate.aileron_r" not in by_metric  # groups only in the table
    assert [c["passed"] for c in r.criteria] == [True, True]


def test_summary_markdown_and_failures():
    good, bad = case4_result(), case4_result(adaptive_err=(3.0, 1.0, 0.2))
    bad.card_id = "airstar-case-4-bad"
    header, rows = summary_table([good, bad])
    assert header[:3] == ["card", "baseline verdict", "adaptive verdict"]
    assert rows[0][header.index("adaptive/baseline rms p")] == pytest.approx(0.25)
    # both errors: against the pilot command and against the reference model
    assert header.index("adaptive/baseline rms_ref p") > header.index("adaptive/baseline rms r")
    assert rows[0][-1] == "PASS 2/2" and rows[1][-1] == "FAIL 1/2"
    aborted = case4_result()
    aborted.runs["adaptive"]["verdict"] = "knock-it-off:r_rate"
    assert "0.25 (ko)" in summary_markdown([aborted])
    assert INCOMPLETE_NOTE in summary_markdown([aborted])
    assert "(ko)" not in summary_markdown([good])
    md = summary_markdown([good, bad])
    lines = md.strip().splitlines()
    assert len(lines) == 4 and lines[1].startswith("|--") and " 0.25 |" in lines[2]


def test_json_shape_and_round_trip():
    r = case4_result()
    data = json.loads(json.dumps(results_to_json([r])))
    run = data["cards"][0]["runs"]["adaptive"]
    assert data["cards"][0]["id"] == "airstar-case-4"
    assert run["verdict"] == "completed"
    assert set(run["metrics"]["rms_error"]) == {"p", "q", "r"}
    assert run["metrics"]["rms_error"]["p"] == pytest.approx(1.0)  # deg/s
    back = results_from_json(data)[0]
    assert back.passed and back.runs["adaptive"]["verdict"] == "completed"


def test_the_runs_are_overlaid_with_command_reference_and_windows():
    """p, q, r, attitude and surfaces; each controller's run in the same panel; the fault
    window (case 4's faults from 2 s to the end) shaded as a band."""
    import matplotlib.pyplot as plt

    r = case4_result()
    hist = {n: h.assign(fault_active=(h["t"] >= 2.0).astype(float),
                        p_ref=h["p"] * 0.5, phi=h["t"] * 0.0, theta=h["t"] * 0.0)
            for n, h in r.histories.items()}
    fig = overlay_figure(hist, "case 4")
    roll = fig.axes[0]
    labels = [line.get_label() for line in roll.get_lines()]
    assert labels == ["command", "baseline reference", "baseline", "adaptive reference",
                      "adaptive"]
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "p (deg/s)", "attitude (deg)", "q (deg/s)", "elevator (deg)", "r (deg/s)",
        "surface (deg)"]
    band = [p for p in roll.patches if p.get_facecolor()[:3] != (1.0, 1.0, 1.0)]
    assert band and band[0].get_x() == pytest.approx(2.0)  # the fault's onset
    plt.close(fig)


def test_html_png_svg_and_written_files(tmp_path):
    r = case4_result()
    png, svg = overlay_images(r.histories, "case 4", svg=True)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and b"<svg" in svg[:400]
    assert overlay_images(r.histories, "case 4", svg=True) == (png, svg)  # no time stamps
    assert overlay_images(r.histories, "case 4") == (png, None)  # the SVG on request only
    paths = write_reports([r], tmp_path)
    html = (tmp_path / "report.html").read_text()
    assert "data:image/png;base64," in html and "airstar-case-4" in html
    assert "<a href='#airstar-case-4'>airstar-case-4</a>" in html  # summary -> section
    assert "<details><summary>all metrics" in html and "adaptive/baseline rms_error" in html
    png, svg = card_plots(r)  # the figure titled with the card's id and title
    assert svg is None and "plot.svg" not in html
    assert (tmp_path / "airstar-case-4" / "plot.png").read_bytes() == png
    assert not (tmp_path / "airstar-case-4" / "plot.svg").exists()
    assert {p.name for p in paths} >= {"summary.md", "summary.csv", "results.json",
                                       "card.md", "plot.png"}
    paths = write_reports([r], tmp_path, svg=True)  # the same PNG, and its SVG
    png_svg = card_plots(r, svg=True)
    assert png_svg[0] == png and png_svg[1] is not None
    assert (tmp_path / "airstar-case-4" / "plot.svg").read_bytes() == png_svg[1]
    assert "href='airstar-case-4/plot.svg'" in (tmp_path / "report.html").read_text()
    write_reports([case4_result()], tmp_path)  # a report without SVG leaves no stale one
    assert not (tmp_path / "airstar-case-4" / "plot.svg").exists()
    csv_lines = (tmp_path / "airstar-case-4" / "card.csv").read_text().splitlines()
    assert csv_lines[0] == "metric,unit,baseline,adaptive,adaptive/baseline"


def test_golden_check_tolerances_and_junit(tmp_path, capsys):
    res_dir = tmp_path / "results"
    write_result_set(res_dir, case4_result())
    golden = tmp_path / "golden.json"
    assert main(["golden-update", str(res_dir), "--golden", str(golden)]) == 0
    assert main(["check", str(res_dir), "--golden", str(golden)]) == 0
    suite = ET.parse(res_dir / "junit.xml").getroot()
    assert suite.get("tests") == "2" and suite.get("failures") == "0"
    # Within tolerance (abs 0.05 + 5 %): passes; beyond: fails with exit 1 and a JUnit failure.
    near = tmp_path / "near"
    write_result_set(near, case4_result(adaptive_err=(1.05, 1.0, 0.2)))
    assert main(["check", str(near), "--golden", str(golden)]) == 0
    far = tmp_path / "far"
    write_result_set(far, case4_result(adaptive_err=(1.5, 1.0, 0.2)))
    capsys.readouterr()
    assert main(["check", str(far), "--golden", str(golden)]) == 1
    out = capsys.readouterr()
    assert out.out.startswith("FAIL airstar-case-4/adaptive: ")
    # an outcome, not an error: exit 1 without the "error:" of bad input (exit 2)
    assert out.err == f"harness: 1 of 2 checks fail against {golden}\n"
    failures = list(ET.parse(far / "junit.xml").getroot().iter("failure"))
    assert len(failures) == 1 and "rms_error.p: 1.5, golden 1 " in failures[0].text
    # check never rewrites the golden
    assert json.loads(golden.read_text())["cards"][0]["runs"]["adaptive"]["metrics"][
        "rms_error"]["p"] == pytest.approx(1.0)
    assert main(["check", str(far), "--golden", str(golden), "--criteria"]) == 1
    names = [tc.get("name") for tc in ET.parse(far / "junit.xml").getroot().iter("testcase")]
    assert "airstar-case-4: adaptive.rms_error.p <= 0.5 * baseline.rms_error.p" in names


def test_a_card_missing_from_the_golden_is_a_skipped_junit_case(tmp_path, capsys):
    res_dir = tmp_path / "results"
    write_result_set(res_dir, case4_result())
    golden = tmp_path / "golden.json"
    assert main(["golden-update", str(res_dir), "--golden", str(golden)]) == 0
    other = case4_result()
    other.card_id = "airstar-case-4-new"
    both = tmp_path / "both"
    write_result_set(both, case4_result(), other)
    capsys.readouterr()
    assert main(["check", str(both), "--golden", str(golden)]) == 0
    out = capsys.readouterr().out
    assert ("only in the results, not in the golden (not checked, skipped in the JUnit XML): "
            "airstar-case-4-new/baseline, airstar-case-4-new/adaptive") in out
    assert "2/2 checks pass" in out
    assert "runs: 2 in both, 2 only in the results, 0 only in the golden" in out
    suite = ET.parse(both / "junit.xml").getroot().find("testsuite")
    assert suite.get("tests") == "4" and suite.get("skipped") == "2"
    skipped = [tc for tc in suite.iter("testcase") if tc.find("skipped") is not None]
    assert {tc.get("classname") for tc in skipped} == {"golden.airstar-case-4-new"}


def test_report_and_compare_commands(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    write_result_set(a, case4_result(with_histories=False))
    write_result_set(b, case4_result(adaptive_err=(1.5, 1.0, 0.2), with_histories=False))
    assert main(["report", str(a)]) == 0
    out = capsys.readouterr().out
    assert "airstar-case-4" in out and (a / "_report" / "report.html").exists()
    assert main(["report", str(a), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["cards"][0]["id"] == "airstar-case-4"
    assert main(["compare", str(a), str(b)]) == 1  # a difference is an outcome: exit 1
    out = capsys.readouterr().out
    assert "rms_error.p" in out and "| 1.5 |" in out
    assert out.splitlines()[-1] == ("differences: 2 runs in both (1 differ in metrics), "
                                    "0 only in A, 0 only in B")
    assert main(["compare", str(a), str(b), "--exit-zero"]) == 0  # a report only
    assert main(["compare", str(a), str(a)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == ("no differences: the same 2 runs, "
                                                          "the same metrics")
    assert main(["report", str(tmp_path / "missing")]) == 2


def test_report_rebuilds_plots_from_recorded_runs(tmp_path, capsys):
    from synthetic import fly_toy

    card = load_card(REPO_ROOT / "test_cards" / "airstar" / "case2.yaml")
    runs, hists, records = {}, {}, {}
    for name, tau in (("baseline", 0.3), ("adaptive", 0.15)):
        hist, verdict, detail = fly_toy(card, tau_s=tau)
        run = record.run_dir(tmp_path, card.id, name)
        record.write_run(run, card, name, hist, verdict, detail)
        runs[name], hists[name] = run_metrics(hist, onset_times(card.faults), verdict), hist
        records[name] = record.record_sha256(run)
    write_reports([card_result(card, runs, records=records)], tmp_path)
    assert main(["report", str(tmp_path)]) == 0
    assert "airstar-case-2" in capsys.readouterr().out
    html = (tmp_path / "_report" / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 1


def test_bad_result_files_are_one_line_errors(tmp_path, capsys):
    data = results_to_json([case4_result(with_histories=False)])
    data["cards"][0]["criteria"][0]["expr"] = "adaptive.rms_error.p <= open('x')"
    results = tmp_path / "exported.json"  # a result-set JSON outside a results folder
    results.write_text(json.dumps(data))
    assert main(["report", str(results)]) == 0  # the report is written, the criterion fails
    capsys.readouterr()
    rebuilt = results_from_json(json.loads(results.read_text()))
    assert not rebuilt[0].criteria[0]["passed"]
    assert rebuilt[0].criteria[0]["detail"].startswith("not a valid criterion: call 'open'")
    results.write_text("{not json")
    assert main(["report", str(results)]) == 2
    assert "not JSON" in capsys.readouterr().err
    results.write_text(json.dumps({"cards": [{"id": "x"}]}))
    assert main(["report", str(results)]) == 2
    assert "is malformed: format: Field required" in capsys.readouterr().err
    results.write_text(json.dumps(results_to_json([case4_result(with_histories=False)])))
    golden = tmp_path / "g.json"
    golden.write_text(json.dumps({"format": "something-else", "cards": []}))
    assert main(["check", str(results), "--golden", str(golden)]) == 2
    assert "g.json is malformed: format: Input should be" in capsys.readouterr().err
    golden.write_text(json.dumps({"format": RESULTS_FORMAT, "cards": []}))
    assert main(["check", str(results), "--golden", str(golden)]) == 2
    assert "golden file has format" in capsys.readouterr().err


def test_compare_histories_tells_bit_identical_flights_from_changed_ones(tmp_path, capsys):
    """`harness compare A B --histories`: two flights of the same card are bit-identical (no
    row); a run with another law differs (its row), and a run only one set holds is named."""
    card = REPO_ROOT / "test_cards" / "examples" / "minimal.yaml"
    fly = ["run", str(card), "--transport", "in_process", "--no-telemetry", "--no-progress"]
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert main([*fly, "--results", str(a)]) == 0
    assert main([*fly, "--results", str(b)]) == 0
    assert main([*fly, "--results", str(c), "--law", "baseline=mrac", "--law", "extra=baseline"]) \
        in (0, 1)
    capsys.readouterr()
    assert main(["compare", str(a), str(b), "--histories"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == ["histories: 1 runs in both, 0 differ (bit-identical)",
                   "no differences: the same 1 runs, the same metrics and histories"]
    assert main(["compare", str(a), str(c), "--histories"]) == 1
    out = capsys.readouterr().out
    assert out.splitlines()[0] == "only in B (1 runs): example-minimal/extra"
    assert "histories: 1 runs in both, 1 differ" in out
    rows = {line.split("|")[1].strip(): line.split("|")[2:4] for line in out.splitlines()
            if line.startswith("| example-minimal/")}
    a_base, c_base = (cell.strip() for cell in rows["example-minimal/baseline"])
    assert a_base != c_base  # mrac in place of the baseline: another flight
    assert "example-minimal/extra" not in rows  # only in B: listed as such, not as a row
    assert out.splitlines()[-1] == ("differences: 1 runs in both (1 differ in metrics, 1 in "
                                    "histories), 0 only in A, 1 only in B")
    assert main(["compare", str(a / "results.json"), str(tmp_path / "x.json"),
                 "--histories"]) == 2
