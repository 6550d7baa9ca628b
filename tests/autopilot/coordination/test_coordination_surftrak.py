"""SURFTRAK (ArduSub's mode 21) and the height hold under it (guidance/terrain.py): a height above the bottom
from the DVL's range; a lost range holds the depth (and says so), never a dive on a stale range; the
minimum height is never commanded away."""

from __future__ import annotations

import math

import pytest
from autopilot_stubs import nav_state, registry, vehicle

from autopilot.coordination.modes import SURFTRAK, ModeManager
from autopilot.guidance.terrain import HeightHold, RangeLost, RangeRestored
from autopilot.navigation.rangefinder import RangeReading, VerticalRange


def _manager(**params):
    ctx = vehicle()
    return ModeManager(registry(**params), context=ctx), ctx


def _range(ctx, t_s, range_m, depth_m):
    assert ctx.bottom.update(t_s, range_m, depth_m)


def test_holds_the_set_height_over_the_bottom_the_range_sees():
    modes, ctx = _manager(SURFTRAK_HGT_M=3.0, DH_SPEED_M_S=0.5)
    _range(ctx, 10.0, 8.0, 5.0)                               # bottom at 13 m
    assert modes.set_mode(SURFTRAK, nav_state(depth_m=5.0), True) == (True, "")
    assert modes.take_texts() == ["Mode SURFTRAK"]
    sp = modes.run(nav_state(depth_m=5.0, time_s=10.1))
    assert sp.depth_m == pytest.approx(10.0) and sp.surge_speed_m_s == 0.5
    # the bottom falls away at 0.1 m/s over successive pings: the set-point follows it, and moves at its rate
    for k in range(1, 60):
        t = 10.0 + 0.25 * k
        _range(ctx, t, 8.0 + 0.1 * (t - 10.0), 5.0)
        sp = modes.run(nav_state(depth_m=5.0, time_s=t))
    assert sp.depth_m == pytest.approx(13.0 + 0.1 * (t - 10.0) - 3.0, abs=0.05)
    assert sp.depth_rate_m_s == pytest.approx(0.1, abs=0.01)
    assert modes.take_guidance_events() == []                 # no range trouble: nothing said


def test_zero_set_height_holds_the_height_at_entry():
    modes, ctx = _manager(SURFTRAK_HGT_M=0.0)
    _range(ctx, 10.0, 4.2, 6.0)
    modes.set_mode(SURFTRAK, nav_state(depth_m=6.0), True)
    _range(ctx, 10.5, 5.2, 6.0)                                # the bottom 1 m deeper
    assert modes.run(nav_state(depth_m=6.0, time_s=10.5)).depth_m == pytest.approx(7.0, abs=0.3)


def test_lost_range_holds_the_current_depth_and_says_so_never_diving_on_the_stale_range():
    modes, ctx = _manager(SURFTRAK_HGT_M=3.0, SURFTRAK_TMO_S=1.0)
    _range(ctx, 10.0, 20.0, 5.0)                               # bottom at 25: asks for 22 m
    modes.set_mode(SURFTRAK, nav_state(depth_m=5.0), True)
    assert modes.run(nav_state(depth_m=5.0, time_s=10.2)).depth_m == pytest.approx(22.0)
    sp = modes.run(nav_state(depth_m=6.5, time_s=11.5))        # range 1.5 s old: stale
    assert sp.depth_m == pytest.approx(6.5)                    # the depth it is at, not 22 m
    assert modes.take_guidance_events() == [RangeLost(6.5)]
    assert "holding depth 6.5" in RangeLost(6.5).text
    sp = modes.run(nav_state(depth_m=6.8, time_s=12.0))
    assert sp.depth_m == pytest.approx(6.5) and modes.take_guidance_events() == []    # said once, held
    _range(ctx, 12.2, 10.0, 6.8)
    sp = modes.run(nav_state(depth_m=6.8, time_s=12.3))
    assert sp.depth_m == pytest.approx(13.8) and modes.take_guidance_events() == [RangeRestored(10.0)]


