"""Mission item validation, the home rule, and the WPL store."""

import math
import os

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.mission.items import (
    CONDITION_DELAY,
    DO_CHANGE_SPEED,
    DO_JUMP,
    NAV_DELAY,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_RETURN_TO_LAUNCH,
    NAV_WAYPOINT,
    MissionItem,
    is_home_item,
    validate_item,
    validate_mission,
)
from autopilot.mission.store import MissionFileError, MissionStore, format_wpl, parse_wpl

REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
OK = mavlink.MAV_MISSION_ACCEPTED


def item(command=NAV_WAYPOINT, frame=REL, seq=1, **kw):
    base = dict(x=59.9, y=10.7, z=-5.0)
    base.update(kw)
    return MissionItem(seq, frame, command, **base)


@pytest.mark.parametrize("it,result", [
    (item(), OK),
    (item(z=0.0), OK),                                          # at the surface is fine
    (item(z=0.5), mavlink.MAV_MISSION_INVALID_PARAM7),
    (item(z=-101.0), mavlink.MAV_MISSION_INVALID_PARAM7),
    (item(param1=-1.0), mavlink.MAV_MISSION_INVALID_PARAM1),   # negative hold
    (item(param2=-1.0), mavlink.MAV_MISSION_INVALID_PARAM2),   # negative radius
    (item(param4=math.nan), OK),                                # yaw ignored: NaN allowed
    (item(param4=math.inf), mavlink.MAV_MISSION_INVALID_PARAM4),
    (item(param1=math.nan), mavlink.MAV_MISSION_INVALID_PARAM1),
    (item(x=math.nan), mavlink.MAV_MISSION_INVALID_PARAM5_X),
    (item(y=math.inf), mavlink.MAV_MISSION_INVALID_PARAM6_Y),
    (item(x=-90.5), mavlink.MAV_MISSION_INVALID_PARAM5_X),
    (item(y=180.5), mavlink.MAV_MISSION_INVALID_PARAM6_Y),
    (item(command=mavlink.MAV_CMD_NAV_TAKEOFF), mavlink.MAV_MISSION_UNSUPPORTED),
    (item(frame=mavlink.MAV_FRAME_LOCAL_NED), mavlink.MAV_MISSION_UNSUPPORTED_FRAME),
    # terrain frame: z is a height above the bottom (>= 0, at most MIS_MAX_DEPTH)
    (item(frame=mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT), mavlink.MAV_MISSION_INVALID_PARAM7),
    (item(frame=mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, z=3.0), OK),
    (item(frame=mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, z=150.0), mavlink.MAV_MISSION_INVALID_PARAM7),
    (item(frame=mavlink.MAV_FRAME_MISSION), mavlink.MAV_MISSION_UNSUPPORTED_FRAME),   # a waypoint needs a position
    (item(NAV_LOITER_TIME, param1=30.0), OK),
    (item(NAV_LOITER_TIME, param1=-3.0), mavlink.MAV_MISSION_INVALID_PARAM1),
    (item(NAV_RETURN_TO_LAUNCH, frame=mavlink.MAV_FRAME_MISSION, x=math.nan, y=math.nan, z=math.nan), OK),
    (item(NAV_LAND, z=math.nan), OK),                           # z unused by LAND (= surface)
    (item(NAV_DELAY, frame=mavlink.MAV_FRAME_MISSION, param1=-1.0), mavlink.MAV_MISSION_INVALID_PARAM1),
    (item(DO_CHANGE_SPEED, frame=mavlink.MAV_FRAME_MISSION, param2=1.5), OK),
    (item(DO_CHANGE_SPEED, frame=mavlink.MAV_FRAME_MISSION, param2=-1.0), OK),    # no change
    (item(DO_CHANGE_SPEED, frame=mavlink.MAV_FRAME_MISSION, param2=30.0), mavlink.MAV_MISSION_INVALID_PARAM2),
    (item(DO_JUMP, frame=mavlink.MAV_FRAME_MISSION, param1=1.5, param2=2), mavlink.MAV_MISSION_INVALID_PARAM1),
    (item(DO_JUMP, frame=mavlink.MAV_FRAME_MISSION, param1=1, param2=-2), mavlink.MAV_MISSION_INVALID_PARAM2),
    (item(CONDITION_DELAY, frame=mavlink.MAV_FRAME_MISSION, param1=-5), mavlink.MAV_MISSION_INVALID_PARAM1),
])
def test_validate_item(it, result):
    assert validate_item(it, max_depth_m=100.0, max_speed_m_s=3.0) == result


