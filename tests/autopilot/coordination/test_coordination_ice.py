"""Under the ice (coordination/ice.py, failsafe.under_ice_response): the policy that turns SURFACE and the
GCS, EKF and thruster failsafes into ICE_RETURN, the guard that keeps every mode's depth below the ice,
the flown track, and ICE_RETURN's hold - return - surface, all pure (no sockets, no clock)."""

from __future__ import annotations

import pytest
from autopilot_stubs import nav_state, registry, vehicle

from autopilot.coordination.failsafe import decide, under_ice_response
from autopilot.coordination.faults import Action, FaultEvent
from autopilot.coordination.ice import FlownTrack, IceNotice, IceReturnMode, IceState
from autopilot.coordination.modes import ALT_HOLD, ICE_RETURN, MODE_CLASSES, POSHOLD, SURFACE, ModeManager, Setpoints


def _vehicle(**params):
    p = registry(ICE_ENABLE=1, **params)
    ctx = vehicle()
    ctx.ice = IceState(p)
    return p, ctx


def _manager(**params):
    p, ctx = _vehicle(**params)
    modes = ModeManager(p, context=ctx, mode_classes=(*MODE_CLASSES, IceReturnMode))
    modes.arm(True)
    modes.take_texts()
    return modes, ctx


def _up(ctx, t_s, draft_m, depth_m):
    """An upward range that sees ice (or the surface) at ``draft_m`` from a vehicle at ``depth_m``."""
    ctx.ice.observe_range(t_s, depth_m - ctx.ice.params["ICE_TOP_M"] - draft_m, depth_m, 100.0)


@pytest.mark.parametrize("fault, action, expect", [
    ("gcs", Action.SURFACE, Action.ICE_RETURN), ("gcs", Action.HOLD, Action.ICE_RETURN),
    ("ekf", Action.SURFACE, Action.ICE_RETURN), ("ekf", Action.CUT_THRUST, Action.ICE_RETURN),
    ("thruster", Action.SURFACE, Action.ICE_RETURN), ("thruster", Action.HOLD, Action.ICE_RETURN),
    ("dvl", Action.SURFACE, Action.ICE_RETURN),          # any SURFACE goes home under the ice
    ("dvl", Action.WARN, Action.WARN), ("gcs", Action.WARN, Action.WARN), ("gcs", Action.FIXED_PID, Action.FIXED_PID),
    # cut thrust floats the vehicle up into the canopy: never under the ice, whatever the fault
    ("depth_sensor", Action.CUT_THRUST, Action.ICE_RETURN), ("imu", Action.CUT_THRUST, Action.ICE_RETURN),
    ("sim_link", Action.CUT_THRUST, Action.ICE_RETURN), ("pilot", Action.CUT_THRUST, Action.ICE_RETURN),
    ("dvl", Action.HOLD, Action.HOLD),                    # a hold never rises: left as configured
    ("depth_sensor", Action.HOLD, Action.HOLD), ("imu", Action.FIXED_PID, Action.FIXED_PID),
])
def test_under_the_ice_surfacing_failsafes_become_ice_return(fault, action, expect):
    assert under_ice_response(fault, action, True) == expect
    assert under_ice_response(fault, action, False) == action          # open water: unchanged


def test_the_decision_says_the_changed_response():
    e = FaultEvent("gcs", True, Action.SURFACE, 100.0, 0.0, "Failsafe: GCS lost (surface)")
    d = decide([e], [Action.SURFACE], under_ice=True)
    assert d.reports[0].response == Action.ICE_RETURN and d.reports[0].text == "Failsafe: GCS lost (ice return)"
    assert d.reports[0].critical
    assert decide([e], [Action.SURFACE]).reports[0].response == Action.SURFACE


