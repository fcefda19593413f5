"""Per-frame cost of the link codec: the Python code vs the C fast path (harness.link._wire),
in the same process (process time, best of 7 repeats).

Run: PYTHONPATH=$PWD python benchmarks/bench_link_codec.py
"""

from __future__ import annotations

import time
import timeit

import numpy as np

from harness.link import codec
from harness.link import mavlink2 as wire


def best_us(fn, number: int = 20000) -> float:
    runs = timeit.repeat(fn, number=number, repeat=7, timer=time.process_time)
    return min(runs) / number * 1e6


def main() -> None:
    y = np.array([0.005, 0.31, -0.052, 0.021, 0.061, -0.012, 41.37, 41.29, -0.49, 2.52,
                  0.21, 0.058, 1.0, 0.31, -0.11, -9.71, 244.17])
    pilot, surfaces = np.array([0.1, 0.0, 0.0]), np.linspace(-0.3, 0.3, 16)
    packer, parser, assembler = wire.Packer(1, 1), wire.Parser(), codec.FrameAssembler()
    down = codec.encode_downlink_py(packer, 5000, y, pilot)
    up = codec.encode_uplink_py(packer, 5000, surfaces)
    uplink = (wire.HIL_ACTUATOR_CONTROLS,)
    python = {
        "encode downlink": lambda: codec.encode_downlink_py(packer, 5000, y, pilot),
        "ground decode (parse_exact + add_frame)":
            lambda: assembler.add_frame(parser.parse_exact(down, codec.DOWNLINK)),
        "encode uplink": lambda: codec.encode_uplink_py(packer, 5000, surfaces),
        "aircraft decode (parse_exact + decode_uplink)":
            lambda: [codec.decode_uplink(v) for v in parser.parse_exact(up, uplink)],
    }
    native = {
        "encode downlink": lambda: codec.encode_downlink(packer, 5000, y, pilot),
        "ground decode (parse_exact + add_frame)":
            lambda: codec.read_exact_downlink(parser, assembler, down),
        "encode uplink": lambda: codec.encode_uplink(packer, 5000, surfaces),
        "aircraft decode (parse_exact + decode_uplink)":
            lambda: codec.read_exact_uplink(parser, up),
    }
    print(f"native: {codec.NATIVE} {codec.NATIVE_ERROR}")
    print(f"{'us/frame':46s} {'python':>8s} {'native':>8s}")
    total_py = total_c = 0.0
    for name, fn in python.items():
        py = best_us(fn)
        c = best_us(native[name]) if codec.NATIVE else float("nan")
        total_py, total_c = total_py + py, total_c + c
        print(f"{name:46s} {py:8.2f} {c:8.2f}")
    print(f"{'total':46s} {total_py:8.2f} {total_c:8.2f}")


if __name__ == "__main__":
    main()
