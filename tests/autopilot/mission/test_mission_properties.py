"""Property tests: items survive MISSION_ITEM_INT and the WPL file unchanged."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from autopilot.mission.items import MissionItem
from autopilot.mission.store import format_wpl, parse_wpl

lat = st.integers(min_value=-900000000, max_value=900000000)
lon = st.integers(min_value=-1800000000, max_value=1800000000)
f32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(lat, lon, f32, f32, f32)
def test_item_int_round_trip(x, y, z, p1, p2):
    mav = mavlink.MAVLink(None, 255, 190)
    msg = mavlink.MAVLink_mission_item_int_message(1, 1, 3, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                                   16, 0, 1, p1, p2, 0, 0, x, y, z, 0)
    item = MissionItem.from_msg(mav.decode(bytearray(msg.pack(mav))))
    back = mav.decode(bytearray(item.to_item_int(255, 190).pack(mav)))
    assert (back.x, back.y, back.z, back.param1, back.param2) == (x, y, z, p1, p2)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(-90, 90), st.floats(-180, 180), st.floats(-1e4, 0),
                          st.floats(allow_nan=True, allow_infinity=False)), min_size=0, max_size=6))
def test_wpl_round_trip(rows):
    items = [MissionItem(i, 3, 16, int(i == 0), 1, 0.0, 2.0, 0.0, p4, x, y, z)
             for i, (x, y, z, p4) in enumerate(rows)]
    again = parse_wpl(format_wpl(items))
    assert format_wpl(again) == format_wpl(items)
    for a, b in zip(again, items):
        assert (a.x, a.y, a.z) == (b.x, b.y, b.z)
        assert (math.isnan(a.param4) and math.isnan(b.param4)) or a.param4 == b.param4
