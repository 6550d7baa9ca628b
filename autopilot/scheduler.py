"""A fixed-rate task table in the manner of AP_Scheduler.

Each row is a task: a callable, its rate and a time budget. ``tick`` runs
once per loop period and calls every task that is due, in table order (the
order is the data flow of one cycle). Every run is timed with the injected
timer; a run longer than its budget is an overrun. A tick that comes more
than two periods after the previous one is a slip. The figures are kept per
task for telemetry and for the benchmark.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import pairwise


@dataclass
class Task:
    name: str
    run: Callable[[float], None]      # called with the tick's time in seconds
    rate_hz: float
    budget_us: float
    runs: int = 0
    overruns: int = 0
    total_us: float = 0.0
    max_us: float = 0.0
    last_us: float = 0.0
    errors: int = 0
    every: int = field(default=1, repr=False)

    @property
    def mean_us(self) -> float:
        return self.total_us / self.runs if self.runs else 0.0


class Scheduler:
    def __init__(self, loop_rate_hz: float, tasks: list[Task], timer_us: Callable[[], float]):
        self.loop_rate_hz = loop_rate_hz
        self.period_s = 1.0 / loop_rate_hz
        self.tasks = tasks
        self.timer_us = timer_us
        self.ticks = 0
        self.slips = 0
        self.load = 0.0                 # smoothed fraction of the period spent in tasks
        self.cycle_us: list[float] = []  # per-tick cost, kept for the benchmark when enabled
        self.cycle_start_us: list[float] = []   # per-tick start on the timer, kept with cycle_us
        self.keep_cycle_times = False
        self._last_tick_s: float | None = None
        self.on_error: Callable[[str, BaseException], None] | None = None
        budget_total = 0.0
        for t in tasks:
            ratio = loop_rate_hz / t.rate_hz
            if t.rate_hz <= 0 or abs(ratio - round(ratio)) > 1e-9:
                raise ValueError(f"task {t.name}: rate {t.rate_hz} Hz does not divide the loop rate {loop_rate_hz} Hz")
            t.every = int(round(ratio))
            budget_total += t.budget_us
        if budget_total > self.period_s * 1e6:
            raise ValueError(f"task budgets ({budget_total:.0f} us) exceed the loop period "
                             f"({self.period_s * 1e6:.0f} us)")

    def tick(self, now_s: float) -> None:
        if self._last_tick_s is not None and now_s - self._last_tick_s > 2.0 * self.period_s + 1e-9:
            self.slips += 1
        self._last_tick_s = now_s
        start = self.timer_us()
        for t in self.tasks:
            if self.ticks % t.every:
                continue
            t0 = self.timer_us()
            try:
                t.run(now_s)
            except Exception as exc:          # a flight program keeps flying: count, report once, go on
                t.errors += 1
                if t.errors == 1 and self.on_error is not None:
                    self.on_error(t.name, exc)
            dt = self.timer_us() - t0
            t.runs += 1
            t.total_us += dt
            t.last_us = dt
            if dt > t.max_us:
                t.max_us = dt
            if dt > t.budget_us:
                t.overruns += 1
        spent = self.timer_us() - start
        self.load += 0.02 * (spent / (self.period_s * 1e6) - self.load)
        if self.keep_cycle_times:
            self.cycle_us.append(spent)
            self.cycle_start_us.append(start)
        self.ticks += 1

    def timing(self) -> dict:
        """Cycle start jitter (std of the start-to-start interval, us) and cycles longer than the
        period, over the kept cycle times; what a real-time run is judged on."""
        starts, n = self.cycle_start_us, len(self.cycle_us)
        intervals = [b - a for a, b in pairwise(starts)]
        mean = sum(intervals) / len(intervals) if intervals else 0.0
        var = sum((d - mean) ** 2 for d in intervals) / len(intervals) if intervals else 0.0
        over = sum(1 for c in self.cycle_us if c > self.period_s * 1e6)
        return {"cycles": n, "cycle_interval_mean_us": mean, "cycle_start_jitter_us": var ** 0.5,
                "cycles_over_period": over, "cycles_over_period_share": over / n if n else 0.0}

    def report(self) -> dict:
        return {
            "ticks": self.ticks,
            "slips": self.slips,
            "load": self.load,
            "timing": self.timing(),
            "tasks": {t.name: {"runs": t.runs, "overruns": t.overruns, "errors": t.errors,
                               "mean_us": t.mean_us, "max_us": t.max_us}
                      for t in self.tasks},
        }
