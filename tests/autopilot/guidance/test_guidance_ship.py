"""Seed 003's guidance: the path of segments and arcs, and L1 on the virtual ship."""

from __future__ import annotations

import math

import pytest

from autopilot.guidance.ship_path import PathError, ShipPath
from autopilot.guidance.virtual_ship import VirtualShip
from tools.ship_table1 import ARC_RADIUS_M, WAYPOINTS


def test_a_right_angle_corner_is_a_quarter_circle_tangent_to_both_legs():
    path = ShipPath([(0, 0), (0, 100), (100, 100)], 40.0)
    # two legs of 100 m, each short of the 40 m tangent length, and a quarter circle
    assert path.length_m == pytest.approx(2 * 60.0 + math.pi / 2 * 40.0)
    start_arc = path.point(60.0)
    assert (start_arc.x_m, start_arc.y_m) == pytest.approx((0.0, 60.0))
    mid = path.point(60.0 + math.pi / 4 * 40.0)
    # centre (40, 60): the arc's midpoint is 40 m from it, towards the corner
    assert math.hypot(mid.x_m - 40.0, mid.y_m - 60.0) == pytest.approx(40.0)
    assert mid.heading_rad == pytest.approx(math.pi / 4)     # east (pi/2) turning to north (0)
    assert mid.curvature_1_m == pytest.approx(-1 / 40.0)     # anticlockwise in NED
    end = path.point(path.length_m)
    assert (end.x_m, end.y_m, end.heading_rad) == pytest.approx((100.0, 100.0, 0.0), abs=1e-9)


def test_the_path_is_continuous_in_position_and_heading():
    path = ShipPath(WAYPOINTS, ARC_RADIUS_M)
    prev = path.point(0.0)
    s = 0.0
    while s < path.length_m:
        ds = min(1.0, path.length_m - s)
        s += ds
        q = path.point(s)
        assert math.hypot(q.x_m - prev.x_m, q.y_m - prev.y_m) == pytest.approx(ds, abs=1e-3)
        assert abs(math.remainder(q.heading_rad - prev.heading_rad, 2 * math.pi)) < 1.5e-3
        prev = q


def test_seed_003_waypoints_fit_a_1000_m_radius_exactly_and_no_more():
    path = ShipPath(WAYPOINTS, 1000.0)
    assert path.length_m == pytest.approx(13167.15, abs=0.1)
    with pytest.raises(PathError, match="does not fit between waypoints 1 and 2"):
        ShipPath(WAYPOINTS, 1001.0)


@pytest.mark.parametrize("waypoints, radius, message", [
    ([(0, 0)], 10.0, "at least two"),
    ([(0, 0), (0, 0), (5, 5)], 10.0, "coincide"),
    ([(0, 0), (10, 0), (10, 10)], 0.0, "positive"),
    ([(0, 0), (10, 0), (10, 10)], math.nan, "positive"),
    ([(0, 0), (100, 0), (100, 30), (0, 30)], 20.0, "between waypoints 2 and 3"),
])
def test_bad_paths_are_refused(waypoints, radius, message):
    with pytest.raises(PathError, match=message):
        ShipPath(waypoints, radius)


def test_projection_follows_a_path_that_crosses_itself_leg_by_leg():
    path = ShipPath(WAYPOINTS, ARC_RADIUS_M)
    # the figure-eight passes the origin at s = 0 and again half-way: the hint chooses
    s_cross = path.project((0.0, 0.0), path.length_m / 2)
    assert s_cross > 5000.0 and math.hypot(path.point(s_cross).x_m, path.point(s_cross).y_m) < 1e-6
    assert path.project((0.0, 0.0), 0.0) == pytest.approx(0.0, abs=1e-6)
    q = path.point(2500.0)
    off = (q.x_m - 30.0 * math.sin(q.heading_rad), q.y_m + 30.0 * math.cos(q.heading_rad))   # 30 m right
    assert path.project(off, 2450.0) == pytest.approx(2500.0, abs=0.01)
    assert path.cross_track_m(off, 2500.0) == pytest.approx(30.0)


def test_l1_on_an_arc_asks_exactly_the_centripetal_acceleration():
    """Seed 003's centripetal matching: on an arc of radius R, a_cmd = u^2 / R (and r_d = u / R)."""
    path = ShipPath([(0, 0), (0, 1000), (2000, 1000)], 1000.0)
    q = path.point(700.0)
    vs = VirtualShip(path, 6.0, start=(q.x_m, q.y_m, q.heading_rad))
    a, l1 = vs.accel_cmd(6.0)
    assert l1 == pytest.approx(vs.k_s * 6.0)
    assert a == pytest.approx(-36.0 / 1000.0, rel=1e-6)        # anticlockwise turn: negative in NED


def test_l1_distance_grows_with_the_distance_to_the_path():
    path = ShipPath([(0, 0), (0, 5000)], 10.0)
    vs = VirtualShip(path, 6.0, k_s=20.0, l1_floor_m=20.0, start=(-300.0, 100.0, math.pi / 2))
    a, l1 = vs.accel_cmd(6.0)
    assert l1 == pytest.approx(math.hypot(300.0, 20.0))        # l1 = sqrt(d^2 + e^2) > k u_d
    assert vs.path.cross_track_m((vs.x_m, vs.y_m), vs.s_m) == pytest.approx(300.0)   # south: right of east
    assert a < 0.0                                             # so it turns left, towards the path


def test_virtual_ship_converges_onto_the_path_and_stops_at_its_end():
    path = ShipPath([(0, 0), (0, 2000), (2000, 2000)], 1000.0)
    vs = VirtualShip(path, 6.0, start=(-40.0, 0.0, 0.0))       # 40 m off, heading 90 deg off the path
    worst_late = 0.0
    t = 0.0
    while not vs.state.done and t < 1000.0:
        st = vs.update((vs.x_m, vs.y_m), 0.05)
        t += 0.05
        if st.s_m > 500.0:
            worst_late = max(worst_late, abs(path.cross_track_m((st.x_m, st.y_m), st.s_m)))
    assert vs.state.done
    assert t == pytest.approx(path.length_m / 6.0, rel=0.1)
    assert worst_late < 2.0                           # straight, arc entry and the arc itself


def test_the_virtual_ship_keeps_ahead_of_a_real_ship_that_catches_up():
    path = ShipPath([(0, 0), (0, 5000)], 10.0)
    vs = VirtualShip(path, 6.0, lead_min_m=10.0, lead_gain_1_s=0.5)
    st = vs.update((0.0, 20.0), 0.1)                  # the real ship is 20 m past it
    assert st.speed_m_s == pytest.approx(6.0 + 0.5 * 30.0)


def test_a_speed_that_is_not_positive_is_refused():
    path = ShipPath([(0, 0), (0, 100)], 10.0)
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError):
            VirtualShip(path, bad)
