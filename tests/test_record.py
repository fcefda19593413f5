"""Recording: Parquet + manifest, hashes; the Card API driving a toy loop like the runner."""

import json

import numpy as np
import pytest
from synthetic import fly_toy

from harness.cards.loading import load_card, parse_card
from harness.core.errors import HarnessError
from harness.core.paths import REPO_ROOT
from harness.flight import record
from harness.flight.plan import compile_card

CASE3 = REPO_ROOT / "test_cards" / "airstar" / "case3.yaml"


def with_harness_dryden(card):
    """The card with its turbulence on the harness's Dryden model (the toy has no JSBSim)."""
    env = card.environment
    turb = env.turbulence.model_copy(update={"model": "dryden"})
    return card.model_copy(update={"environment": env.model_copy(update={"turbulence": turb})})


def test_same_card_and_seed_give_identical_manifests(tmp_path):
    card = with_harness_dryden(load_card(CASE3))  # latency steps, turbulence, sensor noise
    assert compile_card(card, 0.005, 50.0, 244.0, 2.09).gusts is not None
    manifests = []
    for out in ("a", "b"):
        hist, verdict, detail = fly_toy(card)
        assert verdict == "completed"
        folder = record.run_dir(tmp_path / out, card.id, "adaptive")
        path = record.write_run(folder, card, "adaptive", hist, verdict, detail)
        manifests.append(path.read_text())
    assert manifests[0] == manifests[1]
    m = json.loads(manifests[0])
    assert m["card_id"] == "airstar-case-3" and m["seed"] == 4803
    assert m["card_sha256"] == card.sha256 and m["controller"]["law"] == "dfmrac_alr"
    assert m["frames"] == 6800 and {"python", "numpy", "pandas"} <= set(m["versions"])
    manifest, hist = record.read_run(record.run_dir(tmp_path / "a", card.id, "adaptive"))
    assert record.history_sha256(hist) == manifest["history_sha256"]


def test_seed_changes_the_history(tmp_path):
    card = with_harness_dryden(load_card(CASE3))
    text = CASE3.read_text().replace("seed: 4803", "seed: 4804")
    other = with_harness_dryden(parse_card(text, "other.yaml", CASE3.parent))
    h1, _, _ = fly_toy(card)
    h2, _, _ = fly_toy(other)
    assert record.history_sha256(h1) != record.history_sha256(h2)
    assert np.array_equal(h1["p_cmd"], h2["p_cmd"])  # only the random streams differ


def test_knock_it_off_ends_the_run_at_the_right_time_and_keeps_the_data(tmp_path):
    text = (REPO_ROOT / "test_cards" / "examples" / "minimal.yaml").read_text()
    text = text.replace("duration_s: 10", "duration_s: 10\nlimits: {bank_deg: 30}")
    text = text.replace("  q:\n    - {kind: doublet, start_s: 2.0, width_s: 1.0, amplitude_deg_s:"
                        " 5.0}", "  p:\n    - {kind: pulse, start_s: 1.0, width_s: 8.0,"
                        " amplitude_deg_s: 20.0}")
    card = parse_card(text, "koi.yaml")
    card = card.model_copy(update={"environment": card.environment.model_copy(update={
        "sensors": card.environment.sensors.model_copy(update={"noise_scale": 0.0})})})
    hist, verdict, detail = fly_toy(card, tau_s=0.2)
    assert verdict == "knock-it-off:bank" and "bank" in detail
    # Toy roll: p = 20 deg/s (1 - exp(-(t - 1)/0.2)); bank 30 deg near t = 1 + 1.5 + 0.2
    t_koi = hist["t"].iloc[-1]
    assert t_koi == pytest.approx(2.7, abs=0.02)
    assert len(hist) == round(t_koi / 0.005) + 1  # every frame up to the verdict is kept
    path = record.write_run(record.run_dir(tmp_path, card.id, "baseline"), card, "baseline", hist,
                            verdict, detail)
    m = json.loads(path.read_text())
    assert m["verdict"] == "knock-it-off:bank" and m["flown_s"] == pytest.approx(t_koi)


def test_tampered_history_detected(tmp_path):
    card = load_card(CASE3)
    hist, verdict, _ = fly_toy(card)
    folder = record.run_dir(tmp_path, card.id, "baseline")
    record.write_run(folder, card, "baseline", hist.iloc[:100], verdict)
    hist.iloc[:99].to_parquet(folder / record.HISTORY_FILE, index=False)
    with pytest.raises(HarnessError, match="does not match its manifest hash"):
        record.read_run(folder)
    with pytest.raises(HarnessError, match="has no controller"):
        record.write_run(tmp_path, card, "mrac", hist, verdict)
