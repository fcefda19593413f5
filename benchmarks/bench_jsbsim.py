"""Raw JSBSim stepping speed of the T2 at 200 Hz against JSBSim's bundled 737, same run.

    python3 benchmarks/bench_jsbsim.py [--seconds 60] [--repeats 3]

Prints steps/s of each (best of the repeats), their ratio, and the T2 through harness.aircraft.sim
(property I/O of one frame included) as a third line. A benchmark, not a test.
"""

from __future__ import annotations

import argparse
import time

import jsbsim

from harness.aircraft.sim import T2Sim
from harness.aircraft.trim import trim


def _raw_steps_per_s(fdm: jsbsim.FGFDMExec, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fdm.run()
    return n / (time.perf_counter() - t0)


def _bundled_737(dt: float) -> jsbsim.FGFDMExec:
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir(), None)
    fdm.set_debug_level(0)
    fdm.load_model("737")
    fdm.set_dt(dt)
    fdm["ic/h-sl-ft"], fdm["ic/vc-kts"], fdm["ic/gamma-deg"] = 10000.0, 250.0, 0.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["fcs/throttle-cmd-norm[0]"] = fdm["fcs/throttle-cmd-norm[1]"] = 0.6
    return fdm


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    sim = T2Sim()
    dt = sim.dt
    n = int(args.seconds / dt)
    tp = trim(800.0, alpha_deg=3.0, sim=sim)
    b737 = _bundled_737(dt)
    t2, boeing, wrapped = [], [], []
    for _ in range(args.repeats):
        sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
        t2.append(_raw_steps_per_s(sim._fdm, n))
        boeing.append(_raw_steps_per_s(b737, n))
        sim.initialize(tp.state, tp.surfaces_rad, tp.throttle)
        surf, thr = tp.surfaces_rad, tp.throttle
        t0 = time.perf_counter()
        for _ in range(n):
            sim.step(surf, thr)
        wrapped.append(n / (time.perf_counter() - t0))
    r_t2, r_737, r_wrap = max(t2), max(boeing), max(wrapped)
    print(f"{n} steps at {1 / dt:g} Hz ({args.seconds:g} s simulated), best of {args.repeats}")
    print(f"raw JSBSim T2 (gtm_t2)      {r_t2:12,.0f} steps/s  {r_t2 * dt:8.1f}x real time")
    print(f"raw JSBSim bundled 737      {r_737:12,.0f} steps/s  {r_737 * dt:8.1f}x real time")
    print(f"ratio T2 / 737              {r_t2 / r_737:12.3f}")
    print(f"T2 via harness.aircraft.sim.step     {r_wrap:12,.0f} steps/s  "
          f"({r_wrap / r_t2:.3f} of raw T2)")


if __name__ == "__main__":
    main()
