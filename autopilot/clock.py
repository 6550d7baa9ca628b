"""Clocks. Everything in the autopilot reads time through one of these, so the
same scheduler, estimator and controllers run in lockstep and in real time."""

from __future__ import annotations

import time


class LockstepClock:
    """Simulated time, advanced by the sim link's sensor frames."""

    def __init__(self) -> None:
        self._now_s = 0.0

    def now(self) -> float:
        return self._now_s

    def advance_to(self, time_s: float) -> None:
        if time_s > self._now_s:
            self._now_s = time_s


class MonotonicClock:
    """The wall clock, from the moment the autopilot started."""

    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self._t0

    def advance_to(self, time_s: float) -> None:
        """Frames do not move the wall clock."""
