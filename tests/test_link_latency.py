"""Sim-time latency FIFO: integer delays shift samples exactly, fractions blend, jitter and
sample loss are seeded and hold the newest sample."""

from __future__ import annotations

import numpy as np
import pytest

from harness.link.latency import LinkDelay, SimTimeChannel


def _run(delay: LinkDelay, n: int = 40) -> np.ndarray:
    ch = SimTimeChannel(delay, initial=np.array([-1.0]))
    return np.array([ch.push(np.array([float(k)]))[0] for k in range(n)])


def test_zero_delay_is_the_identity():
    assert np.array_equal(_run(LinkDelay()), np.arange(40.0))


def test_integer_delay_shifts_by_whole_frames_with_the_initial_value_first():
    out = _run(LinkDelay(delay_frames=3))
    assert np.array_equal(out[:3], [-1.0, -1.0, -1.0])
    assert np.array_equal(out[3:], np.arange(37.0))


def test_fractional_delay_blends_the_two_neighbouring_samples():
    out = _run(LinkDelay(delay_frames=2.25))
    # (1 - f) x[k-2] + f x[k-3] = k - 2.25 once both exist
    assert np.allclose(out[4:], np.arange(4, 40) - 2.25, rtol=0, atol=1e-12)
    assert LinkDelay.from_seconds(0.0125, 1 / 200).delay_frames == pytest.approx(2.5)


def test_jitter_and_loss_are_seeded_and_hold_the_newest_sample():
    spec = LinkDelay(delay_frames=1, jitter_frames=3, loss=0.2, seed=5)
    a, b = _run(spec, 400), _run(spec, 400)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, _run(LinkDelay(1, 3, 0.2, seed=6), 400))
    k = np.arange(400)
    assert np.all(np.diff(a) >= 0)  # a late sample never replaces a newer one
    assert np.all(a <= k - 1)  # never earlier than the fixed delay
    assert np.all(a[10:] >= k[10:] - 1 - 3 - 12)  # bounded age (loss holds a few frames)
    assert np.any(a[1:] == a[:-1])  # loss/jitter did hold samples


def test_bad_channel_parameters_are_refused():
    with pytest.raises(ValueError, match="delay_frames"):
        LinkDelay(delay_frames=-1)
    with pytest.raises(ValueError, match="loss"):
        LinkDelay(loss=1.0)


def test_per_element_delays_delay_each_channel_by_its_own_amount():
    ch = SimTimeChannel(LinkDelay(delay_frames=(0.0, 2.0, 1.5)), initial=np.full(3, -1.0))
    out = np.array([ch.push(np.full(3, float(k))) for k in range(10)])
    assert np.array_equal(out[:, 0], np.arange(10.0))
    assert np.array_equal(out[2:, 1], np.arange(8.0)) and np.all(out[:2, 1] == -1.0)
    assert np.allclose(out[3:, 2], np.arange(3, 10) - 1.5, rtol=0, atol=1e-12)
    two_s = LinkDelay.from_seconds((0.0, 0.01, 0.07), 1 / 200)
    assert two_s.delay_frames == pytest.approx((0.0, 2.0, 14.0))
