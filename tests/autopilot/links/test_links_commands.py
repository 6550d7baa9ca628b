"""The command dispatcher (autopilot/links/commands.py): every MAV_CMD handler with the
MAV_RESULT of its refusals, built without sockets."""

from __future__ import annotations

import math

import pytest
from autopilot_stubs import nav_state, registry, vehicle
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.coordination.modes import ALT_HOLD, AUTO, GUIDED, MANUAL, POSHOLD, ModeManager
from autopilot.links.commands import CommandDispatcher
from autopilot.links.gcs import DEFAULT_STREAMS_HZ
from autopilot.mission.items import NAV_WAYPOINT, MissionItem
from autopilot.mission.protocol import MissionProtocol

ACCEPTED, DENIED = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED
UNSUPPORTED, TEMPORARILY_REJECTED = mavlink.MAV_RESULT_UNSUPPORTED, mavlink.MAV_RESULT_TEMPORARILY_REJECTED
CUSTOM = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


class FakeTelemetry:
    """The ground-station link as the dispatcher sees it; records what it is asked."""

    def __init__(self, available=("AUTOPILOT_VERSION", "ATTITUDE")):
        self.available, self.sent, self.intervals, self.texts = set(available), [], {}, []

    def send_message(self, name, now_s):
        self.sent.append(name)
        return name in self.available

    def set_interval(self, name, interval_s):
        self.intervals[name] = interval_s

    def refusal_text(self, severity, text):
        self.texts.append(text)

    statustext = refusal_text


class FakeParamStore:
    saved = 0

    def save(self, params):
        self.saved += 1


HERE = nav_state()


def _dispatcher(state=HERE, param_store=None, **navigator):
    params = registry()
    ctx = vehicle(state, **navigator)
    modes = ModeManager(params, context=ctx)
    mission = MissionProtocol(ctx.mission_store, lambda msg: None, params=params)
    tel = FakeTelemetry()
    reloads = []
    d = CommandDispatcher(params, modes, ctx, mission, tel, now=lambda: 12.5, param_store=param_store,
                          reload_mission=lambda: reloads.append(1))
    return d, tel, reloads


def cmd(d, command, *p, frame=None):
    return d.command(command, tuple((list(p) + [0.0] * 7)[:7]), frame)


def _store_mission(d):
    lat, lon = d.vehicle.to_geo(50.0, 0.0)
    d.vehicle.mission_store.replace([MissionItem(0, 0, NAV_WAYPOINT),
                                     MissionItem(1, 3, NAV_WAYPOINT, x=lat, y=lon, z=-5.0),
                                     MissionItem(2, 3, NAV_WAYPOINT, x=lat, y=lon, z=-6.0)])


def test_unknown_command_is_unsupported():
    d, _, _ = _dispatcher()
    assert cmd(d, 12345) == UNSUPPORTED


