"""Seeded random streams, one per named source.

Why: each noise source (a sensor channel, a gust, the IMU) draws from its own generator, seeded
from (scenario seed, source name) through SHA-256, so adding or removing one source never shifts
the numbers another source sees, and the same seed gives a bit-identical flight.

`NormalStream` draws standard normals in blocks from numpy's PCG64 (one array per 4096 draws,
turned into a Python list) because `random.gauss` costs ≈ 0.47 µs a call here and a 1 kHz step
with full sensor noise needs ~20 draws; a block draw costs ≈ 0.05 µs per number.
"""

from __future__ import annotations

import hashlib
import random
from typing import Final

import numpy as np

BLOCK: Final = 4096


def seed_for(seed: int, name: str) -> int:
    """64-bit seed of source `name` under scenario `seed`."""
    digest = hashlib.sha256(f"coaxpilot:{seed}:{name}".encode()).digest()
    return int.from_bytes(digest[:8], "big")


def stream(seed: int, name: str) -> random.Random:
    """An independent `random.Random` for source `name` (for rare, non-hot-path draws)."""
    return random.Random(seed_for(seed, name))


class NormalStream:
    """Standard normal numbers N(0, 1) for one source, deterministic given (seed, name)."""

    __slots__ = ("_gen", "_buf", "_i")

    def __init__(self, seed: int, name: str) -> None:
        self._gen = np.random.Generator(np.random.PCG64(seed_for(seed, name)))
        self._buf: list[float] = []
        self._i = BLOCK  # empty: refill on first draw

    def _refill(self) -> None:
        self._buf = self._gen.standard_normal(BLOCK).tolist()
        self._i = 0

    def one(self) -> float:
        if self._i >= BLOCK:
            self._refill()
        i = self._i
        self._i = i + 1
        return self._buf[i]

    def three(self) -> tuple[float, float, float]:
        i = self._i
        if i > BLOCK - 3:
            # keep the sequence identical to three calls of one()
            return (self.one(), self.one(), self.one())
        b = self._buf
        self._i = i + 3
        return (b[i], b[i + 1], b[i + 2])
