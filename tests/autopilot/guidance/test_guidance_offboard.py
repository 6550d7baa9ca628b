"""GUIDED set-point stream (autopilot/guidance/offboard.py): the reference between set-points, the
GUID_TIMEOUT loss (coast, brake, hold, said once), the resumption, the limits; and the control
layer's use of the trajectory feed-forward."""

from __future__ import annotations

import math

import pytest
from autopilot_stubs import nav_state, registry

from autopilot.control.allocation import Allocator, load_frame
from autopilot.control.layer import ControlLayer
from autopilot.coordination.faults import load_nominal_model
from autopilot.coordination.modes import Setpoints
from autopilot.files import PARAMS_DIR
from autopilot.guidance.offboard import SetpointStream, StreamLost, StreamResumed, TrajectorySetpoint, limits_violation

ARCTIC = PARAMS_DIR / "frames" / "arctic.yaml"
LINE = TrajectorySetpoint(ne_m=(0.0, 0.0), depth_m=5.0, velocity_ne_m_s=(0.3, 0.0), depth_rate_m_s=0.0,
                          accel_ne_m_s2=(0.0, 0.0), yaw_rad=0.0)


def _stream(coast_s=0.0, **params):
    return SetpointStream(registry(**params), coast_s)


def test_between_set_points_the_reference_moves_on_by_velocity_and_acceleration():
    s = _stream()
    s.accept(TrajectorySetpoint(ne_m=(1.0, 2.0), depth_m=5.0, velocity_ne_m_s=(0.3, 0.1), depth_rate_m_s=0.05,
                                accel_ne_m_s2=(0.02, 0.0), yaw_rad=0.5, yaw_rate_rad_s=0.1), 10.0, (9, 9), 9.0, 0.0)
    ref, events = s.sample(10.5)
    assert events == []
    assert ref.ne_m == pytest.approx((1.0 + 0.15 + 0.0025, 2.05)) and ref.depth_m == pytest.approx(5.025)
    assert ref.velocity_ne_m_s == pytest.approx((0.31, 0.1)) and ref.heading_rad == pytest.approx(0.55)
    assert s.ahead(10.5, 3.0).ne_m[0] == pytest.approx(1.0 + 0.3 * 3.5 + 0.01 * 3.5 ** 2)
    assert s.sample(10.5)[0] == ref                                   # ahead() changed nothing


def test_what_a_set_point_leaves_out_is_anchored_on_the_vehicle():
    s = _stream()
    s.accept(TrajectorySetpoint(velocity_ne_m_s=(0.2, 0.0)), 0.0, (7.0, 8.0), 4.0, 1.0)     # velocity only
    ref, _ = s.sample(1.0)
    assert ref.ne_m == pytest.approx((7.2, 8.0)) and ref.depth_m == 4.0 and ref.heading_rad == 1.0
    s.accept(TrajectorySetpoint(yaw_rate_rad_s=0.1), 1.0, (7.2, 8.0), 4.0, 0.7)            # a yaw rate alone
    assert s.sample(3.0)[0].heading_rad == pytest.approx(1.2)          # turns from the heading held, not the yaw


def test_a_silent_stream_coasts_brakes_holds_says_so_once_and_resumes():
    s = _stream(coast_s=3.0, GUID_TIMEOUT=1.0, GUID_BRAKE_ACC=0.1)
    s.accept(LINE, 0.0, (0.0, 0.0), 5.0, 0.0)
    assert s.sample(1.0)[1] == [] and not s.lost                      # not yet: the timeout is "longer than"
    ref, events = s.sample(1.02)
    assert events == [StreamLost(1.0)] and s.lost and s.losses == 1
    assert "lost" in events[0].text and "1s" in events[0].text
    # Coasting at 0.3 m/s for the thrust delay from where the reference had reached (0.3 m at 1 s)...
    assert ref.ne_m[0] == pytest.approx(0.3 + 0.3 * 0.02) and ref.velocity_ne_m_s == (0.3, 0.0)
    assert s.sample(3.9)[0].accel_ne_m_s2 == (0.0, 0.0)
    # ...then braking at 0.1 m/s^2 (the feed-forward one delay ahead sees it coming)...
    assert s.ahead(3.9, 3.0).accel_ne_m_s2 == pytest.approx((-0.1, 0.0))
    braking = s.sample(5.0)[0]
    assert braking.velocity_ne_m_s == pytest.approx((0.2, 0.0)) and braking.accel_ne_m_s2 == pytest.approx((-0.1, 0.0))
    # ...to a stop 3 s later, held for good: 0.3 + 0.9 + 0.45 m.
    for t in (7.0, 8.0, 60.0):
        held, events = s.sample(t)
        assert held.ne_m == pytest.approx((1.65, 0.0)) and held.velocity_ne_m_s == (0.0, 0.0) and events == []
        assert held.depth_m == 5.0 and held.yaw_rate_rad_s == 0.0
    assert s.losses == 1
    s.accept(LINE, 61.0, (1.65, 0.0), 5.0, 0.0)
    ref, events = s.sample(61.0)
    assert events == [StreamResumed()] and not s.lost and ref.ne_m == (0.0, 0.0)