@pytest.mark.parametrize("fault, label", [("depth_sensor", "depth sensor"), ("imu", "IMU")])
def test_a_cut_thrust_fault_under_the_ice_returns_armed_and_says_so(fault, label):
    # The under-ice run of seed 1: "Failsafe: depth sensor (cut thrust)" disarmed the vehicle 79 m out
    # and it floated up under a ridge. Under the ice the same onset flies ICE_RETURN, armed.
    modes, ctx = _manager()
    e = FaultEvent(fault, True, Action.CUT_THRUST, 10.0, 0.0, f"Failsafe: {label} (cut thrust)")
    d = decide([e], [Action.CUT_THRUST], under_ice=ctx.ice.under_ice(10.0))
    (r,) = d.reports
    assert r.response == Action.ICE_RETURN and r.text == f"Failsafe: {label} (ice return)" and r.critical
    assert not modes.failsafe(r.response, nav_state(depth_m=16.4, time_s=10.0), True)
    assert modes.mode.number == ICE_RETURN and modes.armed
    modes2, ctx2 = _manager()                                          # in open water: cut thrust as configured
    ctx2.ice.observe_fix(10.0)
    d2 = decide([e], [Action.CUT_THRUST], under_ice=ctx2.ice.under_ice(10.5))
    assert d2.reports[0].response == Action.CUT_THRUST
    assert modes2.failsafe(d2.reports[0].response, nav_state(depth_m=0.5, time_s=10.5), True) and not modes2.armed


def test_unknown_water_counts_as_ice_open_water_from_the_sonar_or_a_fix():
    _, ctx = _vehicle(ICE_RNG_TMO_S=2.0, ICE_OPEN_M=0.5)
    ice = ctx.ice
    assert ice.under_ice(10.0)                                         # nothing known: ice
    _up(ctx, 10.0, 0.0, 5.0)                                           # the sonar sees the surface
    assert ice.open_above(10.5) and not ice.under_ice(10.5)
    assert ice.under_ice(13.0)                                         # that range is stale now
    ice.observe_fix(13.0)
    assert not ice.under_ice(14.0) and ice.under_ice(15.5)
    _up(ctx, 20.0, 1.5, 8.0)
    assert ice.under_ice(20.1) and ice.draft_m(20.1) == pytest.approx(1.5)


def test_ice_disabled_is_never_under_ice():
    p = registry(ICE_ENABLE=0)
    ice = IceState(p)
    assert not ice.under_ice(10.0) and ice.floor_m(10.0) is None


def test_the_guard_keeps_the_depth_below_the_ice_and_descends_when_the_range_is_below_the_standoff():
    _, ctx = _vehicle(ICE_STANDOFF_M=3.0, ICE_TOP_M=0.35)
    ice = ctx.ice
    _up(ctx, 10.0, 6.0, 8.0)                        # a keel at 6 m: top at 7.65, 1.65 m under it
    nav = nav_state(depth_m=8.0, time_s=10.1)
    sp, notice = ice.guard(Setpoints(depth_m=5.0), nav)
    assert sp.depth_m == pytest.approx(9.35, abs=0.01)                 # 6 + 3 + 0.35: down, not up to 5 m
    assert isinstance(notice, IceNotice) and notice.text.startswith(("Ice 1.6 m above", "Ice 1.7 m above"))
    assert ice.guard(Setpoints(depth_m=5.0), nav)[1] is None           # said once
    assert ice.guard(Setpoints(depth_m=12.0), nav) == (Setpoints(depth_m=12.0), None)   # deep enough: unchanged
    sp, _ = ice.guard(Setpoints(depth_m=None, heave_n=-20.0), nav)     # MANUAL pushing up: a depth is flown
    assert sp.depth_m == pytest.approx(9.35, abs=0.01)
    _up(ctx, 11.0, 0.0, 8.0)                        # the keel ends: the tracker lets go of it over a few pings
    assert ice.guard(Setpoints(depth_m=0.0), nav_state(depth_m=8.0, time_s=11.1))[0].depth_m > 5.0
    for k in range(1, 20):
        _up(ctx, 11.0 + 0.2 * k, 0.0, 8.0)
    assert ice.open_above(14.9)                                        # open water above: no floor
    assert ice.guard(Setpoints(depth_m=0.0), nav_state(depth_m=8.0, time_s=14.9))[0].depth_m == 0.0


