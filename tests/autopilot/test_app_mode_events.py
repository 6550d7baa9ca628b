"""The Autopilot in one process (sitl's plant stepped in turn): guidance events survive a mode change.

An ItemReached produced by AUTO in one cycle's control task is reported in the next cycle's
coordination, whatever the mode is by then; a mode change from the ground station in between
used to leave it in AUTO's own list until AUTO was entered again.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.coordination.modes import AUTO, POSHOLD
from autopilot.mission.items import NAV_WAYPOINT, MissionItem
from tools.bench.inprocess import InProcessLoop


def _command(command: int, *p: float):
    p = (list(p) + [0.0] * 7)[:7]
    return mavlink.MAVLink_command_long_message(0, 0, command, 0, *p)


def test_item_reached_just_before_a_mode_change_is_reported():
    # Guidance on the measured state: an item is reported reached in the cycle that reaches it.
    loop = InProcessLoop(params={"WPNAV_PRED": 0})
    ap = loop.autopilot
    sent = []
    ap.gcs.link.send = sent.append
    for _ in range(3000):
        loop.step()
        if ap.nav_ok() and ap.nav.origin is not None:
            break
    assert ap.nav_ok() and ap.nav.origin is not None
    lat, lon = loop.autopilot.nav.ned_to_geodetic(2.0, 0.0)[:2]        # within the 3 m radius: reached at once
    far_lat, far_lon = loop.autopilot.nav.ned_to_geodetic(80.0, 0.0)[:2]
    depth_m = ap.nav_state.depth_m
    ap.mission_store.replace([MissionItem(0, mavlink.MAV_FRAME_GLOBAL, NAV_WAYPOINT),           # home
                              MissionItem(1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, NAV_WAYPOINT, param2=3.0,
                                          x=lat, y=lon, z=-depth_m),
                              MissionItem(2, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, NAV_WAYPOINT,
                                          x=far_lat, y=far_lon, z=-depth_m)])
    ap.gcs.handle(_command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0.0)
    ap.gcs.handle(_command(mavlink.MAV_CMD_MISSION_START), 0.0)
    assert ap.modes.armed and ap.modes.mode.number == AUTO
    executor = ap.modes.modes[AUTO].executor
    for _ in range(50):
        loop.step()
        if executor.current_seq == 2:
            break
    assert executor.current_seq == 2                      # item 1 reached in this cycle's control task
    assert not [m for m in sent if m.get_type() == "MISSION_ITEM_REACHED"]
    # The ground station changes mode before the next cycle's coordination.
    ap.gcs.handle(_command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, POSHOLD), 0.0)
    assert ap.modes.mode.number == POSHOLD
    for _ in range(3):
        loop.step()
    reached = [m.seq for m in sent if m.get_type() == "MISSION_ITEM_REACHED"]
    texts = [m.text for m in sent if m.get_type() == "STATUSTEXT"]
    assert reached == [1] and "Reached item 1" in texts
