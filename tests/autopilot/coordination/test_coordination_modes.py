"""Modes and the mode manager (autopilot/coordination/modes.py): enter/run/exit, one outbox for
the modes' events, arming, and the failsafe responses applied to the mode."""

from __future__ import annotations

from autopilot_stubs import nav_state, registry, vehicle
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.coordination.faults import Action
from autopilot.coordination.modes import (
    ALT_HOLD,
    AUTO,
    DEPTH,
    GUIDED,
    MANUAL,
    POSHOLD,
    STABILIZE,
    SURFACE,
    SURGE,
    YAW,
    ModeManager,
    PosHoldMode,
    controllable,
)
from autopilot.guidance.executor import CurrentChanged, ItemReached
from autopilot.mission.items import NAV_WAYPOINT, MissionItem


def _manager(state=None, **navigator):
    ctx = vehicle(state, **navigator)
    return ModeManager(registry(WPNAV_PRED=0), context=ctx), ctx


def _mission(ctx, *north_m):
    items = [MissionItem(0, mavlink.MAV_FRAME_GLOBAL, NAV_WAYPOINT)]         # home
    for i, n in enumerate(north_m, start=1):
        lat, lon = ctx.to_geo(n, 0.0)
        items.append(MissionItem(i, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, NAV_WAYPOINT, param2=3.0, x=lat, y=lon,
                                 z=-5.0))
    ctx.mission_store.replace(items)


def test_auto_refuses_without_a_mission_and_keeps_the_mode():
    modes, _ = _manager()
    ok, why = modes.set_mode(AUTO, nav_state(), True, True)
    assert not ok and why == "AUTO refused to start" and modes.mode.number == MANUAL
    assert modes.take_texts() == [] and modes.take_guidance_events() == []


def test_set_mode_checks_what_the_mode_needs():
    modes, _ = _manager()
    assert modes.set_mode(ALT_HOLD, None, False) == (False, "ALT_HOLD needs a navigation solution")
    assert modes.set_mode(POSHOLD, nav_state(), True, False) == (False, "POSHOLD needs a position (no origin yet)")
    assert modes.set_mode(42, nav_state(), True) == (False, "mode 42 is not supported")
    assert modes.set_mode(ALT_HOLD, nav_state(), True) == (True, "")
    assert modes.take_texts() == ["Mode ALT_HOLD"]


def test_entering_auto_returns_its_events_to_the_outbox():
    modes, ctx = _manager()
    _mission(ctx, 50.0, 100.0)
    assert modes.set_mode(AUTO, nav_state(), True, True)[0]
    assert modes.take_guidance_events() == [CurrentChanged(1)]
    assert modes.take_guidance_events() == []                   # drained once


def test_item_reached_just_before_a_mode_change_is_not_stranded():
    """The issue's bug: AUTO's ItemReached, produced in the control task, reached the ground
    station only if AUTO was still the mode at the next coordination."""
    modes, ctx = _manager()
    _mission(ctx, 1.0, 100.0)                                   # item 1 within its 3 m radius
    here = nav_state()
    assert modes.set_mode(AUTO, here, True, True)[0]
    modes.run(here)                                             # the control task: item 1 reached
    assert modes.set_mode(POSHOLD, here, True, True)[0]        # a GCS command before coordination
    events = modes.take_guidance_events()
    assert ItemReached(1) in events and CurrentChanged(2) in events
    assert modes.take_texts() == ["Mode AUTO", "Mode POSHOLD"]


def test_exit_runs_when_another_mode_takes_over_only():
    modes, _ = _manager()
    exits = []
    hold = modes.modes[ALT_HOLD]
    hold.exit = lambda: exits.append(hold.name) or ["left"]
    here = nav_state()
    modes.set_mode(ALT_HOLD, here, True)
    modes.set_mode(ALT_HOLD, here, True)                        # the same mode again: entered, not exited
    assert exits == []
    modes.set_mode(POSHOLD, here, True)
    assert exits == ["ALT_HOLD"] and modes.take_guidance_events() == ["left"]