def test_the_flown_track_marks_open_water_and_the_deepest_ice_between_points():
    track = FlownTrack()
    for k in range(5):
        track.observe(0.0, 0.0 + k, True, 0.0, 5.0)                    # in the hole: one point
    track.observe(0.0, 6.0, False, 1.5, 5.0)                           # the ice edge: a point at once
    for n in range(7, 30):
        track.observe(0.0, float(n), False, 9.0 if n == 17 else 1.5, 5.0)
    pts = track.points
    assert pts[0].open_water and not pts[1].open_water and pts[1].east_m == 6.0
    assert all(abs(b.east_m - a.east_m) <= 5.0 for a, b in zip(pts[1:], pts[2:]))
    assert max(p.draft_max_m for p in pts) == 9.0
    assert [p.east_m for p in track.way_back()][-1] == 0.0


def test_the_track_is_thinned_keeping_open_water_and_the_deepest_keel():
    track = FlownTrack()
    track.observe(0.0, 0.0, True, 0.0, 1.0)
    for n in range(1, 5000):
        track.observe(float(n), 0.0, False, 13.0 if n == 2500 else 1.5, 1.0)
    assert len(track.points) <= 4001
    assert track.points[0].open_water and max(p.draft_max_m for p in track.points) == 13.0


def test_surface_under_ice_becomes_ice_return_and_in_open_water_surfaces():
    modes, ctx = _manager()
    ctx.ice.observe_track(nav_state(depth_m=15.0, time_s=10.0), True)
    ok, _ = modes.set_mode(SURFACE, nav_state(depth_m=15.0, time_s=10.0), True)
    assert ok and modes.mode.number == ICE_RETURN
    assert "Under ice: SURFACE becomes ICE_RETURN" in modes.take_texts()
    _up(ctx, 20.0, 0.0, 15.0)                                          # now open water above
    modes.set_mode(SURFACE, nav_state(depth_m=15.0, time_s=20.1), True)
    assert modes.mode.number == SURFACE


def test_failsafe_ice_return_under_ice_and_surface_in_open_water():
    modes, ctx = _manager()
    assert not modes.failsafe(Action.ICE_RETURN, nav_state(depth_m=15.0, time_s=10.0), True)
    assert modes.mode.number == ICE_RETURN and modes.armed
    assert not modes.failsafe(Action.ICE_RETURN, nav_state(depth_m=15.0, time_s=11.0), True)   # already going
    modes2, ctx2 = _manager()
    ctx2.ice.observe_fix(10.0)                                         # at the surface in the hole
    modes2.failsafe(Action.ICE_RETURN, nav_state(depth_m=0.5, time_s=10.5), True)
    assert modes2.mode.number == SURFACE
    modes3, _ = _manager()                                             # no position: hold, never up
    modes3.failsafe(Action.ICE_RETURN, nav_state(depth_m=15.0, time_s=10.0), False)
    assert modes3.mode.number in (POSHOLD, ALT_HOLD) and modes3.armed


def _fly_out(ctx, modes):
    """Armed in the hole, then 60 m north at 13 m under the ice, a 10 m keel at 30 m."""
    ice = ctx.ice
    t = 0.0
    for n in range(0, 61):
        t = float(n)
        draft = 0.0 if n < 10 else (10.0 if 29 <= n <= 31 else 1.5)
        _up(ctx, t, draft, 13.0)
        ice.observe_track(nav_state(north_m=float(n), depth_m=13.0, time_s=t), True)
    return t


