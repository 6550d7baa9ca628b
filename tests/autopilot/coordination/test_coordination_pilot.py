"""The pilot's sticks (autopilot/coordination/pilot.py) and the modes that fly them
(coordination/modes.py), the control layer's open-loop axes, and the dispatcher's checks on who
sends them (links/commands.py): ArduSub's conventions, built without sockets."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import pytest
from autopilot_stubs import nav_state, registry, vehicle
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.control.allocation import Allocator, load_frame
from autopilot.control.layer import ControlLayer
from autopilot.coordination.modes import ALT_HOLD, MANUAL, POSHOLD, STABILIZE, ModeManager, Setpoints
from autopilot.coordination.pilot import NEUTRAL, PilotInput, Sticks, from_manual_control, from_rc_override
from autopilot.links.commands import CommandDispatcher
from autopilot.mission.protocol import MissionProtocol

MAV = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
FRAME = Path(__file__).resolve().parents[3] / "params" / "frames" / "arctic.yaml"


def test_manual_control_axes_in_ardusubs_ranges():
    counts = Counter()
    s = from_manual_control(1000, -500, 1000, 250, 0b101, counts)
    assert (s.x, s.y, s.z, s.r, s.buttons) == (1.0, -0.5, 1.0, 0.25, 0b101)
    assert from_manual_control(0, 0, 500, 0, 0, counts).neutral          # z's neutral is 500
    assert from_manual_control(0, 0, 0, 0, 0, counts).z == -1.0          # 0 is full down
    assert not counts


def test_out_of_range_sticks_are_clamped_and_counted_and_unused_axes_are_neutral():
    counts = Counter()
    s = from_manual_control(30000, -2000, 1500, 32767, 0, counts)
    assert (s.x, s.y, s.z, s.r) == (1.0, -1.0, 1.0, 0.0)                  # INT16_MAX: axis not used
    assert counts["clamped"] == 3


def test_rc_override_on_ardusubs_channel_map():
    counts = Counter()
    # ch3 throttle, ch4 yaw, ch5 forward, ch6 lateral; 1500 neutral, 400 us half range
    s = from_rc_override([1500, 1500, 1700, 1300, 1900, 1100, 0, 0], NEUTRAL, counts)
    assert (s.x, s.y, s.z, s.r) == (1.0, -1.0, 0.5, -0.5)
    kept = from_rc_override([0, 0, 65535, 0, 65535, 2500, 0, 0], s, counts)
    assert (kept.x, kept.z) == (1.0, 0.5)                                 # UINT16_MAX: unchanged
    assert kept.r == 0.0 and kept.y == 1.0 and counts["clamped"] == 1     # 0: released; 2500 us clamped


def test_pilot_input_times_out_to_neutral_and_rearm_forgets():
    p = PilotInput()
    assert not p.lost(100.0, 3.0) and p.current(100.0, 3.0) is NEUTRAL   # no input yet: not lost
    p.accept(Sticks(x=0.5), 10.0)
    assert p.current(12.9, 3.0).x == 0.5 and not p.lost(12.9, 3.0)
    assert p.current(13.1, 3.0) is NEUTRAL and p.lost(13.1, 3.0)
    p.rearm()
    assert not p.lost(20.0, 3.0) and p.current(20.0, 3.0) is NEUTRAL


def _modes(**params):
    ctx = vehicle(nav_state())
    return ModeManager(registry(**params), context=ctx), ctx


def _fly(modes, ctx, sticks, seconds, state_for=lambda t: nav_state(time_s=t), t0=10.0, dt=0.02):
    ctx.sticks = sticks
    sp = None
    for k in range(int(round(seconds / dt))):
        sp = modes.run(state_for(t0 + (k + 1) * dt))
    return sp


def test_alt_hold_holds_the_depth_at_entry_and_the_stick_moves_it():
    modes, ctx = _modes(PILOT_SPEED_Z=0.5)
    assert modes.set_mode(ALT_HOLD, nav_state(depth_m=7.3, yaw_rad=0.4, time_s=10.0), True)[0]
    sp = _fly(modes, ctx, NEUTRAL, 1.0)
    assert sp.depth_m == pytest.approx(7.3) and sp.heading_rad == pytest.approx(0.4)
    sp = _fly(modes, ctx, Sticks(z=1.0), 2.0, t0=11.0)                    # full up for 2 s at 0.5 m/s
    assert sp.depth_m == pytest.approx(6.3, abs=1e-9) and sp.depth_rate_m_s == pytest.approx(-0.5)
    sp = _fly(modes, ctx, NEUTRAL, 1.0, t0=13.0)                          # released: the new depth is held
    assert sp.depth_m == pytest.approx(6.3, abs=1e-9) and sp.depth_rate_m_s == 0.0


def test_alt_hold_goes_to_dh_depth_m_when_it_is_set_and_to_a_depth_target():
    modes, ctx = _modes(DH_DEPTH_M=5.0)
    modes.set_mode(ALT_HOLD, nav_state(depth_m=0.2), True)
    assert _fly(modes, ctx, NEUTRAL, 0.1).depth_m == 5.0
    modes.mode.params.set("DH_DEPTH_M", 8.0)
    assert _fly(modes, ctx, NEUTRAL, 0.1, t0=11.0).depth_m == 8.0
    modes.mode.set_depth(2.5)
    assert _fly(modes, ctx, NEUTRAL, 0.1, t0=12.0).depth_m == 2.5


def test_the_stick_never_takes_the_depth_target_above_the_surface():
    modes, ctx = _modes(PILOT_SPEED_Z=3.0)
    modes.set_mode(ALT_HOLD, nav_state(depth_m=1.0), True)
    assert _fly(modes, ctx, Sticks(z=1.0), 2.0).depth_m == 0.0


def test_yaw_stick_commands_a_rate_and_the_heading_at_release_is_held():
    modes, ctx = _modes(PILOT_YAW_RATE=20.0)
    modes.set_mode(STABILIZE, nav_state(yaw_rad=0.0), True)
    sp = _fly(modes, ctx, Sticks(r=0.5, x=0.4), 0.5, state_for=lambda t: nav_state(yaw_rad=0.3, time_s=t))
    assert sp.heading_rad == pytest.approx(0.3) and sp.yaw_rate_ff_rad_s == pytest.approx(math.radians(10.0))
    assert sp.pilot_share == pytest.approx((0.2, 0.0, 0.0, 0.0))          # PILOT_GAIN 0.5; yaw is closed loop
    sp = _fly(modes, ctx, NEUTRAL, 0.5, t0=11.0, state_for=lambda t: nav_state(yaw_rad=0.35, time_s=t))
    assert sp.heading_rad == pytest.approx(0.3) and sp.yaw_rate_ff_rad_s == 0.0


def test_poshold_sticks_move_the_held_position_in_the_body_axes():
    modes, ctx = _modes(PILOT_SPEED_XY=0.5)
    east = math.pi / 2
    modes.set_mode(POSHOLD, nav_state(north_m=10.0, east_m=20.0, yaw_rad=east), True, True)
    sp = _fly(modes, ctx, Sticks(x=1.0), 2.0, state_for=lambda t: nav_state(10.0, 20.0, yaw_rad=east, time_s=t))
    assert sp.hold_ne_m == pytest.approx((10.0, 21.0), abs=1e-9)          # forward, facing east: 1 m east
    assert sp.hold_velocity_ne_m_s == pytest.approx((0.0, 0.5), abs=1e-12)
    sp = _fly(modes, ctx, NEUTRAL, 1.0, t0=12.0, state_for=lambda t: nav_state(10.0, 20.5, yaw_rad=east, time_s=t))
    assert sp.hold_ne_m == pytest.approx((10.0, 21.0), abs=1e-9) and sp.hold_velocity_ne_m_s == (0.0, 0.0)


def test_manual_sends_the_sticks_through_the_allocation():
    params = registry(PILOT_GAIN=0.5)
    ctl = ControlLayer(params, Allocator(load_frame(FRAME)))
    cap = ctl.allocator.capability
    ctl.update(Setpoints(pilot_share=(0.5, 0.0, 0.5, -0.25)), nav_state(), 0.02)
    X, Y, Z, _, _, N = ctl.allocator.wrench(ctl.commands)
    assert X == pytest.approx(0.5 * cap[0], rel=1e-6) and Z == pytest.approx(-0.5 * cap[2], rel=1e-6)
    assert N == pytest.approx(-0.25 * cap[5], rel=1e-6) and Y == pytest.approx(0.0, abs=1e-6)
    modes, ctx = _modes(PILOT_GAIN=0.5)
    ctx.sticks = Sticks(x=1.0, z=1.0, r=-0.5)
    assert modes.mode.number == MANUAL and modes.run(nav_state()).pilot_share == (0.5, 0.0, 0.5, -0.25)


def _dispatcher():
    params = registry()
    ctx = vehicle(nav_state())
    modes = ModeManager(params, context=ctx)

    class Telemetry:
        def refusal_text(self, severity, text):
            pass
        statustext = refusal_text

    return CommandDispatcher(params, modes, ctx, MissionProtocol(ctx.mission_store, lambda m: None, params=params),
                             Telemetry(), now=lambda: 0.0), ctx


def _from(sysid, msg):
    msg.pack(mavlink.MAVLink(None, srcSystem=sysid, srcComponent=190))   # sets the header's source
    return msg


def test_only_the_station_that_armed_flies_the_sticks():
    d, ctx = _dispatcher()
    arm = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
    assert d.command(arm, (1, 0, 0, 0, 0, 0, 0), None, sender=255) == mavlink.MAV_RESULT_ACCEPTED
    assert not d.pilot_input(_from(254, MAV.manual_control_encode(1, 800, 0, 500, 0, 0)), 1.0)
    assert ctx.pilot.counts["sender"] == 1 and ctx.pilot.sticks is NEUTRAL
    assert d.pilot_input(_from(255, MAV.manual_control_encode(1, 800, 0, 500, 0, 0)), 1.0)
    assert ctx.pilot.sticks.x == pytest.approx(0.8)
    rc = MAV.rc_channels_override_encode(1, 1, 1500, 1500, 1500, 1500, 1500, 1900, 65535, 65535)
    assert d.pilot_input(_from(255, rc), 1.1) and ctx.pilot.sticks.y == 1.0 and ctx.pilot.sticks.x == 0.0


def test_a_depth_target_is_taken_only_by_the_depth_holding_modes():
    d, ctx = _dispatcher()
    assert not d.depth_target(4.0) and d.refused == 1                    # MANUAL holds no depth
    d.modes.set_mode(ALT_HOLD, nav_state(), True)
    assert not d.depth_target(-1.0) and not d.depth_target(1e6) and d.refused == 3
    assert d.depth_target(4.0) and d.modes.mode._depth_m == 4.0
