"""The cost of one card's overlay plot (`harness.results.plots.overlay_images`, the PNG a suite
draws per card) from a result set's recorded runs.

    PYTHONPATH=$PWD python benchmarks/bench_plot.py RESULTS/CARD [-n 5]

Prints the median and minimum of N drawings after one that is not counted (matplotlib's
imports and font cache), and the PNG's size. Compare two trees by running it in each, in
turns, on the same folder (e.g. a `harness run test_cards/airstar` result's
airstar-case-4).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from harness.flight import record
from harness.results.plots import overlay_images


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("card_folder", type=Path, help="RESULTS/CARD of a result set")
    ap.add_argument("-n", type=int, default=5)
    args = ap.parse_args()
    runs = sorted(p for p in args.card_folder.iterdir() if (p / "manifest.json").is_file())
    histories = {p.name: record.read_run(p)[1] for p in runs}
    if not histories:
        raise SystemExit(f"bench_plot: no recorded run under {args.card_folder}")
    overlay_images(histories, args.card_folder.name)
    times = []
    for _ in range(args.n):
        t0 = time.perf_counter()
        png, _ = overlay_images(histories, args.card_folder.name)
        times.append(time.perf_counter() - t0)
    print(f"overlay plot of {len(histories)} runs: median {statistics.median(times) * 1e3:.0f} "
          f"ms, min {min(times) * 1e3:.0f} ms of {args.n}; PNG {len(png)} bytes")


if __name__ == "__main__":
    main()