def test_home_rule():
    home = MissionItem(0, mavlink.MAV_FRAME_GLOBAL, NAV_WAYPOINT, 1, 1, z=584.0, x=59.9, y=10.7)
    assert is_home_item(home)
    assert validate_item(home, max_depth_m=100.0) == OK           # above sea level: it is home
    assert not is_home_item(MissionItem(0, REL, NAV_WAYPOINT, 1, 1, z=-2.0))   # MAVSDK's first item
    assert not is_home_item(MissionItem(1, mavlink.MAV_FRAME_GLOBAL, NAV_WAYPOINT, z=-2.0))
    folded = MissionItem.from_msg(mavlink.MAVLink_mission_item_int_message(
        1, 1, 0, mavlink.MAV_FRAME_GLOBAL_INT, 16, 1, 1, 0, 0, 0, 0, 599000000, 107000000, 12.0, 0))
    assert is_home_item(folded)


def test_validate_mission_jumps():
    wp0 = item(seq=0)
    def jump(seq, target):
        return item(DO_JUMP, frame=mavlink.MAV_FRAME_MISSION, seq=seq, param1=target, param2=1)
    assert validate_mission([wp0, jump(1, 0)]) == (OK, None)
    assert validate_mission([wp0, jump(1, 1)]) == (mavlink.MAV_MISSION_INVALID_PARAM1, 1)
    assert validate_mission([wp0, jump(1, 5)]) == (mavlink.MAV_MISSION_INVALID_PARAM1, 1)
    home = MissionItem(0, mavlink.MAV_FRAME_GLOBAL, NAV_WAYPOINT)
    assert validate_mission([home, item(seq=1), jump(2, 0)])[0] == mavlink.MAV_MISSION_INVALID_PARAM1
    assert validate_mission([item(seq=1)])[0] == mavlink.MAV_MISSION_INVALID_SEQUENCE


def test_item_int_round_trip_exact():
    it = item(seq=0, x=59.1234567, y=-10.7654321)
    back = MissionItem.from_msg(mavlink.MAVLink_mission_item_int_message(
        *[getattr(it.to_item_int(1, 1), f) for f in mavlink.MAVLink_mission_item_int_message.fieldnames]))
    assert round(back.x * 1e7) == round(it.x * 1e7) and round(back.y * 1e7) == round(it.y * 1e7)


def test_wpl_round_trip_and_errors(tmp_path):
    items = [MissionItem(0, mavlink.MAV_FRAME_GLOBAL, NAV_WAYPOINT, 1, 1, x=59.9, y=10.7, z=3.0),
             item(seq=1, x=59.900123456789, param1=2.5),
             item(DO_JUMP, frame=mavlink.MAV_FRAME_MISSION, seq=2, param1=1, param2=3, x=0, y=0, z=0)]
    text = format_wpl(items)
    assert text.startswith("QGC WPL 110\n")
    assert parse_wpl(text) == items
    with pytest.raises(MissionFileError, match=r"f:3: expected 12 fields"):
        parse_wpl("QGC WPL 110\n" + text.splitlines()[1] + "\n1\t0\t3\n", "f")
    with pytest.raises(MissionFileError, match=r"f:2:.*could not convert"):
        parse_wpl("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tabc\t10\t0\t1\n", "f")
    with pytest.raises(MissionFileError, match=r"f:1:"):
        parse_wpl("not a mission\n", "f")
    bad = "QGC WPL 110\n0\t1\t3\t16\t0\t0\t0\t0\t59\t10\t5\t1\n"           # 5 m above the surface
    with pytest.raises(MissionFileError, match=r"f:2: item 0 refused: MAV_MISSION_INVALID_PARAM7"):
        parse_wpl(bad, "f", validate=lambda it: validate_item(it, 100.0))


def test_store_replace_failure_keeps_old_mission(tmp_path, monkeypatch):
    store = MissionStore(tmp_path / "m.waypoints")
    store.replace([item(seq=0)])
    old_text = store.path.read_text()

    def crash(*_a):
        raise OSError("disk full")
    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError):
        store.replace([item(seq=0, z=-9.0), item(seq=1)])
    monkeypatch.undo()
    assert store.count == 1 and store.items[0].z == -5.0
    assert store.path.read_text() == old_text


def test_store_current_and_home():
    store = MissionStore()
    store.replace([MissionItem(0, mavlink.MAV_FRAME_GLOBAL, NAV_WAYPOINT), item(seq=1), item(seq=2)])
    assert store.current_seq == 1 and store.set_current(2) and store.current_seq == 2
    assert not store.set_current(3) and store.current_seq == 2
    with pytest.raises(ValueError):
        store.replace([item(seq=1)])
