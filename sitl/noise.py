"""Seeded noise streams: one numpy generator per consumer, read as Python floats.

A run's seed is a numpy SeedSequence; every sensor and the sea get their own
child (``SeedSequence.spawn``), so a fixed seed repeats a run exactly and
another seed changes only the noise, and switching one sensor's rate or
fault does not shift another's noise. Normals are drawn in blocks and handed
out one at a time: a scalar numpy draw costs more than the arithmetic it feeds.
"""

from __future__ import annotations

import numpy as np

_BLOCK = 2048


class NormalStream:
    __slots__ = ("_rng", "_buf", "_i")

    def __init__(self, seed: np.random.SeedSequence | int = 0):
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self._rng = np.random.default_rng(ss)
        self._buf: list[float] = []
        self._i = 0

    def next(self) -> float:
        """One standard normal sample."""
        i = self._i
        if i >= len(self._buf):
            self._buf = self._rng.standard_normal(_BLOCK).tolist()
            i = 0
        self._i = i + 1
        return self._buf[i]

    def take(self, n: int) -> list[float]:
        """n standard normal samples (the same sequence as n calls of ``next``)."""
        i = self._i
        if i + n > len(self._buf):
            self._buf = self._buf[i:] + self._rng.standard_normal(_BLOCK).tolist()
            i = 0
        self._i = i + n
        return self._buf[i:i + n]

    def uniform(self) -> float:
        """One uniform sample in [0, 1) (drawn directly; used rarely)."""
        return float(self._rng.random())
