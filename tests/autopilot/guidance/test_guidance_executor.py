"""MissionExecutor on a simple hover-capable kinematic vehicle."""

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

import autopilot.guidance as guidance
from autopilot.guidance import CurrentChanged, ItemReached, LocalFrame, MissionExecutor, MissionFinished, NavInput
from autopilot.mathutil import wrap_pi
from autopilot.mission.items import (
    CONDITION_DELAY,
    DO_CHANGE_SPEED,
    DO_JUMP,
    NAV_DELAY,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_UNLIM,
    NAV_RETURN_TO_LAUNCH,
    NAV_WAYPOINT,
    MissionItem,
)
from autopilot.params import ParamRegistry

FRAME = LocalFrame(59.9, 10.7)
REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
MIS = mavlink.MAV_FRAME_MISSION
DT = 0.2


def wp(seq, n, e, depth=2.0, hold_s=0.0, radius=2.0, command=NAV_WAYPOINT):
    lat, lon = FRAME.to_geo(n, e)
    return MissionItem(seq, REL, command, param1=hold_s, param2=radius, x=lat, y=lon, z=-depth)


def do(seq, command, p1=0.0, p2=0.0):
    return MissionItem(seq, MIS, command, param1=p1, param2=p2)


class Sub:
    """Heading lag 1 s, speed as asked, depth rate <= 0.5 m/s, station keeping at <= 0.5 m/s."""

    def __init__(self, n=0.0, e=0.0, depth=0.0, yaw=0.0):
        self.n, self.e, self.depth, self.yaw, self.t = n, e, depth, yaw, 0.0

    def nav(self):
        return NavInput(self.t, self.n, self.e, self.depth, self.yaw, 1.0)

    def step(self, sp):
        if sp.hold_ne_m is not None:
            dn, de = sp.hold_ne_m[0] - self.n, sp.hold_ne_m[1] - self.e
            dist = math.hypot(dn, de)
            v = min(0.5, dist) / dist if dist > 1e-9 else 0.0
            self.n += v * dn * DT
            self.e += v * de * DT
        else:
            self.yaw = wrap_pi(self.yaw + (wrap_pi(sp.heading_rad - self.yaw) + sp.yaw_rate_rad_s) * DT)
            self.n += sp.surge_speed_m_s * math.cos(self.yaw) * DT
            self.e += sp.surge_speed_m_s * math.sin(self.yaw) * DT
        self.depth += max(-0.5 * DT, min(0.5 * DT, sp.depth_m - self.depth))
        self.t += DT


def run(items, seconds=600.0, sub=None, params=None, stop_when_finished=True, ex=None):
    sub = sub or Sub()
    ex = ex or MissionExecutor(FRAME.to_ned, params)
    ex.load(items)
    log = [(sub.t, e) for e in ex.start(sub.nav())]
    trace = []
    for _ in range(int(seconds / DT)):
        sp, events = ex.update(sub.nav())
        log += [(sub.t, e) for e in events]
        trace.append((sub.t, sub.n, sub.e, sub.depth, sp))
        sub.step(sp)
        if stop_when_finished and ex.finished:
            break
    return ex, sub, log, trace


def reached(log):
    return [e.seq for _, e in log if isinstance(e, ItemReached)]


def times(log, kind, seq):
    return [t for t, e in log if isinstance(e, kind) and e.seq == seq]


def test_sequences_waypoints_and_reaches_them_in_order():
    items = [wp(0, 40, 0, depth=3), wp(1, 40, 40, depth=6), wp(2, 0, 40, depth=6)]
    ex, sub, log, trace = run(items)
    assert reached(log) == [0, 1, 2]
    assert [e.seq for _, e in log if isinstance(e, CurrentChanged)] == [0, 1, 2]
    assert isinstance(log[-1][1], MissionFinished) and ex.finished
    assert math.hypot(sub.n - 0, sub.e - 40) < 2.5 and abs(sub.depth - 6) < 0.6
    sp, _ = ex.update(sub.nav())
    assert sp.hold_ne_m == pytest.approx((0.0, 40.0), abs=1e-6)   # holds the last waypoint
    # Each waypoint was reached near where it is.
    for seq, (n, e) in enumerate([(40, 0), (40, 40), (0, 40)]):
        t = times(log, ItemReached, seq)[0]
        row = min(trace, key=lambda r: abs(r[0] - t))
        assert math.hypot(row[1] - n, row[2] - e) < 3.0


