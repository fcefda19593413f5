"""The AirSTAR laws flying the JSBSim T2 in-process (no link): roll and pitch rate doublets at
800 ft, alpha 3 deg. Slow (JSBSim): run with -m slow."""

from __future__ import annotations

import linear_loop as ll
import numpy as np
import pytest

from controllers.law import make_law
from harness.flight.design import design_from_trim

DEG = np.pi / 180.0


def _fly(sim, tp, design, law, latency_frames: int = 0, t_end: float = 25.0):
    n = int(round(t_end / design.dt_s))
    t = np.arange(n) * design.dt_s
    cmd = np.zeros((n, 3))
    for start in (1.0, 13.0):
        cmd[:, 0] += ll.doublet(t, start, 1.5, 10.0 * DEG)
        cmd[:, 1] += ll.doublet(t, start + 5.0, 1.0, 5.0 * DEG)
    frame = sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
    fifo = [design.segment_commands(design.trim_channels)] * (latency_frames + 1)
    rates = np.zeros((n, 3))
    for k in range(n):
        ch = law.update(t[k], frame.as_array(), cmd[k])
        fifo = [design.segment_commands(ch)] + fifo[:-1]
        frame = sim.step(fifo[-1], tp.throttle)
        rates[k] = (frame.p, frame.q, frame.r)
        if np.max(np.abs(rates[k])) > 3.0:
            return None
    return float(np.degrees(ll.rms((rates - cmd)[:, :2])))


@pytest.mark.slow
def test_flight_gain_set_survives_the_latency_the_seed_gains_do_not(sim, trim_800ft_alpha3):
    """The T2 in JSBSim without AirSTAR's sensor path and uplink (direct, no link): nominally
    DF-MRAC + ALR flies like the baseline (4.8.1); with 0.1 s of extra input latency from the
    start the baseline and the flight gain set fly (4.8.3), the seed's Section 4.7 set
    (`seed-gtm`) does not."""
    tp = trim_800ft_alpha3
    design = design_from_trim(tp, sim)
    seed = design.with_seed_gains()
    res = {
        "baseline": _fly(sim, tp, design, make_law("baseline", design)),
        "dfmrac_alr": _fly(sim, tp, design, make_law("dfmrac_alr", design)),
        "baseline +0.1 s": _fly(sim, tp, design, make_law("baseline", design), 20),
        "dfmrac_alr +0.1 s": _fly(sim, tp, design, make_law("dfmrac_alr", design), 20),
        "seed-gtm +0.1 s": _fly(sim, tp, seed, make_law("dfmrac_alr", seed), 20),
    }
    print({k: ("diverged" if v is None else f"RMS p,q - cmd {v:.2f} deg/s")
           for k, v in res.items()})
    assert res["baseline"] is not None and res["dfmrac_alr"] is not None
    assert res["dfmrac_alr"] <= 1.1 * res["baseline"]   # nominal: nearly the same (4.8.1)
    assert res["baseline +0.1 s"] is not None
    assert res["dfmrac_alr +0.1 s"] is not None
    assert res["seed-gtm +0.1 s"] is None
