"""Shared fixtures: one trimmed T2 per flight condition, reused across tests."""

from __future__ import annotations

import pytest

from harness.aircraft.sim import T2Sim
from harness.aircraft.trim import TrimPoint, trim


@pytest.fixture(scope="session")
def sim() -> T2Sim:
    return T2Sim()


@pytest.fixture(scope="session")
def trim_800ft_alpha3(sim: T2Sim) -> TrimPoint:
    return trim(800.0, alpha_deg=3.0, sim=sim)