def test_depth_profile_between_waypoints():
    items = [wp(0, 0, 0, depth=0, radius=1), wp(1, 100, 0, depth=10)]
    ex, sub, log, trace = run(items)
    mid = [r for r in trace if 45 < r[1] < 55 and r[4].seq == 1]
    assert mid and all(abs(r[4].depth_m - 5.0) < 1.0 for r in mid)   # halfway: halfway down


def test_waypoint_needs_depth_before_it_counts():
    items = [wp(0, 10, 0, depth=20, radius=3)]
    ex, sub, log, trace = run(items)
    t = times(log, ItemReached, 0)[0]
    assert t >= (20 - 0.5) / 0.5 - DT                # the depth rate sets the arrival: 39 s, not 10 s
    row = min(trace, key=lambda r: abs(r[0] - t))
    assert abs(row[3] - 20) <= 0.5 + 1e-9


def test_do_jump_repeats():
    items = [wp(0, 20, 0), wp(1, 20, 20), do(2, DO_JUMP, 0, 2), wp(3, 0, 0)]
    ex, sub, log, _ = run(items, seconds=1200)
    assert reached(log) == [0, 1, 0, 1, 0, 1, 3]
    assert ex.finished


def test_do_jump_counters_reset_on_request():
    items = [wp(0, 20, 0), do(1, DO_JUMP, 0, 1), wp(2, 0, 0)]
    ex, sub, log, _ = run(items)
    assert reached(log) == [0, 0, 2]
    ex.set_current(0, sub.nav(), reset=True)
    log2 = []
    for _ in range(3000):
        sp, ev = ex.update(sub.nav())
        log2 += [(sub.t, e) for e in ev]
        sub.step(sp)
        if ex.finished:
            break
    assert reached(log2) == [0, 0, 2]


def test_hold_time_and_condition_delay_and_nav_delay():
    items = [wp(0, 20, 0, hold_s=5.0), wp(1, 40, 0), do(2, CONDITION_DELAY, 10.0), wp(3, 40, 20),
             do(4, NAV_DELAY, 7.0), wp(5, 0, 20)]
    ex, sub, log, trace = run(items)
    assert reached(log) == [0, 1, 3, 4, 5]
    arrive0 = next(r[0] for r in trace if math.hypot(r[1] - 20, r[2]) <= 2.0)
    assert times(log, ItemReached, 0)[0] - arrive0 == pytest.approx(5.0, abs=2 * DT)
    start2 = times(log, CurrentChanged, 2)[0]
    assert times(log, CurrentChanged, 3)[0] - start2 == pytest.approx(10.0, abs=2 * DT)
    during = [r for r in trace if start2 <= r[0] < start2 + 10]
    assert all(math.hypot(r[1] - 40, r[2]) < 3.0 for r in during)          # waits at waypoint 1
    assert all(r[4].hold_ne_m == pytest.approx((40.0, 0.0), abs=1e-6) for r in during[1:])
    start4 = times(log, CurrentChanged, 4)[0]
    assert times(log, ItemReached, 4)[0] - start4 == pytest.approx(7.0, abs=2 * DT)


def test_change_speed():
    items = [wp(0, 20, 0), do(1, DO_CHANGE_SPEED, 1, 0.4), wp(2, 40, 0), do(3, DO_CHANGE_SPEED, 1, -1), wp(4, 60, 0)]
    ex, sub, log, trace = run(items)
    speeds = {r[4].seq: r[4].surge_speed_m_s for r in trace if r[4].hold_ne_m is None}
    assert speeds[0] == pytest.approx(0.5) and speeds[2] == 0.4 and speeds[4] == 0.4   # WPNAV_SPEED, then 0.4 kept


def test_loiter_time_and_unlimited():
    items = [wp(0, 10, 0, depth=1, hold_s=12.0, command=NAV_LOITER_TIME),
             MissionItem(1, REL, NAV_LOITER_UNLIM, x=FRAME.to_geo(0, 10)[0], y=FRAME.to_geo(0, 10)[1], z=-1.0),
             wp(2, 0, 0, depth=1)]
    ex, sub, log, trace = run(items, seconds=200)
    assert reached(log) == [0] and ex.current_seq == 1 and not ex.finished
    arrive0 = next(r[0] for r in trace if math.hypot(r[1] - 10, r[2]) <= 3.0)
    assert times(log, ItemReached, 0)[0] - arrive0 == pytest.approx(12.0, abs=2 * DT)
    held = [r for r in trace if r[4].seq == 1 and r[4].hold_ne_m is not None]
    assert held and all(r[4].surge_speed_m_s == 0.0 for r in held)
    events = ex.set_current(2, sub.nav())
    assert events == [CurrentChanged(2)]
    for _ in range(2000):
        sp, ev = ex.update(sub.nav())
        sub.step(sp)
        if ex.finished:
            break
    sp, _ = ex.update(sub.nav())
    assert ex.finished and sp.hold_ne_m == pytest.approx((0.0, 0.0), abs=1e-6)


