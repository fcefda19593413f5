"""`harness design`: the design file, the --json summary, and one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from controllers.design import Design
from controllers.law import make_law
from harness.cli import main
from harness.core.errors import HarnessError
from harness.flight.design import load_design


@pytest.fixture(scope="module")
def design_run(tmp_path_factory):
    """A design file written by `harness design` at the AirSTAR condition."""
    out = tmp_path_factory.mktemp("design") / "design.json"
    assert main(["design", "--alt-ft", "800", "--alpha-deg", "3", "--out", str(out)]) == 0
    return out


def test_design_json_summary_and_file(tmp_path, capsys):
    design_run = tmp_path / "design.json"
    assert main(["design", "--alt-ft", "800", "--alpha-deg", "3", "--out", str(design_run),
                 "--json"]) == 0
    text = capsys.readouterr().out
    summary = json.loads(text)  # exactly one JSON object
    assert text.strip().count("\n") == 0
    # the test article's written requirements, each checked: all met at the AirSTAR condition
    reqs = summary["requirements"]
    assert {r["name"] for r in reqs} >= {
        "roll_mode_time_constant_s", "short_period_damping_min", "short_period_damping_max",
        "dutch_roll_damping", "dutch_roll_zeta_omega_rad_s", "baseline_delay_margin_s",
        "adaptive_kept_delay_margin"}
    for r in reqs:
        assert set(r) >= {"name", "value", "limit", "met"} and isinstance(r["met"], bool), r
        assert r["met"], r
    assert any(r["name"].startswith("roll_damping_drop[") for r in reqs)
    assert summary["gain_set"]["name"] == "flight" and summary["requirements_met"] is True
    modes = summary["fault_modes"]
    assert len(modes) == 3 and all(m["roll"]["damping"] < modes["nominal"]["roll"]["damping"]
                                   for k, m in modes.items() if k != "nominal")
    poles = summary["reference_model"]["poles"]
    assert len(poles) == 9 and all(len(p) == 2 and p[0] < 0.0 for p in poles)
    margins = summary["baseline"]["margins"]
    assert [m["loop"] for m in margins] == ["elevator_left", "elevator_right", "aileron_left",
                                            "aileron_right", "rudder_upper", "rudder_lower"]
    for m in margins:
        assert set(m) >= {"loop", "gain_margin_db", "phase_margin_deg", "delay_margin_s"}
    design = load_design(design_run)
    assert design.condition["alt_ft"] == 800.0 and abs(design.condition["alpha_deg"] - 3.0) < 1e-6
    assert np.allclose(sorted(np.linalg.eigvals(design.a_m).real), sorted(p[0] for p in poles))
    # a ground process can build every law from the file alone
    for name in ("baseline", "dfmrac_alr", "dfmrac", "mrac"):
        make_law(name, design)


def test_design_json_disk_margins_equal_python_control(tmp_path, capsys):
    """The structured disk margins of `harness design --json` are python-control's
    `disk_margins` of the loop broken at the plant input (all channels / all axes at once)."""
    import control

    from controllers.margins import plant_response, refined_structured_alpha

    out = tmp_path / "design.json"
    assert main(["design", "--out", str(out), "--json"]) == 0
    margins = json.loads(capsys.readouterr().out)["baseline"]["disk_margins"]
    design = load_design(out)
    loops = {"channels": (design.b, design.allocation @ design.k1),
             "axes": (design.b @ design.allocation, design.k1)}
    for key, (b, f) in loops.items():
        m = margins[key]
        sys = control.ss(design.a, b, f, np.zeros((f.shape[0], b.shape[1])))
        ws, _ = refined_structured_alpha(lambda w, b=b, f=f: f[None] @ plant_response(
            design.a, b, w))
        dm, dgm, dpm = control.disk_margins(sys, np.unique(ws))
        assert m["alpha"] == pytest.approx(dm, rel=1e-9), key
        assert m["gain_margin_db"] == pytest.approx(dgm, rel=1e-9), key
        assert m["phase_margin_deg"] == pytest.approx(dpm, rel=1e-9), key
        # a dense grid about the critical frequency finds no lower margin
        wc = m["critical_rad_s"]
        dense = control.disk_margins(sys, np.logspace(np.log10(wc) - 0.5,
                                                      np.log10(wc) + 0.5, 201))[0]
        assert dense == pytest.approx(dm, rel=1e-5), key
        assert m["unstructured_alpha"] < m["alpha"]  # the coupled bound is only a bound
        print(f"{key}: alpha {dm:.4f}, {dgm:.2f} dB, {dpm:.2f} deg at {wc:.3g} rad/s "
              f"(unstructured {m['unstructured_alpha']:.4f})")


def test_text_summary_names_gains_poles_and_margins(capsys):
    assert main(["design"]) == 0
    out = capsys.readouterr().out
    for word in ("gains K1", "reference model poles", "GM dB", "PM deg", "delay s",
                 "elevator_left", "disk margin", "dfmrac_alr", "requirements:",
                 "roll_mode_time_constant_s", "gain set 'flight'", "Cl_p +0.2"):
        assert word in out, word


def test_design_for_another_aircraft_is_refused_in_one_line(design_run, tmp_path):
    data = json.loads(design_run.read_text())
    data["aircraft"] = "b737"
    other = tmp_path / "other.json"
    other.write_text(json.dumps(data))
    with pytest.raises(HarnessError, match="design is for aircraft 'b737', not 'gtm_t2'") as exc:
        load_design(other)
    assert "\n" not in str(exc.value)
    with pytest.raises(HarnessError, match="cannot read design"):
        load_design(tmp_path / "missing.json")
    assert isinstance(Design.from_json(design_run.read_text()), Design)


def test_bad_flight_condition_is_one_line_exit_2(capsys):
    assert main(["design", "--alt-ft", "-100"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("harness: error:") and "\n" not in err


def test_adaptive_gain_options_reach_the_design_file(tmp_path, capsys):
    out = tmp_path / "robust.json"
    assert main(["design", "--gamma-scale", "0.03", "--kappa-e", "0.005", "--out", str(out)]) == 0
    d = load_design(out)
    seed = d.with_params(dfmrac=type(d.dfmrac)()).gamma_kappa2()
    scale = d.gamma_kappa2() / seed      # the flight set's c, times 0.03; the seed's ratios
    assert np.allclose(scale, scale[0]) and 0.0 < scale[0] < 0.03
    assert d.dfmrac.kappa12 == d.dfmrac.kappa22 == 0.005
    assert "common input delay margin" in capsys.readouterr().out
    assert main(["design", "--kappa-e", "0"]) == 2