def test_no_range_at_entry_holds_depth_until_one_comes():
    modes, ctx = _manager(SURFTRAK_HGT_M=0.0)
    modes.set_mode(SURFTRAK, nav_state(depth_m=4.0), True)
    sp = modes.run(nav_state(depth_m=4.0, time_s=10.0))
    assert sp.depth_m == pytest.approx(4.0)
    _range(ctx, 10.3, 6.0, 4.1)
    assert modes.run(nav_state(depth_m=4.1, time_s=10.4)).depth_m == pytest.approx(4.1)   # holds the 6 m it got


def test_the_minimum_height_is_never_commanded_away():
    params = registry(SURFTRAK_MIN_M=1.5)
    hold = HeightHold(params)
    # asked for 0.5 m: it holds 1.5 m
    sp, _ = hold.update(10.0, 5.0, RangeReading(10.0, 3.0, 8.0), 0.5)
    assert sp.depth_m == pytest.approx(6.5)
    # a bottom rising fast (the tracker lags it): the newest raw sample bounds the set-point
    for k in range(1, 40):
        t = 10.0 + 0.25 * k
        bottom = 8.0 - 0.3 * (t - 10.0) if t < 15.0 else 6.5 - 2.0         # then a 2 m step up
        sp, _ = hold.update(t, 5.0, RangeReading(t, bottom - 5.0, bottom), 3.0)
        assert sp.depth_m <= bottom - 1.5 + 1e-9
    assert sp.depth_m <= 4.5 - 1.5 + 1e-9


def test_bottom_range_refuses_what_is_not_a_range():
    b = VerticalRange()
    assert not b.update(1.0, math.nan, 5.0)                    # UINT16_MAX "unknown" arrives as nan
    assert not b.update(1.0, 80.0, 5.0, max_m=75.0)
    assert not b.update(1.0, -1.0, 5.0)
    assert b.refused == 3 and b.reading is None
    assert b.update(2.0, 3.0, 5.0) and b.reading == RangeReading(2.0, 3.0, 8.0)


def test_auto_flies_terrain_frame_items_at_a_height_above_the_bottom():
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    from autopilot.coordination.modes import AUTO
    from autopilot.guidance.executor import ItemReached
    from autopilot.mission.items import NAV_WAYPOINT, MissionItem

    modes, ctx = _manager(WPNAV_PRED=0, SURFTRAK_MIN_M=1.0)
    lat, lon = ctx.to_geo(50.0, 0.0)
    ctx.mission_store.replace([MissionItem(0, mavlink.MAV_FRAME_GLOBAL, NAV_WAYPOINT),
                               MissionItem(1, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, NAV_WAYPOINT, param2=3.0,
                                           x=lat, y=lon, z=4.0)])
    _range(ctx, 10.0, 10.0, 5.0)                               # bottom at 15 m: 4 m up is 11 m
    assert modes.set_mode(AUTO, nav_state(depth_m=5.0), True, True)[0]
    sp = modes.run(nav_state(depth_m=5.0, time_s=10.1))
    assert sp.depth_m == pytest.approx(11.0) and sp.surge_speed_m_s > 0
    # at the waypoint but 6 m up: not reached until the height is within WPNAV_DEPTH_TOL
    _range(ctx, 20.0, 6.0, 9.0)
    modes.run(nav_state(north_m=50.0, depth_m=9.0, time_s=20.0))
    assert not [e for e in modes.take_guidance_events() if isinstance(e, ItemReached)]
    _range(ctx, 30.0, 4.1, 10.9)
    modes.run(nav_state(north_m=50.0, depth_m=10.9, time_s=30.0))
    assert ItemReached(1) in modes.take_guidance_events()
    # range lost on the hold after it: the depth is held, and said
    sp = modes.run(nav_state(north_m=50.0, depth_m=10.8, time_s=35.0))
    assert sp.depth_m == pytest.approx(10.8) and RangeLost(10.8) in modes.take_guidance_events()