def test_rtl_goes_home_then_surfaces():
    items = [wp(0, 30, 30, depth=8), MissionItem(1, MIS, NAV_RETURN_TO_LAUNCH)]
    ex, sub, log, trace = run(items)
    assert reached(log) == [0, 1] and ex.finished
    assert math.hypot(sub.n, sub.e) < 3.5 and sub.depth <= 0.45   # WPNAV_SURF_DEPTH
    way_home = [r for r in trace if r[4].seq == 1 and math.hypot(r[1], r[2]) > 5]
    assert way_home and all(r[4].depth_m == pytest.approx(8.0, abs=0.6) for r in way_home)


def test_land_surfaces_where_it_is():
    items = [wp(0, 20, 0, depth=5), MissionItem(1, REL, NAV_LAND, x=0.0, y=0.0)]
    ex, sub, log, trace = run(items)
    assert reached(log) == [0, 1] and sub.depth <= 0.45
    assert math.hypot(sub.n - 20, sub.e) < 3.0


def test_home_entry_is_skipped():
    home_lat, home_lon = FRAME.to_geo(500, 500)
    items = [MissionItem(0, mavlink.MAV_FRAME_GLOBAL, NAV_WAYPOINT, 1, 1, x=home_lat, y=home_lon, z=40.0),
             wp(1, 15, 0)]
    ex, sub, log, _ = run(items)
    assert [e.seq for _, e in log if isinstance(e, CurrentChanged)] == [1]
    assert reached(log) == [1] and math.hypot(sub.n, sub.e) < 20


@pytest.mark.parametrize("law", [0, 1])
def test_live_params_select_law(law):
    reg = ParamRegistry(guidance.PARAMS)
    reg.set("WPNAV_LAW", law)
    ex, sub, log, _ = run([wp(0, 60, 10), wp(1, 60, 60)], params=reg)
    assert reached(log) == [0, 1]
    assert type(ex._laws[law]).__name__ == ("L1Guidance" if law == 0 else "LosGuidance")
    assert ex.last_output is not None and ex._law_id == law


def test_speed_param_is_live_until_a_change_speed():
    reg = ParamRegistry(guidance.PARAMS)
    ex = MissionExecutor(FRAME.to_ned, reg)
    ex.load([wp(0, 100, 0)])
    sub = Sub()
    ex.start(sub.nav())
    assert ex.update(sub.nav())[0].surge_speed_m_s == pytest.approx(0.5)
    reg.set("WPNAV_SPEED", 1.5)
    sub.step(ex.update(sub.nav())[0])
    assert ex.update(sub.nav())[0].surge_speed_m_s == 1.5


def test_resume_at_a_seq_and_set_current_before_start():
    items = [wp(0, 20, 0), wp(1, 20, 20), wp(2, 0, 20)]
    ex = MissionExecutor(FRAME.to_ned)
    ex.load(items)
    sub = Sub()
    assert ex.set_current(1, sub.nav()) == [CurrentChanged(1)]      # not started: starts there
    log = []
    for _ in range(3000):
        sp, ev = ex.update(sub.nav())
        log += [(sub.t, e) for e in ev]
        sub.step(sp)
        if ex.finished:
            break
    assert reached(log) == [1, 2]


