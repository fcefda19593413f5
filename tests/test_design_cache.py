"""The design cache: one design per content (model files, condition, design, law, gains), the
same numbers as computing it, never a stale or shared value."""

from __future__ import annotations

import copy
import math
import shutil

import numpy as np
import pytest

from controllers.design import Design, DFMRACParams, with_margins
from harness.cards.card import ControllerSpec
from harness.cards.loading import parse_card
from harness.core.paths import AIRCRAFT_ROOT, T2_MODEL_NAME
from harness.flight import design_cache
from harness.flight.condition import _prepare_condition, controller_design, prepare_condition

CARD = """
id: cache-test
title: "Design cache"
objective: "Two cards at one condition share a design."
condition: {alt_ft: 800, alpha_deg: 3.0}
controllers:
  - {name: adaptive, law: dfmrac_alr}
duration_s: 1
environment: {seed: 1}
"""


def _card(alt_ft: float = 800.0):
    return parse_card(CARD.replace("alt_ft: 800", f"alt_ft: {alt_ft:g}"), "cache.yaml")


def test_a_condition_is_designed_once_and_equals_the_uncached_design() -> None:
    design_cache.clear()
    first = prepare_condition(_card())
    again = prepare_condition(_card())  # another card object, the same content
    assert design_cache.stats == {"hits": 1, "misses": 1}
    direct = _prepare_condition(_card())
    for cond in (first, again):
        assert cond.trim == direct.trim and cond.cm_alpha == direct.cm_alpha
        assert cond.design == direct.design  # bit for bit: nested lists of floats
    prepare_condition(_card(900.0))
    assert design_cache.stats["misses"] == 2


def test_the_run_path_design_has_no_margins_and_harness_design_adds_them() -> None:
    cond = prepare_condition(_card())
    design = Design.from_dict(cond.design)
    assert design.margins == () and design.disk_margins == {}
    full = with_margins(design)
    assert len(full.margins) == len(design.channels) and set(full.disk_margins) == {
        "channels", "axes"}
    assert np.array_equal(full.k1, design.k1)


def test_gain_set_and_design_are_in_the_key_and_gains_are_not() -> None:
    """Card gains travel as the law's parameters, so they share the design of their gain set."""
    cond = prepare_condition(_card())
    design_cache.clear()
    plain = controller_design(cond, ControllerSpec(name="a", law="dfmrac_alr"))
    tuned = controller_design(cond, ControllerSpec(name="b", law="dfmrac_alr",
                                                   gains={"kappa_m": 2.0}))
    seed = controller_design(cond, ControllerSpec(name="c", law="dfmrac_alr",
                                                  gain_set="seed-gtm"))
    assert design_cache.stats == {"hits": 1, "misses": 2}
    assert plain == tuned and plain["gain_set"] == "flight"
    assert seed["gain_set"] == "seed-gtm"
    assert seed["dfmrac"]["kappa_m"] == DFMRACParams().kappa_m


def test_values_are_copies() -> None:
    cond = prepare_condition(_card())
    spec = ControllerSpec(name="a", law="baseline")
    got = controller_design(cond, spec)
    got["k1"][0][0] = math.nan
    assert not math.isnan(controller_design(cond, spec)["k1"][0][0])


def test_an_edited_model_file_is_another_key(tmp_path) -> None:
    model = tmp_path / T2_MODEL_NAME
    shutil.copytree(AIRCRAFT_ROOT / T2_MODEL_NAME, model)
    before = design_cache.model_digest(model)
    assert design_cache.model_digest(AIRCRAFT_ROOT / T2_MODEL_NAME) == before
    params = model / "t2_params.json"
    params.write_text(params.read_text() + " ")
    assert design_cache.model_digest(model) != before


def test_keys_are_canonical_and_refuse_what_they_cannot_spell() -> None:
    a = design_cache.content_key("k", {"x": (1.0, 2), "y": {"b": np.float64(1.5), "a": None}})
    b = design_cache.content_key("k", {"y": {"a": None, "b": 1.5}, "x": [1.0, 2]})
    assert a == b
    assert design_cache.content_key("k", {"x": math.nan}) != design_cache.content_key(
        "k", {"x": math.inf})
    assert design_cache.content_key("k", {"x": 1.0}) != design_cache.content_key("j", {"x": 1.0})
    with pytest.raises(TypeError, match="cannot key"):
        design_cache.content_key("k", {"x": object()})


def test_a_remembered_key_is_the_key_computed_afresh() -> None:
    """content_key remembers a key by the inputs' pickle: what it remembers is what the
    canonical form gives, and inputs changed in place (the sign of a zero, the last bit, a
    new entry) are a new key, never the remembered one."""
    design_cache.clear()
    inputs = {"design": {"A": [[1.0, -0.0], [2.5, 3.0]]}, "gain_set": "airstar"}
    first = design_cache.content_key("k", inputs)
    assert design_cache.content_key("k", inputs) == first  # remembered
    design_cache.clear()
    assert design_cache.content_key("k", copy.deepcopy(inputs)) == first  # computed afresh
    seen = {first}
    for change in (lambda d: d["design"]["A"][0].__setitem__(1, 0.0),
                   lambda d: d["design"]["A"][1].__setitem__(0, math.nextafter(2.5, 3.0)),
                   lambda d: d.__setitem__("channels", "seed")):
        change(inputs)
        key = design_cache.content_key("k", inputs)
        assert key not in seen
        seen.add(key)
