"""`harness trim` / `harness linearize`: JSON contract and one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

MODE_NAMES = {"short period", "phugoid", "dutch roll", "roll", "spiral"}


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.cli", *args], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("verb", ["trim", "linearize"])
def test_json_is_one_object_with_the_contract_keys(verb: str) -> None:
    r = run(verb, "--alt-ft", "800", "--alpha-deg", "3", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)  # exactly one JSON object on stdout
    assert {"trim", "states", "inputs", "A", "B", "modes"} <= set(out)
    for key in ("airspeed_ft_s", "alpha_deg", "theta_deg", "elevator_deg", "throttle"):
        assert key in out["trim"]
    assert out["states"] == ["u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "h"]
    assert len(out["A"]) == 10 and len(out["B"][0]) == len(out["inputs"])
    assert {m["name"] for m in out["modes"]} == MODE_NAMES
    for m in out["modes"]:
        assert ("freq_hz" in m and "damping" in m) or "time_constant_s" in m


def test_text_output_has_trim_matrices_and_modes() -> None:
    r = run("linearize", "--alt-ft", "800", "--alpha-deg", "3")
    assert r.returncode == 0, r.stderr
    for word in ("airspeed", "elevator", "A (rows", "B (rows", "short period", "spiral"):
        assert word in r.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--alt-ft", "800", "--alpha-deg", "40"], "outside the trimmable range"),
        (["--alt-ft", "800", "--alpha-deg", "90"], "outside the trimmable range"),
        (["--alt-ft", "-10", "--alpha-deg", "3"], "altitude must be >= 0"),
        (["--alt-ft", "800", "--alpha-deg", "3", "--aircraft-dir", "/no/such"], "unknown aircraft"),
        (["--alt-ft", "800", "--airspeed-ft-s", "50"], "no straight-and-level trim"),
        (["--alt-ft", "800", "--alpha-deg", "3", "--damage", "7"], "unknown damage case"),
        (["--alt-ft", "800"], "required"),
        (["--alt-ft", "high", "--alpha-deg", "3"], "invalid float"),
    ],
)
def test_bad_input_gives_one_line_and_exit_2(args: list[str], message: str) -> None:
    r = run("trim", *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
