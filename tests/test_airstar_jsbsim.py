"""The AirSTAR laws flying the JSBSim T2 in-process (no link): roll and pitch rate doublets at
800 ft, alpha 3 deg. Slow (JSBSim): run with -m slow."""

from __future__ import annotations

import linear_loop as ll
import numpy as np
import pytest

from controllers.law import make_law
from harness.commands.design import design_from_trim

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
def test_laws_fly_the_t2_and_seed_gains_survive_some_latency(sim, trim_800ft_alpha3):
    """The seed's DF-MRAC+ALR gains on the damped reference model (default LQRWeights): they
    fly the T2 with 0.02 and 0.05 s of extra input latency from the start (with the old,
    lightly damped reference model ~20 ms was too much), but not 0.1 s, which the baseline
    survives (RMS 26 deg/s, near its own limit): the pitch error gain (~12 rad/s, set by the
    short period through P_qq) is too high for it. Seed 4.8.3 is not met at the seed's gains."""
    tp = trim_800ft_alpha3
    design = design_from_trim(tp, sim)
    res = {
        "baseline": _fly(sim, tp, design, make_law("baseline", design)),
        "dfmrac_alr": _fly(sim, tp, design, make_law("dfmrac_alr", design)),
        "baseline +0.1 s": _fly(sim, tp, design, make_law("baseline", design), 20),
        "dfmrac_alr +0.02 s": _fly(sim, tp, design, make_law("dfmrac_alr", design), 4),
        "dfmrac_alr +0.05 s": _fly(sim, tp, design, make_law("dfmrac_alr", design), 10),
        "dfmrac_alr +0.1 s": _fly(sim, tp, design, make_law("dfmrac_alr", design), 20),
    }
    print({k: ("diverged" if v is None else f"RMS p,q - cmd {v:.2f} deg/s")
           for k, v in res.items()})
    assert res["baseline"] is not None and res["dfmrac_alr"] is not None
    assert res["dfmrac_alr"] <= 1.1 * res["baseline"]   # nominal: nearly the same (4.8.1)
    assert res["baseline +0.1 s"] is not None
    assert res["dfmrac_alr +0.02 s"] is not None
    assert res["dfmrac_alr +0.05 s"] is not None
    assert res["dfmrac_alr +0.1 s"] is None             # the seed's gains' limit (4.8.3 not met)
