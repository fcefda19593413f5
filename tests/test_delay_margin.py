"""Delay-margin sweep: the bisection on a known threshold, the probe card, and on the T2."""

from __future__ import annotations

import pytest

from harness.campaigns.delay_margin import (
    SweepSettings,
    bisect_margin,
    card_latency_channels,
    controller_margin,
    probe_card,
    quiet_from,
)
from harness.cards.faults import Latency
from harness.cards.loading import load_card
from harness.core.errors import HarnessError
from harness.core.paths import REPO_ROOT

DT = 1 / 200
SHORT = REPO_ROOT / "test_cards" / "examples" / "short_doublet.yaml"


def _threshold(margin_s: float):
    calls = []

    def is_stable(d: float) -> tuple[bool, str]:
        calls.append(d)
        return d <= margin_s + 1e-12, "x"
    return is_stable, calls


def test_bisection_brackets_a_known_threshold_to_the_resolution():
    is_stable, calls = _threshold(0.137)
    r = bisect_margin(is_stable, DT, SweepSettings(resolution_s=0.005, max_delay_s=0.5))
    assert (r.delay_margin_s, r.unstable_s, r.stable_at_zero) == (0.135, 0.14, True)
    assert len(calls) <= 2 + 7 and calls[:2] == [0.0, 0.5]
    r = bisect_margin(_threshold(0.137)[0], DT, SweepSettings(resolution_s=0.02))
    assert r.unstable_s - r.delay_margin_s <= 0.02 and r.delay_margin_s <= 0.137 < r.unstable_s


def test_bisection_ends_early_when_unstable_at_zero_or_stable_at_max():
    r = bisect_margin(lambda d: (False, "ko"), DT, SweepSettings())
    assert (r.delay_margin_s, r.stable_at_zero, len(r.probes)) == (0.0, False, 1)
    r = bisect_margin(lambda d: (True, "ok"), DT, SweepSettings(max_delay_s=0.3))
    assert (r.delay_margin_s, r.unstable_s) == (0.3, None)


def test_a_resolution_finer_than_a_frame_is_refused():
    with pytest.raises(HarnessError, match="finer than a frame"):
        bisect_margin(lambda d: (True, ""), DT, SweepSettings(resolution_s=0.001))


def test_a_card_without_a_hands_off_tail_or_a_late_onset_is_refused():
    from harness.campaigns.delay_margin import check_sweepable

    card = load_card(SHORT)
    with pytest.raises(HarnessError, match="leaves 1 s hands-off"):
        check_sweepable(card.model_copy(update={"duration_s": 2.5}), SweepSettings())
    with pytest.raises(HarnessError, match="outside the card"):
        check_sweepable(card, SweepSettings(from_s=4.0))


def test_probe_card_flies_calm_with_only_the_swept_latency():
    card = load_card(REPO_ROOT / "test_cards" / "gtm_damage" / "vtail_aileron_delay.yaml")
    chans = card_latency_channels(card)
    assert chans != "all" and chans == ("aileron_r",)
    pc = probe_card(card, 0.1, SweepSettings(from_s=1.5, channels=chans))
    lat = [f for f in pc.faults if isinstance(f, Latency)]
    assert len(lat) == 1 and lat[0].delay_s == 0.1 and lat[0].start_s == 1.5
    assert not pc.environment.turbulence.enabled and pc.environment.sensors.noise_scale == 0
    assert card_latency_channels(load_card(SHORT)) == "all"
    assert quiet_from(load_card(SHORT), 1.0) == 1.5


def test_baseline_margin_on_the_t2_is_the_linear_one_with_the_vehicle_loop():
    """Nominal airframe, baseline: bisection on the nonlinear T2 vs the linear design margin.

    The short card without its C_m_alpha fault, lengthened to 7.5 s (6 s hands-off). The
    linear common-input delay margin (controllers.analysis.baseline_loop_gain, all 16
    segments at once) includes the vehicle's loop (5 Hz actuators, 10 ms command delay,
    AirSTAR's 5 ms uplink, 15 ms sensor bus, 16 Hz anti-aliasing, half a frame of hold); the
    flown loop adds the lockstep frame, the actuators' rate limits and the nonlinear airframe.
    So the flown margin is at most the linear one and, seen 17 ms below it on case 1, no more
    than 40 ms below (the bisection's resolution is 20 ms).
    """
    from controllers.analysis import baseline_loop_gain
    from controllers.design import Design
    from controllers.margins import common_delay_margin
    from harness.flight.condition import prepare_condition

    card = load_card(SHORT)
    card = card.model_copy(update={"controllers": card.controllers[:1], "faults": [],
                                   "duration_s": 7.5})
    cond = prepare_condition(card)
    linear = common_delay_margin(baseline_loop_gain(Design.from_dict(cond.design)))
    r = controller_margin(card, cond, "baseline", SweepSettings(resolution_s=0.02,
                                                                from_s=0.2))
    assert r.stable_at_zero and r.unstable_s is not None
    assert r.unstable_s - r.delay_margin_s <= 0.02 + 1e-9
    assert linear - 0.04 <= r.delay_margin_s <= linear, (r, linear)