def test_ice_return_holds_then_flies_the_track_back_below_the_deepest_keel_then_surfaces_in_the_open():
    modes, ctx = _manager(ICE_HOLD_S=5.0, ICE_STANDOFF_M=3.0, ICE_TOP_M=0.35)
    t = _fly_out(ctx, modes)
    nav = nav_state(north_m=60.0, depth_m=13.0, time_s=t + 0.1)
    assert modes.set_mode(ICE_RETURN, nav, True)[0]
    events = modes.take_guidance_events()
    assert any("holding at 13.0 m" in e.text for e in events)
    sp = modes.run(nav_state(north_m=60.0, depth_m=13.0, time_s=t + 1.0))
    assert sp.hold_ne_m == (60.0, 0.0) and sp.depth_m == 13.0           # the hold: where it is, never higher
    _up(ctx, t + 5.5, 1.5, 13.0)
    sp = modes.run(nav_state(north_m=60.0, depth_m=13.0, time_s=t + 5.5, yaw_rad=0.0))
    mode = modes.mode
    assert mode.phase == "return"
    assert sp.depth_m == pytest.approx(10.0 + 3.0 + 0.35)              # below the 10 m keel it passed under
    assert sp.surge_speed_m_s > 0.0 and mode.target_ne_m()[0] <= 60.0   # on its way back south
    ctx.thrust_fault = True                                             # a thruster lost: slower, to keep yaw
    assert modes.run(nav_state(north_m=60.0, depth_m=13.0, time_s=t + 5.6)).surge_speed_m_s == pytest.approx(0.25)
    ctx.thrust_fault = False
    assert modes.run(nav_state(north_m=60.0, depth_m=13.0, time_s=t + 5.7)).surge_speed_m_s == pytest.approx(0.5)
    last = mode.executor.items[-1]
    assert ctx.to_ned(last.x, last.y) == pytest.approx((0.0, 0.0), abs=1e-6)   # the track's start, in the hole
    texts = [e.text for e in modes.take_guidance_events()]
    assert any("track points back at 13." in s for s in texts)
    # at 30 m under the keel, ice above: no surfacing
    _up(ctx, t + 60.0, 10.0, 13.35)
    modes.run(nav_state(north_m=30.0, depth_m=13.35, time_s=t + 60.0, yaw_rad=3.14))
    assert mode.phase == "return"
    # into the hole: open water above at the last open-water point -> surface, holding it
    for n in range(12, 7, -1):
        tt = t + 100.0 + (12 - n)
        _up(ctx, tt, 0.0 if n < 10 else 1.5, 13.35)
        sp = modes.run(nav_state(north_m=float(n), depth_m=13.35, time_s=tt + 0.05, yaw_rad=3.14))
    assert mode.phase == "surface" and sp.depth_m == 0.0 and sp.hold_ne_m is not None
    assert sp.hold_ne_m[0] < 10.0                                      # in the open water
    # ice over it on the way up (drifted under the edge): on back along the track, not up
    _up(ctx, tt + 1.0, 1.5, 6.0)
    sp = modes.run(nav_state(north_m=9.0, depth_m=6.0, time_s=tt + 1.05, yaw_rad=3.14))
    assert mode.phase == "return" and sp.depth_m == pytest.approx(13.35)


def test_ice_return_without_open_water_on_the_track_never_surfaces():
    modes, ctx = _manager(ICE_HOLD_S=0.0)
    for n in range(0, 30):
        _up(ctx, float(n), 1.5, 15.0)
        ctx.ice.observe_track(nav_state(north_m=float(n), depth_m=15.0, time_s=float(n)), True)
    modes.set_mode(ICE_RETURN, nav_state(north_m=29.0, depth_m=15.0, time_s=30.0), True)
    for k in range(200):
        tt = 31.0 + k
        n = max(29.0 - 0.5 * k, 0.0)
        _up(ctx, tt, 1.5, 15.0)
        sp = modes.run(nav_state(north_m=n, depth_m=15.0, time_s=tt, yaw_rad=3.14))
        assert sp.depth_m is not None and sp.depth_m >= 15.0 - 1e-9
    assert modes.mode.phase == "return"


def test_ice_return_without_a_flown_track_holds_for_good():
    modes, ctx = _manager(ICE_HOLD_S=1.0)
    modes.set_mode(ICE_RETURN, nav_state(north_m=50.0, depth_m=12.0, time_s=10.0), True)
    modes.take_guidance_events()
    sp = modes.run(nav_state(north_m=50.0, depth_m=12.0, time_s=12.0))
    assert [e.text for e in modes.take_guidance_events()] == ["Ice return: no flown track: holding"]
    for t in (13.0, 100.0, 1000.0):
        sp = modes.run(nav_state(north_m=50.0, depth_m=12.0, time_s=t))
        assert sp.hold_ne_m == (50.0, 0.0) and sp.depth_m == 12.0
