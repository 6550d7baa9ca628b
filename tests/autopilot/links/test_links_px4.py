"""Pure pieces behind MAVSDK's telemetry and --speed: the PX4 mode table both ways, landed_state
for a submarine, and the lockstep pacer."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.clock import Pacer
from autopilot.coordination import modes
from autopilot.links.px4 import PX4_CUSTOM_MODES, landed_state, mode_from_px4, px4_custom_mode


def test_px4_numbering_both_ways():
    for number, (main, sub) in PX4_CUSTOM_MODES.items():
        custom = px4_custom_mode(number)
        assert (custom >> 16 & 0xFF, custom >> 24 & 0xFF) == (main, sub)
        assert mode_from_px4(main, sub) == number
    # What MAVSDK sends: start_mission (4, 4), hold (4, 3), land (4, 6); POSCTL (3, 0) is POSHOLD too.
    assert (mode_from_px4(4, 4), mode_from_px4(4, 3), mode_from_px4(4, 6)) == (modes.AUTO, modes.POSHOLD,
                                                                               modes.SURFACE)
    assert mode_from_px4(3, 0) == modes.POSHOLD
    assert mode_from_px4(4, 5) is None and mode_from_px4(4, 2) is None      # RTL, TAKEOFF: nothing here
    assert px4_custom_mode(1) == 0                                          # a number with no PX4 mode: unknown


def test_landed_state_for_a_submarine():
    assert landed_state(None, 0.45, modes.ALT_HOLD) == mavlink.MAV_LANDED_STATE_UNDEFINED
    assert landed_state(math.nan, 0.45, modes.ALT_HOLD) == mavlink.MAV_LANDED_STATE_UNDEFINED
    assert landed_state(0.35, 0.45, modes.ALT_HOLD) == mavlink.MAV_LANDED_STATE_ON_GROUND
    assert landed_state(0.45, 0.45, modes.SURFACE) == mavlink.MAV_LANDED_STATE_ON_GROUND
    assert landed_state(3.0, 0.45, modes.ALT_HOLD) == mavlink.MAV_LANDED_STATE_IN_AIR
    assert landed_state(3.0, 0.45, modes.SURFACE) == mavlink.MAV_LANDED_STATE_LANDING


def test_pacer_holds_frames_to_speed_and_does_not_rush_after_a_stall():
    pacer = Pacer(2.0)
    assert pacer.wait_s(10.0, 100.0) == 0.0                      # the first frame sets the origin
    assert pacer.wait_s(11.0, 100.1) == pytest.approx(0.4)                     # 1 s simulated at 2x: due at 100.5
    assert pacer.wait_s(11.0, 100.5) == 0.0
    assert pacer.wait_s(12.0, 105.0) == 0.0                      # 4 s behind: count again from here...
    assert pacer.wait_s(12.02, 105.0) == pytest.approx(0.01)                   # ...not a burst to catch up
    assert Pacer(math.inf).wait_s(1e6, 0.0) == 0.0
