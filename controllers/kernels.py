"""The optional C fast path of the shipped laws' frame (`controllers._kernels`): loading it.

`controllers._kernels.LawFrame` runs one whole `update` of `BaselineLaw`, `DFMRACLaw` or
`MRACLaw` on the law's own arrays (the law describes them in `_kernel_spec`); each class's
`python_update` stays the definition and tests/test_law_kernels.py compares the two. Its
products sum in index order, where numpy's BLAS sums in blocks (with FMA, in an order that
depends on the CPU), so the two agree to rounding, not bit for bit
(docs/results/benchmarks-frame.md). `LawFrame.segments` is the same frame followed by the
mixing of its channels to surface segments, for the ground (`segments_frame`;
tests/test_law_segments.py compares it with `update` and `Design.segment_commands`).

Loaded here rather than through `harness.core.native` because `controllers` imports nothing
from `harness`; the switch is the same: HARNESS_PURE_PYTHON=1 turns the fast path off. If the
build could not compile it the Python code runs; the test suite fails on that unless
HARNESS_ALLOW_PURE_PYTHON=1, so a silently failed build is noticed.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from types import ModuleType

import numpy as np

Frame = Callable[[np.ndarray, np.ndarray], bool]
# segments(y, cmd) -> True (the segments are in the buffer), False (declined), int (the index
# of the first non-finite channel): `LawFrame.segments`
SegmentsFrame = Callable[[np.ndarray, np.ndarray], "bool | int"]


def _load() -> tuple[ModuleType | None, str]:
    if os.environ.get("HARNESS_PURE_PYTHON") == "1":
        return None, "disabled by HARNESS_PURE_PYTHON=1"
    try:
        return importlib.import_module("controllers._kernels"), ""
    except ImportError as exc:
        return None, f"controllers._kernels is not built ({exc})"


KERNELS, KERNELS_ERROR = _load()


def law_frame(spec: dict | None) -> Frame | None:
    """The C frame ``frame(y, cmd) -> bool`` (True: the channels are in ``spec["out"]``;
    False: the inputs are not float vectors, run the Python code) of the law that `spec`
    describes, or None if the fast path is not in use or the law's configuration has none."""
    if KERNELS is None or spec is None:
        return None
    return KERNELS.LawFrame(spec).frame


def offset(view: np.ndarray, base: np.ndarray) -> int:
    """Index of the first element of `view` in the 1-D float64 buffer `base`."""
    start = view.__array_interface__["data"][0] - base.__array_interface__["data"][0]
    if start % base.itemsize or not 0 <= start // base.itemsize <= base.size - view.size:
        raise ValueError("view does not lie in its base buffer")
    return start // base.itemsize


def segments_frame(frame: Frame, mixing: np.ndarray, offset: np.ndarray,
                   ) -> tuple[SegmentsFrame, np.ndarray]:
    """The law's C frame `frame` (of `law_frame`) followed by the mixing of its channels
    (M,) to segments = mixing (S, M) @ channels + offset (S,), in one call: that call and the
    (S,) buffer it writes the segments to."""
    lawframe = frame.__self__
    out = np.empty(len(offset))
    lawframe.mix({"mixing": np.ascontiguousarray(mixing, dtype=np.float64),
                  "offset": np.ascontiguousarray(offset, dtype=np.float64), "segments": out})
    return lawframe.segments, out
