"""Under the ice on the links: the sim link's upward range (DISTANCE_SENSOR, orientation up) and the homing
transponder (LANDING_TARGET, earth-frame angles) into the inbox in SI units; the ICE_* parameters refused
out of range over the parameter protocol, with the unchanged value and a STATUSTEXT, as every parameter."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.app import all_param_defs
from autopilot.links.param_protocol import ParamProtocol
from autopilot.links.simlink import SensorInbox
from autopilot.params import ParamRegistry


def _up(distance_cm):
    return mavlink.MAVLink_distance_sensor_message(1000, 30, 10000, distance_cm, 1, 1,
                                                   mavlink.MAV_SENSOR_ROTATION_PITCH_90, 255)


def test_upward_range_in_metres_and_unknown_as_nan_and_not_the_bottom():
    ib = SensorInbox()
    ib.take(_up(1234))
    assert ib.new_up_range and ib.up_range_m == 12.34 and ib.up_range_max_m == 100.0
    assert not ib.new_range and math.isnan(ib.altitude_m)
    ib.clear_new()
    assert not ib.new_up_range
    ib.take(_up(65535))
    assert ib.new_up_range and math.isnan(ib.up_range_m)


def _fix(frame=mavlink.MAV_FRAME_LOCAL_NED):
    return mavlink.MAVLink_landing_target_message(
        12_500_000, 0, frame, -2.5, 0.1, 321.5, math.nan, math.nan, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
        mavlink.LANDING_TARGET_TYPE_RADIO_BEACON, 0)


def test_the_transponder_fix_range_bearing_and_time_through_the_wire():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=200)
    msg = mav.decode(bytearray(_fix().pack(mav)))
    ib = SensorInbox()
    ib.take(msg)
    assert ib.new_target and ib.target_range_m == pytest.approx(321.5)
    assert ib.target_bearing_rad == pytest.approx(-2.5) and ib.target_time_s == 12.5
    ib.clear_new()
    ib.take(_fix(mavlink.MAV_FRAME_BODY_FRD))            # angles in another frame: not this transponder's
    assert not ib.new_target


@pytest.mark.parametrize("name, value", [("ICE_STANDOFF_M", 0.1), ("ICE_STANDOFF_M", 80.0), ("ICE_ENABLE", 2.0),
                                         ("ICE_TP_BRG_SD", 0.0), ("ICE_HOLD_S", -1.0), ("ICE_TOP_M", math.nan),
                                         ("FS_GCS_ENABLE", 7.0)])
def test_out_of_range_ice_params_are_refused_with_the_unchanged_value(name, value):
    reg = ParamRegistry(all_param_defs())
    sent, texts = [], []
    proto = ParamProtocol(reg, sent.append, lambda sev, text: texts.append(text))
    old = reg[name]
    proto.handle(mavlink.MAVLink_param_set_message(1, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32), 0.0)
    assert reg[name] == old and len(sent) == 1 and sent[0].param_value == old
    assert texts and "refused" in texts[0]


def test_ice_return_is_a_failsafe_action_the_params_accept():
    reg = ParamRegistry(all_param_defs())
    reg.set("FS_GCS_ENABLE", 6)
    reg.set("ICE_STANDOFF_M", 5.0)
    assert reg["FS_GCS_ENABLE"] == 6 and reg["ICE_STANDOFF_M"] == 5.0