@pytest.mark.parametrize("law", [0, 1])
def test_laws_steer_the_course_over_the_ground_when_crabbing(law):
    """In a cross current the vehicle points upstream of its track (crab). Guidance works on the
    course: a vehicle on the path whose course runs along it gets the path as its course and no
    turn, whatever its heading; judged on its heading, it would be turned off the line."""
    reg = ParamRegistry(guidance.PARAMS)
    reg.set("WPNAV_LAW", law)
    ex = MissionExecutor(FRAME.to_ned, reg)
    ex.load([wp(0, 0, 0, depth=2.0), wp(1, 200, 0, depth=2.0)])
    crab = math.radians(-36.0)
    on_path = [NavInput(0.2 * k, 20.0 + 0.1 * k, 0.0, 2.0, crab, 0.5, 0.0) for k in range(50)]
    ex.start(on_path[0], 1)
    sps = [ex.update(n)[0] for n in on_path]
    assert all(abs(wrap_pi(sp.heading_rad)) < 1e-6 and abs(sp.yaw_rate_rad_s) < 1e-6 for sp in sps[1:])
    assert all(sp.cross_track_m == pytest.approx(0.0, abs=1e-9) for sp in sps)
    # Without a course (too slow to tell), the heading stands in for it, as before.
    slow = NavInput(10.0, 25.0, 0.0, 2.0, crab, 0.05, None)
    assert slow.course_or_yaw_rad == crab


def test_crab_angle_from_the_current_estimate_holds_the_course_and_survives_a_turn():
    """AUTO's crab compensation on a vehicle with a perfect heading loop, 1 knot through the water,
    a 0.3 m/s current across its lanes: the course over ground converges onto the lane, and after a
    turn onto the opposite lane the vehicle points upstream at once (a filtered sideslip would
    point it downstream, the old side, until it re-converged)."""
    from types import SimpleNamespace

    from autopilot.coordination.modes import CrabCompensation

    crab = CrabCompensation({"WPNAV_CRAB_TC": 20.0})
    u_w, current = 0.514, (0.0, 0.3)
    psi, t = 0.0, 0.0

    def nav(psi, t):
        vn = u_w * math.cos(psi) + current[0]
        ve = u_w * math.sin(psi) + current[1]
        body = (vn * math.cos(psi) + ve * math.sin(psi), -vn * math.sin(psi) + ve * math.cos(psi), 0.0)
        return SimpleNamespace(time_s=t, velocity_ned_m_s=(vn, ve, 0.0), velocity_body_m_s=body, yaw_rad=psi)

    def course(psi):
        return math.atan2(u_w * math.sin(psi) + current[1], u_w * math.cos(psi) + current[0])

    def step(course_rad):
        n = nav(psi, t)
        crab.observe(n)
        return crab.heading(course_rad, n)

    for _ in range(3000):                                    # 300 s north
        psi = step(0.0)
        t += 0.1
    crab_deg = math.degrees(math.asin(0.3 / u_w))
    assert math.degrees(wrap_pi(psi)) == pytest.approx(-crab_deg, abs=1.0)
    assert abs(math.degrees(course(psi))) < 1.0
    first = crab.heading(math.pi, nav(psi, t))               # the next lane runs south
    assert math.degrees(wrap_pi(first - math.pi)) == pytest.approx(crab_deg, abs=3.0)
    for _ in range(3000):
        t += 0.1
        psi = step(math.pi)
    assert abs(math.degrees(wrap_pi(course(psi) - math.pi))) < 1.0
    assert crab.current_ne_m_s == pytest.approx(list(current), abs=0.05)   # both components, after the turn


def test_a_speed_through_the_water_shows_the_current_along_the_hull_without_a_turn():
    """With the surge through the water known (the predictor's speed log), one straight leg gives
    both components of the current; from the sway alone only the one across the hull is seen."""
    from types import SimpleNamespace

    from autopilot.coordination.modes import CrabCompensation

    u_w, current, psi = 0.514, (0.2, 0.3), math.radians(40.0)
    vn = u_w * math.cos(psi) + current[0]
    ve = u_w * math.sin(psi) + current[1]
    body = (vn * math.cos(psi) + ve * math.sin(psi), -vn * math.sin(psi) + ve * math.cos(psi), 0.0)
    with_log, sway_only = CrabCompensation({"WPNAV_CRAB_TC": 10.0}), CrabCompensation({"WPNAV_CRAB_TC": 10.0})
    for k in range(1200):                                    # 120 s on one heading
        n = SimpleNamespace(time_s=0.1 * k, velocity_ned_m_s=(vn, ve, 0.0), velocity_body_m_s=body, yaw_rad=psi)
        with_log.observe(n, water_u_m_s=u_w)
        sway_only.observe(n)
    assert with_log.current_ne_m_s == pytest.approx(list(current), abs=0.01)
    assert math.hypot(sway_only.current_ne_m_s[0] - current[0], sway_only.current_ne_m_s[1] - current[1]) > 0.1
