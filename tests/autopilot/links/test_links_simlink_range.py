"""The sim link's DISTANCE_SENSOR: the downward range in metres, UINT16_MAX as unknown, other orientations ignored."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.links.simlink import SensorInbox


def _msg(distance_cm, orientation=mavlink.MAV_SENSOR_ROTATION_PITCH_270):
    return mavlink.MAVLink_distance_sensor_message(1000, 30, 7500, distance_cm, 1, 0, orientation, 255)


def test_downward_range_in_metres_and_unknown_as_nan():
    ib = SensorInbox()
    ib.take(_msg(312))
    assert ib.new_range and ib.altitude_m == 3.12 and ib.altitude_max_m == 75.0
    ib.clear_new()
    assert not ib.new_range
    ib.take(_msg(65535))
    assert ib.new_range and math.isnan(ib.altitude_m)


def test_an_upward_range_is_not_the_bottom():
    ib = SensorInbox()
    ib.take(_msg(250, mavlink.MAV_SENSOR_ROTATION_PITCH_90))
    assert not ib.new_range and math.isnan(ib.altitude_m)