def test_a_stream_that_keeps_coming_is_never_lost():
    s = _stream(GUID_TIMEOUT=0.5)
    for i in range(100):
        s.accept(LINE, i * 0.4, (0.0, 0.0), 5.0, 0.0)
        assert s.sample(i * 0.4 + 0.39)[1] == []
    assert s.losses == 0 and s.accepted == 100


def test_stop_ends_the_trajectory():
    s = _stream()
    s.accept(LINE, 0.0, (0.0, 0.0), 5.0, 0.0)
    assert s.target_ne_m() == (0.0, 0.0)
    s.stop()
    assert not s.active and s.target_ne_m() is None


@pytest.mark.parametrize("sp, why", [
    (LINE, None),
    (TrajectorySetpoint(ne_m=(math.nan, 0.0)), "not finite"),
    (TrajectorySetpoint(yaw_rate_rad_s=math.inf), "not finite"),
    (TrajectorySetpoint(depth_m=-0.1), "depth out of range"),
    (TrajectorySetpoint(depth_m=101.0), "depth out of range"),
    (TrajectorySetpoint(velocity_ne_m_s=(0.6, 0.6), depth_rate_m_s=0.6), "too fast"),
    (TrajectorySetpoint(velocity_ne_m_s=(0.1, 0.0), accel_ne_m_s2=(0.4, 0.4)), "acceleration too large"),
])
def test_limits(sp, why):
    assert limits_violation(sp, 100.0, 1.0, 0.5) == why


def test_control_feeds_forward_the_trajectory_and_damps_only_the_velocity_error():
    model = load_nominal_model(ARCTIC)
    ctl = ControlLayer(registry(), Allocator(load_frame(ARCTIC)), model)
    moving = nav_state(u_m_s=0.3)                                     # on the reference, at its velocity
    sp = Setpoints(depth_m=5.0, heading_rad=0.0, hold_ne_m=(0.0, 0.0), hold_velocity_ne_m_s=(0.3, 0.0),
                   hold_ff_velocity_ne_m_s=(0.3, 0.0), hold_ff_accel_ne_m_s2=(0.1, 0.0))
    ctl.update(sp, moving, 0.02)
    surge = model.axes[0]
    drag = -surge.linear * 0.3 - surge.quadratic * 0.09
    assert ctl.wrench[0] == pytest.approx(drag + surge.inertia * 0.1, rel=1e-6)   # no feedback: no error
    assert ctl.wrench[1] == pytest.approx(0.0, abs=1e-9)
    # Heading east: the same north-going trajectory is a sway demand, on sway's own drag.
    ctl = ControlLayer(registry(), Allocator(load_frame(ARCTIC)), model)
    east = nav_state(yaw_rad=math.pi / 2)
    east = east.__class__(**{**east.__dict__, "velocity_ned_m_s": (0.3, 0.0, 0.0)})
    ctl.update(Setpoints(depth_m=5.0, heading_rad=math.pi / 2, hold_ne_m=(0.0, 0.0),
                         hold_velocity_ne_m_s=(0.3, 0.0), hold_ff_velocity_ne_m_s=(0.3, 0.0)), east, 0.02)
    sway = model.sway
    assert ctl.wrench[1] == pytest.approx(-(-sway.linear * 0.3 - sway.quadratic * 0.09), rel=1e-6)
    # Without a model: no force feed-forward, and a hold (no velocity) damps the motion.
    plain = ControlLayer(registry(), Allocator(load_frame(ARCTIC)))
    plain.update(sp, moving, 0.02)
    assert plain.wrench[0] == pytest.approx(0.0, abs=1e-9)
    plain.update(Setpoints(depth_m=5.0, heading_rad=0.0, hold_ne_m=(0.0, 0.0)), moving, 0.02)
    assert plain.wrench[0] < -10.0
