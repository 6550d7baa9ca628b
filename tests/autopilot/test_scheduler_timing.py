"""The scheduler's real-time figures: cycle start jitter and cycles longer than the period."""

from __future__ import annotations

import math

from autopilot.scheduler import Scheduler, Task


def test_jitter_and_long_cycles_are_measured_on_the_timer():
    clock = {"us": 0.0}
    costs = iter([100.0, 100.0, 30000.0, 100.0, 100.0])        # the third cycle overruns the 20 ms period

    def work(now_s: float) -> None:
        clock["us"] += next(costs)

    sched = Scheduler(50.0, [Task("work", work, 50.0, 1000.0)], timer_us=lambda: clock["us"])
    sched.keep_cycle_times = True
    starts = [0.0, 20000.0, 41000.0, 71500.0, 80000.0]          # intervals 20, 21, 30.5, 8.5 ms
    for k, t_us in enumerate(starts):
        clock["us"] = max(clock["us"], t_us)
        sched.tick(k * 0.02)
    timing = sched.report()["timing"]
    intervals = [20000.0, 21000.0, 30500.0, 8500.0]
    mean = sum(intervals) / 4
    assert timing["cycles"] == 5
    assert math.isclose(timing["cycle_interval_mean_us"], mean)
    assert math.isclose(timing["cycle_start_jitter_us"], math.sqrt(sum((d - mean) ** 2 for d in intervals) / 4))
    assert timing["cycles_over_period"] == 1 and math.isclose(timing["cycles_over_period_share"], 0.2)


def test_nothing_kept_nothing_reported():
    sched = Scheduler(50.0, [Task("work", lambda now_s: None, 50.0, 1000.0)], timer_us=lambda: 0.0)
    for k in range(10):
        sched.tick(k * 0.02)
    assert sched.report()["timing"]["cycles"] == 0 and sched.cycle_start_us == []
