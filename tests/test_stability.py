"""The instability detector on synthetic rate-error signals."""

from __future__ import annotations

import numpy as np
import pytest

from harness.flight.stability import assess, window_envelopes

T = np.arange(0.0, 10.0, 0.005)
W = 2 * np.pi * 1.5  # a short-period-like 1.5 Hz oscillation


def _osc(sigma: float, amp: float = 5.0) -> np.ndarray:
    """amp * exp(sigma (t - 4)) sin(W t): decaying for sigma < 0, growing for sigma > 0."""
    return amp * np.exp(sigma * (T - 4.0)) * np.sin(W * T)


def test_decaying_oscillation_is_stable():
    s = assess(T, _osc(-0.5), quiet_from_s=4.0)
    assert s.stable and s.envelopes.shape == (5, 1)
    assert s.growth[0] == pytest.approx(np.exp(-0.5 * 2.0), rel=0.1)  # window 2 / window 0


def test_growing_oscillation_is_unstable():
    s = assess(T, _osc(+0.2), quiet_from_s=4.0)
    assert not s.stable and "not decaying" in s.reason
    assert s.growth[0] == pytest.approx(np.exp(0.2 * 3.0), rel=0.1)  # window 4 / window 1


def test_sustained_oscillation_is_unstable_but_a_tiny_one_is_not():
    assert not assess(T, _osc(0.0), quiet_from_s=4.0).stable
    assert assess(T, _osc(0.0, amp=0.05), quiet_from_s=4.0, floor=0.2).stable


def test_a_response_still_building_up_when_the_tail_starts_is_not_growth():
    envelope = 5.0 * (T - 4.3) * np.exp(-(T - 4.3)) * (T > 4.3)  # peaks at 5.3 s
    s = assess(T, envelope * np.sin(W * T), quiet_from_s=4.0)
    assert s.stable and s.envelopes[1, 0] > s.envelopes[0, 0]


def test_an_offset_or_drift_is_not_oscillation():
    err = 3.0 + 0.05 * T + _osc(-0.8)
    assert assess(T, err, quiet_from_s=4.0).stable


def test_one_growing_axis_of_three_is_enough():
    err = np.column_stack([_osc(-0.5), _osc(0.3), np.zeros_like(T)])
    s = assess(T, err, quiet_from_s=4.0)
    assert not s.stable and "axis 1" in s.reason


def test_knock_it_off_and_non_finite_are_unstable():
    assert not assess(T, _osc(-0.5), 4.0, verdict="knock-it-off:q_rate").stable
    err = _osc(-0.5)
    err[-3] = np.nan
    assert not assess(T, err, 4.0).stable


def test_a_growth_threshold_above_one_tolerates_a_neutral_loop():
    assert assess(T, _osc(0.0), 4.0, growth=1.5).stable
    assert not assess(T, _osc(0.2), 4.0, growth=1.5).stable


def test_too_short_a_tail_is_an_error():
    with pytest.raises(ValueError, match="two 1 s windows"):
        assess(T, _osc(-0.5), quiet_from_s=8.5)


def test_window_envelopes_drop_a_partial_window():
    env = window_envelopes(T, np.sin(W * T), 0.25, 2.0)
    assert env.shape == (4, 1) and np.allclose(env, 2.0, atol=0.01)
