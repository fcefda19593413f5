"""Plug-in laws that break the contract at t = 0.5 s (tests/test_plugin_laws.py): each wraps
the shipped baseline and then raises, returns the wrong shape, returns NaN or stops being
reproducible."""

from __future__ import annotations

import random

import numpy as np

from controllers.law import baseline

FAIL_AT_S = 0.5


class _Breaking:
    name = "breaking"

    def __init__(self, design, how: str) -> None:
        self.inner = baseline(design)
        self.how = how

    def reset(self) -> None:
        self.inner.reset()

    def update(self, t: float, y: np.ndarray, cmd: np.ndarray) -> np.ndarray:
        out = self.inner.update(t, y, cmd)
        if t < FAIL_AT_S:
            return out
        if self.how == "raises":
            raise np.linalg.LinAlgError("Singular matrix")
        if self.how == "shape":
            return out[:2]
        if self.how == "entropy":
            return out + 1e-3 * random.SystemRandom().random()
        out = out.copy()
        out[1] = np.nan
        return out


def raises(design) -> _Breaking:
    return _Breaking(design, "raises")


def wrong_shape(design) -> _Breaking:
    return _Breaking(design, "shape")


def nan(design) -> _Breaking:
    return _Breaking(design, "nan")


def not_reproducible(design) -> _Breaking:
    """From FAIL_AT_S a tiny term drawn from the OS's entropy: no replay of it reproduces the
    commands it sent (the bug the runner's replay check exists for)."""
    return _Breaking(design, "entropy")
