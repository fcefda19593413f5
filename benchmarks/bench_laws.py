"""Per-frame cost of each AirSTAR law (200 Hz for 60 s = 12000 frames), as a ratio to the
50 us budget, on the T2 design at 800 ft / alpha 3 deg (or a design file).
Run: PYTHONPATH=$PWD python benchmarks/bench_laws.py [design.json]"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from controllers.design import PLANT_STATES, Design
from controllers.law import LAW_NAMES, make_law

BUDGET_S = 50e-6


def load_design(argv: list[str]) -> Design:
    if len(argv) > 1:
        return Design.from_json(Path(argv[1]).read_text())
    from harness.flight.design import t2_design

    return t2_design()


def main(argv: list[str]) -> int:
    design = load_design(argv)
    frames = 12000
    rng = np.random.default_rng(0)
    ys = np.tile(np.zeros(len(design.sensor_fields)), (frames, 1))
    idx = [design.sensor_fields.index(f) for f in PLANT_STATES]
    ys[:, idx] = design.trim_plant + 0.05 * rng.normal(size=(frames, 6))
    cmds = 0.1 * rng.normal(size=(frames, 3))
    for name in LAW_NAMES:
        law = make_law(name, design)
        t0 = time.perf_counter()
        for k in range(frames):
            law.update(k * design.dt_s, ys[k], cmds[k])
        per = (time.perf_counter() - t0) / frames
        print(f"{name:11s} {per * 1e6:7.1f} us/frame  ({per / BUDGET_S:.2f} of the 50 us budget)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
