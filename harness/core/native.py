"""The optional C fast paths (`harness.link._wire`, `harness.aircraft._frame`): loading one.

Each is a tested copy of per-frame Python code that stays its definition; if the build could
not compile it the package installs without it and the Python code runs. HARNESS_PURE_PYTHON=1
turns every fast path off (to compare, or to rule one out); the test suite fails on a missing
fast path unless HARNESS_ALLOW_PURE_PYTHON=1 (tests/test_link_codec.py,
tests/test_frame_native.py), so a silently failed build is noticed.
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType


def load(name: str) -> tuple[ModuleType | None, str]:
    """(the extension module `name`, "") or (None, why it is not in use)."""
    if os.environ.get("HARNESS_PURE_PYTHON") == "1":
        return None, "disabled by HARNESS_PURE_PYTHON=1"
    try:
        return importlib.import_module(name), ""
    except ImportError as exc:
        return None, f"{name} is not built ({exc})"
