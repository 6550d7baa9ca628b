"""Fixed PID, thrust allocation and the scheduler, each with inputs (and a clock) the test controls."""

import math

import numpy as np
import pytest

from autopilot.control.allocation import Allocator, load_frame
from autopilot.control.base import LoopState
from autopilot.control.pid import FixedPid, PidGains
from autopilot.mathutil import wrap_pi
from autopilot.scheduler import Scheduler, Task
from sitl.vehicle import resolve_vehicle_path


def test_pid_terms_match_hand_computation():
    pid = FixedPid("t", PidGains(kp=2.0, ki=0.5, kd=3.0, i_max=10.0))
    out = pid.update(1.0, LoopState(0.25, 0.1, 0.0), dt_s=0.1)
    # p = 2 * 0.75, i = 0.5 * 0.75 * 0.1, d = -3 * 0.1 (velocity feedback, seed 001 eq. 37)
    assert out == pytest.approx(1.5 + 0.0375 - 0.3, abs=1e-12)
    assert pid.report()["i"] == pytest.approx(0.0375)


def test_pid_heading_error_takes_the_short_way():
    pid = FixedPid("hdg", PidGains(kp=1.0), angle=True)
    out = pid.update(math.radians(170), LoopState(math.radians(-170), 0.0, 0.0), 0.02)
    assert out == pytest.approx(math.radians(-20), abs=1e-12)
    assert wrap_pi(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_pi(-math.pi) == pytest.approx(math.pi)


def test_pid_integrator_does_not_wind_up_while_limited():
    pid = FixedPid("t", PidGains(kp=1.0, ki=1.0, i_max=100.0))
    for _ in range(100):
        pid.update(10.0, LoopState(0.0, 0.0, 0.0), 0.1, limited=True)
    assert pid.report()["i"] == 0.0
    # Unlimited, the same error integrates.
    for _ in range(10):
        pid.update(10.0, LoopState(0.0, 0.0, 0.0), 0.1)
    assert pid.report()["i"] == pytest.approx(10.0)
    # Limited with the error reversed, the integrator may shrink.
    pid.update(-10.0, LoopState(0.0, 0.0, 0.0), 0.1, limited=True)
    assert pid.report()["i"] == pytest.approx(9.0)


def test_pid_integrator_clamped_and_output_saturated():
    pid = FixedPid("t", PidGains(kp=0.0, ki=1.0, i_max=2.0, out_max=1.5))
    for _ in range(100):
        out = pid.update(1.0, LoopState(0.0, 0.0, 0.0), 0.1)
    assert out == 1.5
    assert abs(pid.report()["i"]) <= 2.0


def test_pid_non_finite_input_gives_zero_and_keeps_state():
    pid = FixedPid("t", PidGains(kp=1.0, ki=1.0, i_max=10.0))
    pid.update(1.0, LoopState(0.0, 0.0, 0.0), 1.0)
    before = pid.report()["i"]
    assert pid.update(float("nan"), LoopState(0.0, 0.0, 0.0), 1.0) == 0.0
    assert pid.update(1.0, LoopState(0.0, float("inf"), 0.0), 1.0) == 0.0
    assert pid.report()["i"] == before


def test_pid_reset_presets_integrator_for_bumpless_transfer():
    pid = FixedPid("t", PidGains(kp=1.0, ki=0.1, i_max=50.0))
    pid.reset(output=7.0)
    assert pid.update(0.0, LoopState(0.0, 0.0, 0.0), 0.02) == pytest.approx(7.0)
    assert pid.report()["i"] == pytest.approx(7.0)                 # near the set-point: a disturbance estimate


def test_pid_transfer_outside_the_integral_band_fades_instead_of_sticking():
    """A law handed over mid-turn: its demand must fade, not freeze in the integrator (eq. 49 freezes
    it outside the band), where it cancelled the P term and left the heading 70 deg off in AUTO."""
    g = PidGains(kp=10.0, ki=1.0, i_max=20.0, i_band=0.1)
    pid = FixedPid("t", g, bump_tc_s=2.0)
    pid.reset(output=-15.0)                                        # the outgoing law pushed the other way
    first = pid.update(1.0, LoopState(0.0, 0.0, 0.0), 0.02)        # error 1.0, far outside the band
    assert first == pytest.approx(-15.0)                           # bumpless
    for _ in range(1000):                                          # 20 s
        out = pid.update(1.0, LoopState(0.0, 0.0, 0.0), 0.02)
    assert pid.report()["i"] == 0.0 and out == pytest.approx(10.0, abs=1e-2)   # the P term, all of it


@pytest.fixture(scope="module")
def allocator():
    return Allocator(load_frame(resolve_vehicle_path("arctic")))


@pytest.mark.parametrize("axis", [0, 1, 2, 5])            # surge, sway, heave, yaw: the actuated DOF
def test_allocation_one_axis_produces_that_axis_only(allocator, axis):
    wrench = np.zeros(6)
    wrench[axis] = 10.0
    produced = allocator.B @ allocator.forces(wrench)
    np.testing.assert_allclose(produced, wrench, atol=1e-9)


def test_allocation_saturates_by_scaling_and_reports_limited(allocator):
    commands, limited = allocator.allocate([0.0, 0.0, 0.0, 0.0, 0.0, 1e4])
    commands = np.array(commands)
    assert limited
    assert np.max(np.abs(commands)) == pytest.approx(1.0)
    forces = np.where(commands >= 0, commands * allocator.max_forward_n, commands * allocator.max_reverse_n)
    produced = allocator.B @ forces
    # Direction kept: pure yaw.
    np.testing.assert_allclose(produced[:5], 0.0, atol=1e-9)
    assert produced[5] > 0
    small, limited_small = allocator.allocate([5.0, 0, 0, 0, 0, 0])
    assert not limited_small and max(abs(c) for c in small) < 1.0


class FakeTimer:
    def __init__(self):
        self.now_us = 0.0

    def __call__(self):
        return self.now_us


def test_scheduler_rates_overruns_and_slips():
    timer = FakeTimer()
    calls = []

    def fast(now):
        calls.append(("fast", now))
        timer.now_us += 100.0            # within its 200 us budget

    def slow(now):
        calls.append(("slow", now))
        timer.now_us += 900.0            # over its 500 us budget

    sched = Scheduler(50.0, [Task("fast", fast, 50.0, 200.0), Task("slow", slow, 10.0, 500.0)], timer)
    for k in range(50):
        sched.tick(k * 0.02)
    fast_task, slow_task = sched.tasks
    assert fast_task.runs == 50 and fast_task.overruns == 0
    assert slow_task.runs == 10 and slow_task.overruns == 10
    assert slow_task.max_us == pytest.approx(900.0)
    assert sched.slips == 0
    sched.tick(50 * 0.02 + 0.1)           # five periods late
    assert sched.slips == 1
    # Data flow order within a tick is the table order.
    assert calls[0] == ("fast", 0.0) and calls[1] == ("slow", 0.0)


def test_scheduler_refuses_bad_tables():
    with pytest.raises(ValueError, match="does not divide"):
        Scheduler(50.0, [Task("x", lambda n: None, 30.0, 10.0)], FakeTimer())
    with pytest.raises(ValueError, match="exceed"):
        Scheduler(50.0, [Task("x", lambda n: None, 50.0, 30000.0)], FakeTimer())


def test_scheduler_counts_task_errors_and_keeps_running():
    seen = []

    def bad(now):
        raise RuntimeError("boom")

    sched = Scheduler(10.0, [Task("bad", bad, 10.0, 1e4), Task("good", lambda n: seen.append(n), 10.0, 1e4)],
                      FakeTimer())
    errors = []
    sched.on_error = lambda name, exc: errors.append(name)
    for k in range(3):
        sched.tick(k * 0.1)
    assert sched.tasks[0].errors == 3 and errors == ["bad"]
    assert len(seen) == 3


def test_pid_integrator_unwinds_towards_zero_but_not_past_it_while_limited():
    """Anti-windup lets |I| shrink, never grow: a large reversed step while limited stops at zero. (The
    fixed PID took it whole, to -2 from +1, so |I| grew; the self-tuning core refused it, so I stuck.)"""
    pid = FixedPid("t", PidGains(kp=0.0, ki=1.0, i_max=100.0))
    pid.update(1.0, LoopState(0.0, 0.0, 0.0), 1.0)
    assert pid.report()["i"] == pytest.approx(1.0)
    pid.update(-3.0, LoopState(0.0, 0.0, 0.0), 1.0, limited=True)
    assert pid.report()["i"] == 0.0
    pid.update(-3.0, LoopState(0.0, 0.0, 0.0), 1.0, limited=True)  # from zero nothing is taken while limited
    assert pid.report()["i"] == 0.0


def test_pid_gains_are_keyword_only():
    with pytest.raises(TypeError):
        PidGains(1.0, 2.0, 3.0)   # kp, ki, kd or kp, kd, ki? No longer a question


def test_a_saturated_heave_does_not_cut_surge(allocator):
    # A dive asking a little more heave than the verticals have (170 N of 160): they have no share of surge (the
    # pseudo-inverse leaves ~1e-17 there), so surge is only scaled with everything else, not cut to zero.
    commands, limited = allocator.allocate([50.0, 0.0, 170.0, 0.0, 0.0, 0.0])
    commands = np.array(commands)
    produced = allocator.B @ np.where(commands >= 0, commands * allocator.max_forward_n,
                                      commands * allocator.max_reverse_n)
    assert limited and produced[0] == pytest.approx(50.0 * 160.0 / 170.0)


def test_a_fin_is_flown_as_its_lift_moment_with_limits_that_scale_with_speed_squared():
    from tools.harness import REPO
    frame = load_frame(REPO / "params" / "frames" / "torpedo-fins.yaml")
    propeller, plane, rudder = frame
    assert (plane.kind, plane.direction, rudder.direction) == ("fin", (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    limit = 14.35 * math.radians(30.0) * 1.5 ** 2 * 1.25          # k delta_max U_ref^2 x lever, N m
    assert plane.max_forward_n == pytest.approx(limit) and plane.column == (0.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    alloc = Allocator(frame)
    assert alloc.capability[2] == 0.0 and alloc.capability[4] == pytest.approx(limit)
    half = (0.0, 0.0, 0.0, 0.0, 0.5 * limit, 0.0)
    assert alloc.allocate(half, 1.5)[0][1] == pytest.approx(0.5)
    assert alloc.allocate(half, 3.0)[0][1] == pytest.approx(0.125)              # lift ~ u^2
    assert alloc.wrench(alloc.allocate(half, 3.0)[0])[4] == pytest.approx(0.5 * limit)
    # too slow for the moment asked: the fin saturates alone, the propeller keeps its thrust
    commands, limited = alloc.allocate((200.0, 0.0, 0.0, 0.0, 0.5 * limit, 0.0), 0.0)
    assert limited and commands[1] == 1.0 and commands[0] == pytest.approx(200.0 / 500.0)
