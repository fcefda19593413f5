"""Margins of known loops identified with an OMS at the plant input, against python-control.

Tolerances: the identified margins use only the excited frequencies (0.05 Hz apart here), with
crossings found by linear interpolation between them, and the loop is the sampled one that
forced_response flies (first-order hold at 50 Hz): 3 % of python-control's continuous-time
margins on a dense grid, 0.3 dB on gain margins.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from controllers.identification import IdentificationInputError
from controllers.identification.frequency_response import estimate_response
from controllers.identification.loop_margins import delay_margin_floor, plant_input_margins
from tests.identification_systems import (
    DT,
    analysed,
    closed_loop_flight,
    eigen_loops,
    output_disturbance_response,
)

DENSE = np.logspace(-1, 1.5, 800)   # rad/s, about both loops' crossovers


def identify(which, noise=None, draws=60):
    design, u, _ = closed_loop_flight(which)
    if noise is not None:
        u = u + noise
    est = estimate_response(analysed(design.signals, design), analysed(u, design), DT,
                            design.window_frames, design.harmonics)
    return plant_input_margins(est, draws=draws)


def one_loop_truth(loop, i):
    """python-control: loop i broken with the others closed, l_i = [(I + L E_o)^-1 L]_ii."""
    others = np.eye(loop.ninputs)
    others[i, i] = 0.0
    li = control.feedback(loop, control.ss([], [], [], others))[i, i]
    gm, pm, _, _, wgc, _ = control.stability_margins(li)
    return gm, pm, np.radians(pm) / wgc


def test_siso_loop_margins():
    m = identify("siso")
    loop = closed_loop_flight("siso")[2]
    gm, pm, dm = one_loop_truth(loop, 0)
    got = m.loops[0]
    assert abs(got.gain_margin_db - 20 * np.log10(gm)) < 0.3
    assert abs(got.phase_margin_deg / pm - 1) < 0.03 and abs(got.delay_margin_s / dm - 1) < 0.03
    assert abs(m.common_delay_margin_s / dm - 1) < 0.03          # one loop: the same delay
    alpha, disk_gm, disk_pm = control.disk_margins(loop, DENSE)
    assert abs(m.disk_alpha / alpha - 1) < 0.03
    assert abs(m.disk_phase_margin_deg / disk_pm - 1) < 0.03
    assert abs(m.disk_gain_margin_db - disk_gm) < 0.3
    # noise-free: the uncertainty vanishes, and the floor is the estimate at its crossover
    assert m.loop_std[0].phase_margin_deg < 1e-6 and m.disk_alpha_std < 1e-8
    assert m.common_delay_margin_floor_s == m.common_delay_margin_s
    wgc = control.stability_margins(loop)[4]
    assert abs(m.floor_crossing_hz / (wgc / (2 * np.pi)) - 1) < 0.03


def test_mimo_loop_margins():
    m = identify("mimo")
    loop = closed_loop_flight("mimo")[2]
    for i in range(2):
        gm, pm, dm = one_loop_truth(loop, i)
        got = m.loops[i]
        assert abs(got.phase_margin_deg / pm - 1) < 0.03, (i, got, pm)
        assert abs(got.delay_margin_s / dm - 1) < 0.03, (i, got, dm)
        if 20 * np.log10(gm) < 40:     # loop 1's phase crossover (~10 rad/s) is in the band
            assert abs(got.gain_margin_db - 20 * np.log10(gm)) < 0.3
        else:                          # loop 0's is far above it: not seen
            assert got.gain_margin_db is None
    # a delay common to both inputs reaches -1 first on the eigen-loop with the smaller PM/w_c
    delays = []
    for eig in eigen_loops():
        _, pm, _, _, wgc, _ = control.stability_margins(eig)
        delays.append(np.radians(pm) / wgc)
    assert abs(m.common_delay_margin_s / min(delays) - 1) < 0.03
    alpha, _, disk_pm = control.disk_margins(loop, DENSE)
    assert abs(m.disk_alpha / alpha - 1) < 0.03
    assert abs(m.disk_phase_margin_deg / disk_pm - 1) < 0.03
    # the identified return ratio as python-control data, near the model's: each column is
    # interpolated at the other channel's frequencies (worst where extrapolated, at the ends)
    frd = m.return_ratio_frd()
    assert isinstance(frd, control.FrequencyResponseData) and frd.ninputs == 2
    model = np.array([loop(1j * w) for w in m.frequencies_rad_s])
    rel = np.linalg.norm(frd.frdata.transpose(2, 0, 1) - model, axis=(1, 2)) / np.linalg.norm(
        model, axis=(1, 2))
    assert np.max(rel) < 0.1 and np.max(rel[2:]) < 0.025, rel
    assert m.loop_frd(1).ninputs == 1


def test_margin_uncertainty_matches_the_scatter_over_noise_draws():
    """Over seeded noise records, (margin - noise-free margin) / reported std has a spread
    of about 1 (and no draw beyond 4)."""
    clean = identify("mimo", draws=10)
    z = []
    for seed in range(6):
        m = identify("mimo", output_disturbance_response("mimo", seed, 0.05))
        z.append([(m.loops[0].phase_margin_deg - clean.loops[0].phase_margin_deg)
                  / m.loop_std[0].phase_margin_deg,
                  (m.loops[1].delay_margin_s - clean.loops[1].delay_margin_s)
                  / m.loop_std[1].delay_margin_s,
                  (m.common_delay_margin_s - clean.common_delay_margin_s)
                  / m.common_delay_margin_std_s,
                  (m.disk_alpha - clean.disk_alpha) / m.disk_alpha_std])
    z = np.array(z)
    assert np.max(np.abs(z)) < 4.0, z
    assert 0.4 < np.sqrt(np.mean(z ** 2)) < 1.8, z


def test_floor_of_the_delay_margin_takes_the_smallest_crossing_the_draws_allow():
    """A loop whose |l| stays within 2 sigma (0.05 in |l|) of 1 at 3, 4 and 5 rad/s (phase
    -150 deg throughout): a crossing may be at any of them, so the floor is the delay at the
    highest, 30 deg at 5 rad/s, with its frequency, below the larger estimate passed in."""
    w = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    mag = np.array([3.0, 1.2, 0.95, 1.02, 0.97, 0.5])
    loops = (mag * np.exp(-1j * np.radians(150.0)))[:, None, None]
    drawn = loops[None] * (1.0 + 0.05 * np.array([1.0, -1.0] * 50))[:, None, None, None]
    estimate = 0.187                                   # s (any value above the floor)
    floor, hz = delay_margin_floor(loops, w, drawn, estimate, 0.4)
    assert floor == pytest.approx(np.radians(30.0) / 5.0, rel=1e-12)
    assert hz == pytest.approx(5.0 / (2 * np.pi), rel=1e-12)
    # with no spread only the estimate's own crossing is left; with no crossing, no floor
    assert delay_margin_floor(loops, w, drawn[:1], estimate, 0.4) == (estimate, 0.4)
    assert delay_margin_floor(loops * 0.1, w, drawn[:0], None) == (None, None)


def test_floor_is_at_or_below_the_noise_free_margin_over_noise_draws():
    clean = identify("mimo", draws=10)
    for seed in range(6):
        m = identify("mimo", output_disturbance_response("mimo", seed, 0.05))
        assert m.common_delay_margin_floor_s <= m.common_delay_margin_s
        assert m.common_delay_margin_floor_s <= clean.common_delay_margin_s * 1.03, seed


def test_non_square_or_singular_response_rejected():
    design, u, _ = closed_loop_flight("mimo")
    est = estimate_response(analysed(design.signals, design), analysed(u, design)[:, :1], DT,
                            design.window_frames, design.harmonics)
    with pytest.raises(IdentificationInputError, match="square"):
        plant_input_margins(est)
    zero = estimate_response(analysed(design.signals, design),
                             np.zeros_like(analysed(u, design)) + 1e-3, DT,
                             design.window_frames, design.harmonics)
    with pytest.raises(IdentificationInputError, match="singular"):
        plant_input_margins(zero)