def test_arm_needs_navigation_and_says_why():
    d, tel, _ = _dispatcher(state=None)
    assert cmd(d, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == DENIED and not d.modes.armed
    assert tel.texts == ["PreArm: navigation not ready"]
    d, _, _ = _dispatcher()
    assert cmd(d, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED and d.modes.armed
    assert cmd(d, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.5) == DENIED and d.modes.armed
    assert cmd(d, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0) == ACCEPTED and not d.modes.armed


def test_nan_reads_as_unset_where_unused_and_is_refused_where_read():
    d, _, _ = _dispatcher()
    assert cmd(d, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, math.nan) == DENIED
    assert cmd(d, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, math.nan, math.nan, math.nan) == ACCEPTED
    assert cmd(d, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, math.inf) == DENIED and d.modes.armed


def test_set_mode_ardusub_and_px4_numbering():
    d, tel, _ = _dispatcher()
    assert cmd(d, mavlink.MAV_CMD_DO_SET_MODE, 0, ALT_HOLD) == DENIED            # no custom-mode flag
    assert cmd(d, mavlink.MAV_CMD_DO_SET_MODE, CUSTOM, ALT_HOLD) == ACCEPTED and d.modes.mode.number == ALT_HOLD
    assert cmd(d, mavlink.MAV_CMD_DO_SET_MODE, CUSTOM, 4, 3) == ACCEPTED and d.modes.mode.number == POSHOLD
    assert cmd(d, mavlink.MAV_CMD_DO_SET_MODE, CUSTOM, 4, 9) == DENIED                # no such PX4 sub-mode
    assert cmd(d, mavlink.MAV_CMD_DO_SET_MODE, CUSTOM, 99) == DENIED and tel.texts == ["mode 99 is not supported"]
    assert d.modes.mode.number == POSHOLD


def test_set_mode_without_position_is_refused():
    d, tel, _ = _dispatcher(origin=False)
    assert cmd(d, mavlink.MAV_CMD_DO_SET_MODE, CUSTOM, POSHOLD) == DENIED and d.modes.mode.number == MANUAL
    assert tel.texts == ["POSHOLD needs a position (no origin yet)"]


def test_mission_start():
    d, tel, _ = _dispatcher()
    assert cmd(d, mavlink.MAV_CMD_MISSION_START) == DENIED and tel.texts == ["AUTO refused to start"]
    _store_mission(d)
    assert cmd(d, mavlink.MAV_CMD_MISSION_START, 7) == DENIED                     # no item 7
    assert cmd(d, mavlink.MAV_CMD_MISSION_START, 2) == ACCEPTED and d.modes.mode.number == AUTO
    assert d.vehicle.mission_store.current_seq == 2


def test_set_mission_current_goes_to_the_mission_protocol():
    d, _, _ = _dispatcher()
    assert cmd(d, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, 1) == mavlink.MAV_RESULT_FAILED   # no mission
    _store_mission(d)
    assert cmd(d, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, 2) == ACCEPTED
    assert d.vehicle.mission_store.current_seq == 2


def test_change_speed_bounds():
    d, _, _ = _dispatcher()
    assert cmd(d, mavlink.MAV_CMD_DO_CHANGE_SPEED, 1, -0.1) == DENIED
    assert cmd(d, mavlink.MAV_CMD_DO_CHANGE_SPEED, 1, d.params["MIS_MAX_SPEED"] + 0.1) == DENIED
    assert cmd(d, mavlink.MAV_CMD_DO_CHANGE_SPEED, 1, 0.4) == ACCEPTED
    assert d.modes.modes[AUTO].executor.speed_m_s == 0.4


def test_message_requests():
    d, tel, _ = _dispatcher()
    assert cmd(d, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == ACCEPTED
    assert cmd(d, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_ATTITUDE) == ACCEPTED
    assert cmd(d, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION) == DENIED  # nothing yet
    assert cmd(d, mavlink.MAV_CMD_REQUEST_MESSAGE, 9999) == DENIED
    assert cmd(d, mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES) == ACCEPTED
    assert cmd(d, mavlink.MAV_CMD_GET_HOME_POSITION) == TEMPORARILY_REJECTED
    tel.available.add("HOME_POSITION")
    assert cmd(d, mavlink.MAV_CMD_GET_HOME_POSITION) == ACCEPTED
    assert tel.sent == ["AUTOPILOT_VERSION", "ATTITUDE", "HOME_POSITION", "AUTOPILOT_VERSION", "HOME_POSITION",
                        "HOME_POSITION"]


def test_message_interval():
    d, tel, _ = _dispatcher()
    att = mavlink.MAVLINK_MSG_ID_ATTITUDE
    assert cmd(d, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, att, 50000) == ACCEPTED
    assert tel.intervals["ATTITUDE"] == pytest.approx(0.05)
    assert cmd(d, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, att, -1) == ACCEPTED and tel.intervals["ATTITUDE"] == 0.0
    assert cmd(d, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, att, 0) == ACCEPTED
    assert tel.intervals["ATTITUDE"] == 1.0 / DEFAULT_STREAMS_HZ["ATTITUDE"]
    assert cmd(d, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000) == DENIED


def test_storage_and_reboot():
    d, _, reloads = _dispatcher()
    assert cmd(d, mavlink.MAV_CMD_PREFLIGHT_STORAGE, 1) == UNSUPPORTED               # no parameter file
    store = FakeParamStore()
    d, tel, reloads = _dispatcher(param_store=store)
    assert cmd(d, mavlink.MAV_CMD_PREFLIGHT_STORAGE, 3) == DENIED
    cmd(d, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert cmd(d, mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == DENIED
    assert tel.texts == ["Reboot refused: disarm first"]
    cmd(d, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    assert cmd(d, mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 3) == UNSUPPORTED and store.saved == 0
    assert not (d.reboot_requested or d.shutdown_requested)
    assert cmd(d, mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == ACCEPTED and d.reboot_requested
    assert cmd(d, mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 2) == ACCEPTED and d.shutdown_requested
    assert store.saved == 2 and reloads == []


@pytest.mark.parametrize("flags, mode, frame, result", [
    (0, MANUAL, mavlink.MAV_FRAME_GLOBAL_INT, DENIED),                 # not GUIDED, no change-mode flag
    (mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, MANUAL, mavlink.MAV_FRAME_GLOBAL_INT, ACCEPTED),
    (0, GUIDED, None, DENIED),                                          # COMMAND_LONG: no frame
    (0, GUIDED, mavlink.MAV_FRAME_GLOBAL_INT, ACCEPTED),
])
def test_reposition(flags, mode, frame, result):
    d, _, _ = _dispatcher()
    d.set_mode(mode)
    lat, lon = d.vehicle.to_geo(20.0, 10.0)
    assert d.command(mavlink.MAV_CMD_DO_REPOSITION, (-1, flags, 0, math.nan, lat, lon, math.nan), frame) == result
    if result == ACCEPTED:                                              # NaN altitude: keep the depth
        assert d.modes.mode.target == (lat, lon, 5.0)


def test_guided_targets_are_refused_and_counted_outside_their_range():
    d, _, _ = _dispatcher()
    assert not d.guided_target_local(10.0, 0.0, 3.0) and d.refused == 1            # not in GUIDED
    d.set_mode(GUIDED)
    assert not d.guided_target_local(10.0, 0.0, -1.0)                                # above the surface
    assert not d.guided_target_global(91.0, 5.0, 3.0)
    assert not d.guided_target_global(60.0, 5.0, d.params["MIS_MAX_DEPTH"] + 1)
    assert d.refused == 4
    assert d.guided_target_local(10.0, 0.0, 3.0) and d.modes.mode.target[2] == 3.0


def test_a_ship_flies_rovers_hold_and_guided_and_takes_destinations_without_a_depth():
    from autopilot.control.allocation import load_frame
    from autopilot.coordination.faults import load_nominal_model
    from autopilot.coordination.ship import pilot_for
    from tools.harness import REPO

    d, tel, _ = _dispatcher(nav_state(depth_m=0.0))
    frame = REPO / "params" / "frames" / "ship-seed003.yaml"
    d.ship = pilot_for(d.params, load_frame(frame), load_nominal_model(frame))
    assert cmd(d, mavlink.MAV_CMD_DO_SET_MODE, CUSTOM, 4) == ACCEPTED               # Rover's HOLD
    assert d.modes.mode.number == POSHOLD and d.ship.mode == POSHOLD
    assert cmd(d, mavlink.MAV_CMD_DO_SET_MODE, CUSTOM, 2) == DENIED                 # ALT_HOLD: no Rover mode 2
    assert d.set_mode(ALT_HOLD) == DENIED and "no depth on a surface vessel" in tel.texts[-1]
    lat, lon = d.vehicle.to_geo(300.0, 40.0)
    assert not d.guided_target_global(lat, lon, math.nan) and d.refused == 1       # not in GUIDED
    # DO_REPOSITION with CHANGE_MODE: GUIDED (a loiter here), then the leg to the destination
    flags = mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
    assert d.command(mavlink.MAV_CMD_DO_REPOSITION, (-1, flags, 0, math.nan, lat, lon, 7.0),
                     mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) == ACCEPTED          # the altitude ignored
    assert d.modes.mode.number == GUIDED and d.ship.virtual.path.length_m == pytest.approx(math.hypot(300, 40), abs=0.5)
    assert d.guided_target_global(lat, lon, math.nan)                               # no depth: a ship takes it
    d.modes.run(d.vehicle.state)                                                    # one cycle of the mode
    assert d.modes.mode.target_ne_m() == pytest.approx((300.0, 40.0), abs=0.01)     # NAV_CONTROLLER_OUTPUT's
    stream = mavlink.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, 0b110111000111, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0)
    assert not d.guided_position_target(stream) and d.setpoints_ignored["ship"] == 1   # no set-point streams
