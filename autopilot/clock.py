"""Clocks. Everything in the autopilot reads time through one of these, so the
same scheduler, estimator and controllers run in lockstep and in real time."""

from __future__ import annotations

import math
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


class Pacer:
    """Lockstep paced at ``speed`` x real time (inf: as fast as the frames come).

    Lockstep stays the clock: a frame for simulated time t is handled no earlier than
    t / speed wall seconds after the first one. A run that falls behind (a stall, a
    restarted peer) starts counting again from where it is instead of rushing to catch up.
    """

    MAX_LAG_S = 0.25

    def __init__(self, speed: float = math.inf) -> None:
        self.speed = speed
        self._origin: tuple[float, float] | None = None     # (wall s, sim s)

    def wait_s(self, sim_time_s: float, wall_s: float) -> float:
        """Wall seconds until simulated time ``sim_time_s`` is due (0: now)."""
        if self.speed == math.inf:
            return 0.0
        if self._origin is None:
            self._origin = (wall_s, sim_time_s)
        wall0, sim0 = self._origin
        due = wall0 + (sim_time_s - sim0) / self.speed
        if due < wall_s - self.MAX_LAG_S:
            self._origin = (wall_s, sim_time_s)
            return 0.0
        return max(0.0, due - wall_s)