def test_run_returns_setpoints_and_events_from_every_mode():
    modes, ctx = _manager()
    here = nav_state(depth_m=3.0, yaw_rad=0.5)
    for number in modes.modes:
        if number == AUTO:
            _mission(ctx, 50.0)
        assert modes.set_mode(number, here, True, True)[0], number
        setpoints, events = modes.mode.run(here)
        assert isinstance(events, list)
    assert modes.mode.number == GUIDED and setpoints.depth_m == 3.0


def test_poshold_without_a_context_holds_depth_and_heading():
    mode = PosHoldMode(registry(), None)
    assert mode.enter(nav_state(north_m=4.0, depth_m=2.0, yaw_rad=1.0)) == []
    sp, events = mode.run(nav_state())
    assert (sp.depth_m, sp.heading_rad, sp.hold_ne_m, events) == (2.0, 1.0, (4.0, 0.0), [])


def test_failsafe_responses_escalate_and_need_an_armed_vehicle():
    modes, _ = _manager()
    here = nav_state()
    assert not modes.failsafe(Action.HOLD, here, True) and modes.mode.number == MANUAL   # disarmed: nothing
    modes.arm(True)
    assert not modes.failsafe(Action.HOLD, here, True) and modes.mode.number == POSHOLD
    assert not modes.failsafe(Action.SURFACE, here, True) and modes.mode.number == SURFACE
    assert not modes.failsafe(Action.WARN, here, True) and modes.armed
    assert modes.take_texts() == ["Armed", "Mode POSHOLD (failsafe)", "Mode SURFACE"]
    # No navigation: it cannot hold or surface under control, so it cuts thrust.
    assert modes.failsafe(Action.HOLD, None, False) and not modes.armed
    assert modes.take_texts() == ["Disarmed"]


def test_set_current_reaches_auto_only():
    modes, ctx = _manager()
    _mission(ctx, 50.0, 100.0)
    here = nav_state()
    modes.set_current(2, here, False)                           # MANUAL: nothing to do
    assert modes.take_guidance_events() == []
    modes.set_mode(AUTO, here, True, True)
    modes.take_guidance_events()
    modes.set_current(2, here, False)
    assert modes.take_guidance_events() == [CurrentChanged(2)]


def test_mission_speed_goes_to_every_executor():
    modes, _ = _manager()
    modes.set_mission_speed(0.3)
    assert modes.modes[AUTO].executor.speed_m_s == 0.3 and modes.modes[GUIDED].executor.speed_m_s == 0.3


def test_a_mode_that_needs_an_axis_the_frame_lacks_is_refused():
    # The torpedo of seed 002: surge, pitch and yaw only (X, M, N): no sway; depth by pitch.
    torpedo = (300.0, 0.0, 0.0, 0.0, 500.0, 500.0)
    assert controllable(torpedo) == frozenset({SURGE, 4, YAW, DEPTH})
    modes = ModeManager(registry(), context=vehicle(), axes=controllable(torpedo))
    assert modes.set_mode(POSHOLD, nav_state(), True, True) == (False, "POSHOLD needs sway control: "
                                                                       "this vehicle has none")
    assert modes.set_mode(ALT_HOLD, nav_state(), True) == (True, "")
    # Surge and yaw only (no heave, no pitch moment): no depth at all.
    modes = ModeManager(registry(), context=vehicle(), axes=controllable((300.0, 0.0, 0.0, 0.0, 0.0, 500.0)))
    assert modes.set_mode(ALT_HOLD, nav_state(), True)[1] == "ALT_HOLD needs depth control: this vehicle has none"
    assert modes.mode.number == MANUAL and modes.set_mode(STABILIZE, nav_state(), True) == (True, "")
    modes.arm(True)
    # A failsafe cannot hold or surface under control on it: it cuts thrust (the vehicle floats up).
    assert modes.failsafe(Action.HOLD, nav_state(), True) and not modes.armed
    arctic = ModeManager(registry(), context=vehicle(), axes=controllable((1.0, 1.0, 1.0, 0.0, 1.0, 1.0)))
    assert arctic.set_mode(POSHOLD, nav_state(), True, True) == (True, "")
