"""Hostile input (issue 13, input side): every class ends with one line ``harness: error: ...``
naming what is wrong and the documented exit code, never a traceback.

Classes: non-finite and absurd numbers in cards and trace CSVs; gains outside the law's own
conditions; malformed JSON files (result sets, goldens, designs, manifests, law factories);
names that would collide with the file system; deep, large and alias-bombed YAML; strict
numbers on the command line; a pass criterion that cannot be evaluated.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import yaml

from harness.cli import main
from harness.core.inputfiles import MAX_DEPTH, MAX_YAML_BYTES, MAX_YAML_NODES
from harness.core.paths import REPO_ROOT
from harness.results.report_folder import write_reports
from harness.results.result_set import GOLDEN_FORMAT, RESULTS_FORMAT, CardResult

CARDS = REPO_ROOT / "test_cards"
MINIMAL = yaml.safe_load((CARDS / "examples" / "minimal.yaml").read_text())


def one_error_line(capsys, *, exit_code: int, code: int) -> str:
    """The single stderr line of a failed command, after checking its exit code."""
    assert code == exit_code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("harness: error: ") or ": error: " in err[0], err[0]
    assert "Traceback" not in err[0]
    return err[0]


def write_card(tmp_path, data: dict | str, name: str = "card.yaml"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def with_input(pti: dict) -> dict:
    return {**MINIMAL, "inputs": {"q": [pti]}}


DOUBLET = {"kind": "doublet", "start_s": 2.0, "width_s": 1.0, "amplitude_deg_s": 5.0}
SINE = {"kind": "sine", "start_s": 1.0, "duration_s": 2.0, "frequency_hz": 1.0,
        "amplitude_deg_s": 5.0}


# ----- 1. non-finite and physically absurd numbers ---------------------------------------

@pytest.mark.parametrize("card, field, expected", [
    (with_input({**DOUBLET, "amplitude_deg_s": float("nan")}), "inputs.q[0].amplitude_deg_s",
     "finite number"),
    (with_input({**DOUBLET, "amplitude_deg_s": float("inf")}), "inputs.q[0].amplitude_deg_s",
     "finite number"),
    (with_input({**DOUBLET, "amplitude_deg_s": -float("inf")}), "inputs.q[0].amplitude_deg_s",
     "finite number"),
    (with_input({**DOUBLET, "amplitude_deg_s": 1e308}), "inputs.q[0].amplitude_deg_s",
     "less than or equal to 360"),
    (with_input({**SINE, "frequency_hz": float("nan")}), "inputs.q[0].frequency_hz",
     "finite number"),
    (with_input({**SINE, "frequency_hz": 1e308}), "inputs.q[0].frequency_hz",
     "less than or equal to 100"),
    (with_input({**DOUBLET, "width_s": float("inf")}), "inputs.q[0].width_s", "finite number"),
    ({**MINIMAL, "duration_s": float("nan")}, "duration_s", "finite number"),
    ({**MINIMAL, "limits": {"alpha_deg": {"min": -float("inf"), "max": 10.0}}},
     "limits.alpha_deg.min", "finite number"),
    ({**MINIMAL, "faults": [{"kind": "latency", "start_s": 1.0, "delay_s": float("nan")}]},
     "faults[0].delay_s", "finite number"),
], ids=["amp-nan", "amp-inf", "amp-minus-inf", "amp-1e308", "freq-nan", "freq-1e308",
        "width-inf", "duration-nan", "limit-inf", "latency-nan"])
def test_non_finite_and_absurd_numbers_fail_validation(tmp_path, capsys, card, field, expected):
    path = write_card(tmp_path, card)
    line = one_error_line(capsys, exit_code=2, code=main(["validate", str(path)]))
    assert f"{path}:" in line and f": {field}: " in line and expected in line, line


@pytest.mark.parametrize("csv_text, expected", [
    ("t_s,rate_deg_s\n0,1\nnan,2\n2,0\n", "non-finite value"),
    ("t_s,rate_deg_s\n0,1\n1,inf\n2,0\n", "non-finite value"),
    ("t_s,rate_deg_s\n0,1\n1,1e308\n2,0\n", "beyond +-360 deg/s"),
    ("t_s,rate_deg_s\n0,1\n1e308,2\n", "end by 600 s"),
    ("t_s,rate_deg_s\n0,1\n1,\x00\n", "non-numeric value"),
    ("t_s,rate_deg_s\n0,1\n1,\udcff\n", "not UTF-8 text"),
], ids=["time-nan", "value-inf", "value-1e308", "time-1e308", "nul-byte", "binary"])
def test_hostile_trace_csv_fails_validation(tmp_path, capsys, csv_text, expected):
    (tmp_path / "trace.csv").write_bytes(csv_text.encode("utf-8", "surrogateescape"))
    path = write_card(tmp_path, with_input({"kind": "trace", "start_s": 1.0,
                                            "file": "trace.csv"}))
    line = one_error_line(capsys, exit_code=2, code=main(["validate", str(path)]))
    assert ": inputs.q[0]: " in line and expected in line, line


def test_card_schema_declares_the_ranges():
    from harness.cards.loading import card_json_schema

    defs = card_json_schema()["$defs"]
    amp = defs["Doublet"]["properties"]["amplitude_deg_s"]
    assert (amp["minimum"], amp["maximum"]) == (-360.0, 360.0)
    assert defs["Sine"]["properties"]["frequency_hz"]["maximum"] == 100.0
    assert defs["ControllerSpec"]["properties"]["name"]["maxLength"] == 64


# ----- 5. gains against the law's own conditions ------------------------------------------

@pytest.mark.parametrize("law, gains, expected", [
    ("dfmrac_alr", {"kappa_m": -1.0}, "kappa_m = -1.0 must be >= 0 (eq 111)"),
    ("dfmrac_alr", {"kappa_m": float("nan")}, "finite number"),
    ("dfmrac_alr", {"omega1": 1.5}, "violates eq 77"),
    ("dfmrac_alr", {"tau_s": 0.0013}, "not a whole number (>= 1) of frames"),
    ("dfmrac_alr", {"gamma_kappa2": [1.0, 2.0]}, "Gamma_kappa2 has 2 entries, expected 6"),
    ("dfmrac", {"kappa12": 0.0}, "kappa for Xi_11 must be > 0"),
    ("mrac", {"gamma": -10.0}, "gamma must be > 0"),
    ("mrac", {"sigma": 1e300}, "less than or equal to 1000000"),
])
def test_gains_outside_the_laws_conditions_fail_validation(tmp_path, capsys, law, gains,
                                                           expected):
    card = {**MINIMAL, "controllers": [{"name": "adaptive", "law": law, "gains": gains}]}
    path = write_card(tmp_path, card)
    line = one_error_line(capsys, exit_code=2, code=main(["validate", str(path)]))
    assert ": controllers[0]" in line and expected in line, line


# ----- 7. JSON files: one bounded loader with a schema per format --------------------------

@pytest.fixture(scope="module")
def design_file(tmp_path_factory):
    """A real design (harness design at the AirSTAR condition)."""
    path = tmp_path_factory.mktemp("design") / "design.json"
    assert main(["design", "--alt-ft", "800", "--alpha-deg", "3", "--out", str(path)]) == 0
    return path


DEEP_JSON = "[" * 100_000 + "]" * 100_000


@pytest.mark.parametrize("content, expected", [
    (b"\x89PNG\r\n\x1a\n\x00\xff binary", "is not UTF-8 text"),
    (DEEP_JSON.encode(), f"nested deeper than {MAX_DEPTH} levels"),
    (b'{"format": "airstar-harness-results/1", "cards": "x"}', "malformed: cards:"),
    (b'{"format": "airstar-harness-results/1", "cards": [{"id": "a", "runs": '
     b'{"b": {"verdict": "completed", "metrics": {"x": NaN}}}}]}', "non-finite number NaN"),
    (b'{"format": "airstar-harness-results/1", "cards": [{"id": "results.json", "runs": {}}]}',
     "card id 'results.json'"),
    (b"[1, 2]", "malformed"),
], ids=["binary", "deep", "wrong-shape", "nan", "colliding-id", "a-list"])
@pytest.mark.parametrize("command", ["report", "check", "compare"])
def test_hostile_result_sets(tmp_path, capsys, content, expected, command):
    (tmp_path / "results.json").write_bytes(content)
    good = tmp_path / "good"
    write_reports([], good)
    argv = {"report": ["report", str(tmp_path)],
            "check": ["check", str(good), "--golden", str(tmp_path / "results.json")],
            "compare": ["compare", str(good), str(tmp_path)]}[command]
    line = one_error_line(capsys, exit_code=2, code=main(argv))
    assert "results.json" in line and expected in line, line


def test_golden_with_a_bad_tolerance(tmp_path, capsys):
    good = tmp_path / "good"
    write_reports([], good)
    golden = tmp_path / "golden.json"
    golden.write_text(json.dumps({"format": GOLDEN_FORMAT, "cards": [],
                                  "tolerances": {"default": {"rel": "five"}}}))
    line = one_error_line(capsys, exit_code=2,
                          code=main(["check", str(good), "--golden", str(golden)]))
    assert "golden.json is malformed: tolerances.default.rel" in line


@pytest.mark.parametrize("mutate, law, expected", [
    (lambda d: b"\x00\x01\xfe binary", "dfmrac_alr", "is not UTF-8 text"),
    (lambda d: DEEP_JSON.encode(), "dfmrac_alr", "nested deeper than"),
    (lambda d: {**d, "dfmrac": None}, "dfmrac_alr", "design field 'dfmrac' is malformed"),
    (lambda d: {**d, "k1": [[float("nan")]]}, "baseline", "design field 'k1' is malformed"),
    (lambda d: {**d, "dfmrac": {**d["dfmrac"], "kappa_m": -1}}, "dfmrac_alr",
     "kappa_m = -1 must be >= 0 (eq 111)"),
    (lambda d: {**d, "mixing": [row[:-1] for row in d["mixing"]]}, "dfmrac_alr",
     "design field 'mixing' has shape"),
    (lambda d: {**d, "trim_surfaces": d["trim_surfaces"][:-1]}, "baseline",
     "design field 'trim_surfaces' has shape"),
    (lambda d: d, "os:getcwd", "control law 'os:getcwd' failed to build: TypeError"),
    (lambda d: d, "builtins:repr", "its factory returned str, not a ControlLaw"),
    (lambda d: d, "x" * 300, "bad control law name"),
    (lambda d: d, "os;rm", "bad control law name"),
], ids=["binary", "deep", "dfmrac-null", "nan-array", "kappa-m", "mixing-shape",
        "trim-shape", "os-getcwd", "not-a-law", "long-name", "bad-name"])
def test_hostile_designs_and_laws_for_the_ground_process(tmp_path, capsys, design_file,
                                                         mutate, law, expected):
    data = mutate(json.loads(design_file.read_text()))
    path = tmp_path / "design.json"
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(json.dumps(data))
    argv = ["ground", "--law", law, "--design", str(path), "--listen", "udp:127.0.0.1:0"]
    line = one_error_line(capsys, exit_code=2, code=main(argv))
    assert expected in line, line


def test_garbled_manifest_is_one_line(tmp_path, capsys):
    from harness.flight.record import MANIFEST_FILE

    card = load_minimal()
    result = CardResult(card.id, card.title, {"baseline": {"verdict": "completed"}})
    write_reports([result], tmp_path)
    run = tmp_path / card.id / "baseline"
    run.mkdir(parents=True)
    (run / MANIFEST_FILE).write_text(DEEP_JSON)
    line = one_error_line(capsys, exit_code=2, code=main(["report", str(tmp_path)]))
    assert "manifest" in line and "nested deeper than" in line, line


def load_minimal():
    from harness.cards.loading import load_card

    return load_card(CARDS / "examples" / "minimal.yaml")


# ----- 8. names that collide with the file system ----------------------------------------

@pytest.mark.parametrize("card, field, expected", [
    ({**MINIMAL, "id": "a" * 300}, "id", "card id 'aaaa"),
    ({**MINIMAL, "id": "results.json"}, "id", "card id 'results.json'"),
    ({**MINIMAL, "id": "../escape"}, "id", "card id '../escape'"),
    ({**MINIMAL, "id": "_report"}, "id", "card id '_report'"),
    ({**MINIMAL, "controllers": [{"name": "b" * 300, "law": "baseline"}]},
     "controllers[0].name", "controller name 'bbbb"),
    ({**MINIMAL, "controllers": [{"name": "manifest.json", "law": "baseline"}]},
     "controllers[0].name", "controller name 'manifest.json'"),
], ids=["long-id", "results-json", "path", "report-folder", "long-name", "file-name"])
def test_names_are_bounded_slugs(tmp_path, capsys, card, field, expected):
    path = write_card(tmp_path, card)
    line = one_error_line(capsys, exit_code=2, code=main(["validate", str(path)]))
    assert f": {field}: {expected}" in line and "at most 64 characters" in line, line


def test_no_card_id_overwrites_a_report(tmp_path):
    card = load_minimal()
    runs = {"baseline": {"verdict": "completed", "rms_error": {"p": 1.0}}}
    results = [CardResult(cid, card.title, runs) for cid in ("summary", "report", "x")]
    written = write_reports(results, tmp_path)
    assert len(set(written)) == len(written)  # no file written twice
    assert (tmp_path / "summary.md").read_text().startswith("# Flight test results")
    assert (tmp_path / "summary" / "card.md").read_text().startswith("## summary")
    assert json.loads((tmp_path / "results.json").read_text())["format"] == \
        RESULTS_FORMAT


# ----- 9. deep, large and alias-bombed YAML ---------------------------------------------

BILLION_LAUGHS = "a: &a ['lol','lol','lol','lol','lol','lol','lol','lol','lol']\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join([f'*{chr(97 + i)}'] * 9)}]\n" for i in range(8))


@pytest.mark.parametrize("text, expected", [
    ("a: " + "[" * 1000 + "]" * 1000 + "\n", f"refused: nested deeper than {MAX_DEPTH} levels"),
    ("x:\n" + "".join("  " * (i + 1) + f"k{i}:\n" for i in range(200)),
     f"refused: nested deeper than {MAX_DEPTH} levels"),
    (BILLION_LAUGHS, f"refused: more than {MAX_YAML_NODES:,} nodes with its aliases expanded"),
    ("# padding\n" * (MAX_YAML_BYTES // 10 + 1), "larger than the limit of 1 MiB"),
], ids=["deep-flow", "deep-block", "billion-laughs", "over-1MiB"])
def test_deep_large_and_aliased_yaml(tmp_path, capsys, text, expected):
    path = write_card(tmp_path, text)
    line = one_error_line(capsys, exit_code=2, code=main(["validate", str(path)]))
    assert line.startswith(f"harness: error: {path}") and expected in line, line


def test_a_campaign_file_has_the_same_caps(tmp_path, capsys):
    path = tmp_path / "campaign.yaml"
    path.write_text(BILLION_LAUGHS)
    argv = ["campaign", str(CARDS / "examples" / "short_doublet.yaml"), "--monte-carlo", "1",
            "--seed", "1", "--dispersions", str(path), "--out", str(tmp_path / "c")]
    line = one_error_line(capsys, exit_code=2, code=main(argv))
    assert "campaign.yaml:" in line and "refused: more than" in line, line


def test_endless_files_are_refused_before_they_are_read(tmp_path, capsys):
    """/dev/zero never ends: it is a device, refused without reading a byte (issue 24)."""
    card = tmp_path / "zero.yaml"
    card.symlink_to("/dev/zero")
    line = one_error_line(capsys, exit_code=2, code=main(["validate", str(card)]))
    assert "zero.yaml is a character device, not a regular file; refused" in line
    (tmp_path / "trace.csv").symlink_to("/dev/zero")
    path = write_card(tmp_path, with_input({"kind": "trace", "start_s": 1.0,
                                            "file": "trace.csv"}))
    line = one_error_line(capsys, exit_code=2, code=main(["validate", str(path)]))
    assert "trace.csv is a character device, not a regular file; refused" in line
    results = tmp_path / "results"
    results.mkdir()
    (results / "results.json").symlink_to("/dev/zero")
    line = one_error_line(capsys, exit_code=2, code=main(["report", str(results)]))
    assert "results.json is a character device, not a regular file; refused" in line


def test_yaml_uses_the_c_loader_where_present():
    from harness.core import inputfiles

    if yaml.__with_libyaml__:
        assert inputfiles.SafeLoader is yaml.CSafeLoader


# ----- Also: strict numbers on the command line, criteria that cannot be evaluated ---------

@pytest.mark.parametrize("port", [" 5000", "1_000", "\uff15\uff10\uff10\uff10", "+5000", "0x10",
                                  "99999", ""])
def test_listen_port_is_ascii_digits(capsys, design_file, port):
    argv = ["ground", "--law", "baseline", "--design", str(design_file),
            "--listen", f"udp:127.0.0.1:{port}"]
    line = one_error_line(capsys, exit_code=2, code=main(argv))
    assert "bad UDP endpoint" in line


@pytest.mark.parametrize("argv", [
    ["campaign", "x.yaml", "--monte-carlo", "1", "--seed", "1", "--workers", "0"],
    ["campaign", "x.yaml", "--monte-carlo", "1", "--seed", "1", "--workers", "-2"],
    ["run", "x.yaml", "--jobs", "0"],
    ["run", "x.yaml", "--jobs", "1_0"],
])
def test_worker_and_job_counts_must_be_positive(capsys, argv):
    line = one_error_line(capsys, exit_code=2, code=_exit_code(argv))
    assert "expected a whole number >= 1" in line


def _exit_code(argv) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's usage errors
        return int(exc.code)


def test_a_criterion_dividing_by_zero_fails_the_run(tmp_path):
    """The real CLI: the run is recorded, the criterion's error named, exit 1."""
    card = {**MINIMAL, "id": "div-zero", "duration_s": 2.0,
            "inputs": {"q": [{**DOUBLET, "start_s": 0.5, "width_s": 0.5}]},
            "pass_criteria": [{"expr": "baseline.rms_error.q / (baseline.flown_s - "
                                       "baseline.flown_s) < 1", "why": "hostile"}]}
    path = write_card(tmp_path, card)
    out = tmp_path / "results"
    proc = subprocess.run([sys.executable, "-m", "harness.cli", "run", str(path), "--results",
                           str(out), "--transport", "in_process"], capture_output=True,
                          text=True, cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    err = proc.stderr.strip().splitlines()
    assert err == ["harness: error: 1 pass criteria could not be evaluated: div-zero: "
                   "baseline.rms_error.q / (baseline.flown_s - baseline.flown_s) < 1 "
                   "(division by zero)"], err
    saved = json.loads((out / "results.json").read_text())["cards"][0]
    assert saved["runs"]["baseline"]["verdict"] == "completed"
    assert saved["criteria"][0]["error"] == "division by zero"
