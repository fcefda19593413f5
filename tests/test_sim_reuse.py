"""One JSBSim per worker: a reset T2Sim flies bit-identical histories to a new one, also after
a run whose faults, damage, latency and gusts changed its properties (nothing leaks), with
harness or JSBSim turbulence."""

from __future__ import annotations

import tempfile

import pandas as pd
import pytest

from harness.aircraft.sim import T2Sim, reused_sim
from harness.cards.loading import parse_card
from harness.core.errors import HarnessError
from harness.flight import record
from harness.flight.card_aircraft import CardAircraft
from harness.flight.condition import prepare_condition
from harness.flight.runner import fly_unrecorded

CLEAN = """
id: reuse-clean
title: "Reuse: a doublet with a Cm_alpha change, light Dryden gusts and sensor noise"
objective: "The run a reused instance must repeat."
condition: {alt_ft: 800, alpha_deg: 3.0}
controllers:
  - {name: adaptive, law: dfmrac_alr}
duration_s: 2
inputs:
  q:
    - {kind: doublet, start_s: 0.2, width_s: 0.4, amplitude_deg_s: 5.0}
faults:
  - {kind: cm_alpha, start_s: 0.5, fraction: -0.3, method: feedback}
environment: {seed: 3, turbulence: {intensity: light, model: dryden}}
"""

DAMAGE = '  - {kind: damage, start_s: 0.3, case: "Left Wingtip(25%) Off"}\n'
DIRTY = """
id: reuse-dirty
title: "Reuse: every property a run can leave behind"
objective: "Aero changes, a stuck and a weakened surface, latency, another condition."
condition: {alt_ft: 1500, alpha_deg: 4.0}
controllers:
  - {name: baseline, law: baseline}
duration_s: 2
inputs:
  p:
    - {kind: doublet, start_s: 0.2, width_s: 0.4, amplitude_deg_s: 10.0}
faults:
  - {kind: cl_p, start_s: 0.4, increment: 0.3, method: aero}
  - {kind: cm_alpha, start_s: 0.4, fraction: -0.5, method: aero}
  - {kind: surface, start_s: 0.5, channels: [aileron_l], mode: stuck, stuck_deg: 3.0}
  - {kind: surface, start_s: 0.5, channels: [rudder_u], mode: effectiveness, effectiveness: 0.3}
  - {kind: latency, start_s: 0.3, delay_s: 0.04, channels: all}
environment: {seed: 11, turbulence: {intensity: moderate, model: dryden}}
"""


def _with_damage(text: str) -> str:
    return text.replace("faults:\n", "faults:\n" + DAMAGE)


def _fly(text: str, sim: T2Sim) -> pd.DataFrame:
    card = parse_card(text, "reuse.yaml")
    _, history = fly_unrecorded(card, prepare_condition(card), card.controllers[0], sim=sim)
    return history


def test_a_reset_instance_repeats_a_new_instance_bit_for_bit() -> None:
    jsbsim = CLEAN.replace("model: dryden", "model: jsbsim")
    cards = [_with_damage(DIRTY), CLEAN, DIRTY, jsbsim, _with_damage(CLEAN)]
    fresh = [_fly(text, T2Sim()) for text in cards]
    last = fresh[0].iloc[-1]  # the dirty run did change what a reset must undo
    assert last["fault_damage_case"] > 0 and last["fault_surfaces_failed"] == 2
    assert last["fault_latency_max_s"] > 0 and last["fault_cl_p_increment"] != 0
    sim = T2Sim()
    for text, want in [*zip(cards, fresh, strict=True), (cards[0], fresh[0])]:
        sim.reset()
        again = _fly(text, sim)
        pd.testing.assert_frame_equal(again, want, check_exact=True)
        assert record.history_sha256(again) == record.history_sha256(want)


def test_cards_fly_the_worker_instance() -> None:
    card = parse_card(CLEAN, "reuse.yaml")
    cond = prepare_condition(card)
    aircraft = CardAircraft(card, cond)
    assert aircraft.sim is reused_sim() and aircraft.sim is CardAircraft(card, cond).sim


def test_a_reset_needs_no_temporary_folder_and_names_a_missing_ic_file(tmp_path,
                                                                        monkeypatch) -> None:
    """`reset` reads its initial conditions from the package, writing nothing (a missing or
    full temporary folder does not matter); without that file it is one HarnessError, not
    JSBSim's abort of the process."""
    from harness.aircraft import sim as sim_module

    sim = T2Sim()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "missing"))
    sim.reset()
    monkeypatch.setattr(sim_module, "AS_LOADED_IC", tmp_path / "gone.xml")
    with pytest.raises(HarnessError, match=r"initial conditions file .*gone\.xml is missing"):
        sim.reset()


def test_the_trims_instance_flies_the_first_run_as_a_new_one_would(tmp_path) -> None:
    """A condition's trim hands its JSBSim to the next thread's first `reused_sim` (one load
    saved): that instance, which trimmed, linearized and measured the feedback derivatives,
    flies the card bit for bit as a new instance does. Only the repo's model at 200 Hz with no
    output directive is taken."""
    import threading

    from harness.aircraft import sim as sim_module
    from harness.flight import design_cache

    card = parse_card(_with_damage(CLEAN), "reuse.yaml")
    want = _fly(_with_damage(CLEAN), T2Sim())
    design_cache.clear()
    sim_module._handed.clear()
    prepare_condition(card)  # computed (and cached: the run below does not trim again)
    (handed,) = sim_module._handed
    got: dict[str, object] = {}

    def first_run() -> None:  # a new thread: its first reused_sim takes the trim's instance
        got["sim"] = reused_sim()
        got["history"] = _fly(_with_damage(CLEAN), got["sim"])

    worker = threading.Thread(target=first_run)
    worker.start()
    worker.join()
    assert got["sim"] is handed and not sim_module._handed
    pd.testing.assert_frame_equal(got["history"], want, check_exact=True)
    directive = tmp_path / "output.xml"
    directive.write_text(f'<output name="{tmp_path / "out.csv"}" type="CSV" rate="10">'
                         '<property>velocities/vc-kts</property></output>')
    other = T2Sim()
    assert other.add_output(directive)
    sim_module.hand_over(other)
    assert not sim_module._handed
