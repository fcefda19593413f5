"""A suite's kept grounds (harness.ground.process.GroundSlot, `harness ground
--runs-from-stdin`): one ground process serves a job slot's runs one after another, each
run's law, design and declaration its own; the histories are those of a ground per run."""

from __future__ import annotations

import pytest

from harness.campaigns.suite import fly_card
from harness.cards.loading import load_card
from harness.core.errors import HarnessError
from harness.core.paths import REPO_ROOT
from harness.flight import record
from harness.flight.control_link import ControlLink, LinkOptions
from harness.ground.kept import GroundSlot

SHORT = REPO_ROOT / "test_cards" / "examples" / "short_doublet.yaml"


@pytest.fixture(scope="module")
def short_card():
    return load_card(SHORT)


def _histories(results, card) -> dict:
    return {spec.name: record.read_run(record.run_dir(results, card.id, spec.name))[1]
            for spec in card.controllers}


def test_a_kept_ground_flies_two_laws_as_grounds_started_per_run(short_card, tmp_path):
    with GroundSlot("under test") as slot:
        kept = fly_card(short_card, tmp_path / "kept", telemetry=None, kept_ground=slot)
        pid = slot.ground.pid
        again = fly_card(short_card, tmp_path / "again", telemetry=None, kept_ground=slot)
        assert slot.ground.pid == pid  # four runs, two laws, one ground process
    fresh = fly_card(short_card, tmp_path / "fresh", telemetry=None)
    for result in (kept, again, fresh):
        assert all(r["verdict"] == "completed" for r in result.runs.values()), result.runs
    a, b, c = (_histories(tmp_path / d, short_card) for d in ("kept", "again", "fresh"))
    assert set(a) == {"baseline", "adaptive"}
    for name in a:
        assert a[name].equals(c[name]), name  # bit-identical, NaN where NaN
        assert b[name].equals(c[name]), name


def test_a_kept_ground_hosting_another_law_or_design_is_refused_in_one_line(tmp_path):
    from harness.aircraft.trim import trim
    from harness.bench.link import t2_design
    from harness.core import jsonio

    design = tmp_path / "design.json"
    design.write_text(jsonio.dumps(t2_design(trim(800.0, alpha_deg=3.0))))
    other = tmp_path / "other.json"
    other.write_text(design.read_text() + "\n")  # the same numbers, another file
    with GroundSlot() as slot:
        address = slot.load("baseline", design, {}, None)
        options = LinkOptions(transport="udp", attach=address, telemetry=None)
        with pytest.raises(HarnessError) as err:
            ControlLink("dfmrac_alr", design, 0.005, options).open()
        assert str(err.value) == ("the ground hosts law 'baseline', not the run's "
                                  "'dfmrac_alr'; not flown")
        slot.load("baseline", other, {}, None)
        with pytest.raises(HarnessError, match=r"^the ground hosts .*another design.*not flown$"):
            ControlLink("baseline", design, 0.005, options).open()
        with pytest.raises(HarnessError) as err:
            slot.load("baseline", tmp_path / "missing.json", {}, None)
        assert str(err.value).startswith("kept ground process (pid ")
        assert "missing.json" in str(err.value) and "\n" not in str(err.value)


def test_a_kept_ground_that_dies_mid_suite_ends_that_run_in_one_line_and_the_next_flies(
        short_card, tmp_path):
    card = short_card.with_laws({"dying": "tests.kept_ground_laws:dies"})
    with GroundSlot("under test") as slot:
        died = fly_card(card, tmp_path / "died", telemetry=None, kept_ground=slot)
        dead_pid = slot.ground.pid
        after = fly_card(short_card, tmp_path / "after", telemetry=None, kept_ground=slot)
        assert slot.ground.pid != dead_pid  # the slot started a new ground for the next run
    assert {name: r["verdict"] for name, r in died.runs.items()} == {
        "baseline": "completed", "adaptive": "completed", "dying": "link-lost"}
    assert all(r["verdict"] == "completed" for r in after.runs.values())
    manifest, history = record.read_run(record.run_dir(tmp_path / "died", card.id, "dying"))
    detail = manifest["verdict_detail"]
    assert "\n" not in detail
    assert f"kept ground process under test (pid {dead_pid}) exited with code -9" in detail
    assert history["t"].iloc[-1] == pytest.approx(0.495)  # every frame before the death
