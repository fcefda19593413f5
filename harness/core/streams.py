"""A card's seeded random streams: one independent, reproducible numpy Generator per name.

`random_stream(seed, name)` (``"sensor_noise"``, ``"turbulence"``, ``"dispersion/<q>"``, ...):
PCG64 seeded from the card's seed and the CRC-32 of the name, so adding a stream never
changes another one. Plain numpy, below everything that draws: the disturbance models
(`harness.aircraft.disturbances`), a campaign's dispersions (`harness.cards.dispersions`)
and the flight plan (`harness.flight.plan`).
"""

from __future__ import annotations

import zlib

import numpy as np


def random_stream(seed: int, name: str) -> np.random.Generator:
    """Generator for stream `name` of a card seeded with `seed` (PCG64, stable across runs)."""
    return np.random.Generator(np.random.PCG64(
        np.random.SeedSequence(entropy=seed, spawn_key=(zlib.crc32(name.encode()),))))
