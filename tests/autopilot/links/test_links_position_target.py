"""SET_POSITION_TARGET_LOCAL_NED (autopilot/links/position_target.py and the dispatcher's
guided_position_target): type_mask and frames decoded, bad input ignored and counted by reason
with nothing applied; built without sockets."""

from __future__ import annotations

import math

import pytest
from autopilot_stubs import nav_state, registry, vehicle
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.coordination.modes import GUIDED, ModeManager
from autopilot.links.commands import CommandDispatcher
from autopilot.links.gcs import GroundStationLink
from autopilot.links.position_target import decode_local_ned
from autopilot.mission.protocol import MissionProtocol

M = mavlink
IGNORE_POS = 0b111                    # x, y, z (MAVLink's POSITION_TARGET_TYPEMASK bits 0-2)
IGNORE_VEL = 0b111 << 3               # vx, vy, vz
IGNORE_ACC = 0b111 << 6               # afx, afy, afz
IGNORE_YAWS = M.POSITION_TARGET_TYPEMASK_YAW_IGNORE | M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
POSITION_ONLY = IGNORE_VEL | IGNORE_ACC | IGNORE_YAWS          # MAVProxy's and ArduSub's "go there" (3576)
NAN = float("nan")


def target(mask=0, frame=M.MAV_FRAME_LOCAL_NED, x=10.0, y=2.0, z=5.0, vx=0.3, vy=0.0, vz=0.0, afx=0.0, afy=0.0,
           afz=0.0, yaw=0.0, yaw_rate=0.0, system=1, component=1):
    return M.MAVLink_set_position_target_local_ned_message(0, system, component, frame, mask, x, y, z, vx, vy, vz,
                                                           afx, afy, afz, yaw, yaw_rate)


def decode(msg, here=(100.0, 50.0), depth=4.0, yaw=math.pi / 2):
    return decode_local_ned(msg, here, depth, yaw)


def test_position_only_is_a_destination_and_ignored_fields_may_be_nan():
    sp = decode(target(POSITION_ONLY, vx=NAN, vy=NAN, vz=NAN, afx=NAN, afy=NAN, afz=NAN, yaw=NAN, yaw_rate=NAN))
    assert sp.is_destination and sp.ne_m == (10.0, 2.0) and sp.depth_m == 5.0
    assert sp.velocity_ne_m_s is None and sp.accel_ne_m_s2 is None and sp.yaw_rad is None


@pytest.mark.parametrize("mask, used", [
    (IGNORE_ACC | IGNORE_YAWS, ("ne_m", "depth_m", "velocity_ne_m_s", "depth_rate_m_s")),
    (M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE, ("ne_m", "depth_m", "velocity_ne_m_s", "depth_rate_m_s",
                                                  "accel_ne_m_s2", "depth_accel_m_s2", "yaw_rad")),
    (IGNORE_POS | IGNORE_ACC | IGNORE_YAWS, ("velocity_ne_m_s", "depth_rate_m_s")),          # velocity control
    # xy position with a depth rate: a fair request of a submarine
    (M.POSITION_TARGET_TYPEMASK_Z_IGNORE | M.POSITION_TARGET_TYPEMASK_VX_IGNORE | M.POSITION_TARGET_TYPEMASK_VY_IGNORE
     | IGNORE_ACC | IGNORE_YAWS, ("ne_m", "depth_rate_m_s")),
    (IGNORE_POS | IGNORE_VEL | IGNORE_ACC | M.POSITION_TARGET_TYPEMASK_YAW_IGNORE, ("yaw_rate_rad_s",)),
])
def test_type_mask_decides_what_is_used(mask, used):
    sp = decode(target(mask))
    fields = ("ne_m", "depth_m", "velocity_ne_m_s", "depth_rate_m_s", "accel_ne_m_s2", "depth_accel_m_s2",
              "yaw_rad", "yaw_rate_rad_s")
    assert {f for f in fields if getattr(sp, f) is not None} == set(used)
    assert not sp.is_destination


@pytest.mark.parametrize("mask", [
    POSITION_ONLY | M.POSITION_TARGET_TYPEMASK_X_IGNORE,                                           # y without x
    IGNORE_ACC | IGNORE_YAWS | M.POSITION_TARGET_TYPEMASK_VY_IGNORE,                               # vx without vy
    IGNORE_VEL | IGNORE_YAWS,                                                                      # acc, no velocity
    IGNORE_ACC | IGNORE_YAWS | M.POSITION_TARGET_TYPEMASK_FORCE_SET,                                # a force
    IGNORE_POS | IGNORE_VEL | IGNORE_ACC | IGNORE_YAWS,                                            # nothing at all
])
def test_unsupported_combinations_are_refused(mask):
    assert decode(target(mask)) == "type_mask"


def test_frames_as_ardusub_reads_them():
    here, depth = (100.0, 50.0), 4.0                  # heading east (yaw pi/2)
    local = decode(target(IGNORE_ACC | IGNORE_YAWS))
    assert local.ne_m == (10.0, 2.0) and local.depth_m == 5.0 and local.velocity_ne_m_s == (0.3, 0.0)
    offset = decode(target(IGNORE_ACC | IGNORE_YAWS, frame=M.MAV_FRAME_LOCAL_OFFSET_NED))
    assert offset.ne_m == (110.0, 52.0) and offset.depth_m == 9.0 and offset.velocity_ne_m_s == (0.3, 0.0)
    for frame in (M.MAV_FRAME_BODY_NED, M.MAV_FRAME_BODY_OFFSET_NED, M.MAV_FRAME_BODY_FRD):
        body = decode(target(IGNORE_ACC | IGNORE_YAWS, frame=frame), here, depth)
        # 10 m ahead and 2 m right of a vehicle heading east: 10 m east and 2 m south of it.
        assert body.ne_m == pytest.approx((98.0, 60.0)) and body.depth_m == 9.0
        assert body.velocity_ne_m_s == pytest.approx((0.0, 0.3))
    assert decode(target(frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT)) == "frame"
    assert decode(target(frame=M.MAV_FRAME_MISSION)) == "frame"


class Telemetry:
    def send_message(self, name, now_s):
        return True

    def set_interval(self, name, interval_s):
        pass

    def refusal_text(self, severity, text):
        pass

    statustext = refusal_text


def _dispatcher(guided=True):
    params = registry()
    ctx = vehicle(nav_state(north_m=3.0, east_m=4.0, depth_m=5.0, time_s=10.0))
    modes = ModeManager(params, context=ctx)
    d = CommandDispatcher(params, modes, ctx, MissionProtocol(ctx.mission_store, lambda m: None, params=params),
                          Telemetry(), now=lambda: 10.0)
    if guided:
        assert d.set_mode(GUIDED) == M.MAV_RESULT_ACCEPTED
    return d


def test_a_trajectory_set_point_starts_tracking_and_a_destination_flies_there():
    d = _dispatcher()
    mode = d.modes.mode
    assert d.guided_position_target(target(M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE))
    assert mode.stream.active and mode.run(d.vehicle.state)[0].hold_velocity_ne_m_s == (0.3, 0.0)
    assert d.guided_position_target(target(POSITION_ONLY, x=30.0, y=0.0, z=6.0))
    assert not mode.stream.active and mode.target[2] == 6.0                   # a destination ends the stream
    mode.run(d.vehicle.state)
    assert mode.target_ne_m() == pytest.approx((30.0, 0.0), abs=1e-6)
    assert not d.setpoints_ignored


@pytest.mark.parametrize("msg, reason", [
    (target(x=NAN), "not finite"),
    (target(vx=math.inf), "not finite"),
    (target(yaw=NAN), "not finite"),                                 # yaw is used: it must be finite
    (target(vx=0.9, vy=0.9), "too fast"),                           # 1.27 m/s > GUID_SPEED_MAX 1.0
    (target(afx=2.0), "acceleration too large"),
    (target(z=-1.0), "depth out of range"),                          # above the surface
    (target(z=1e4), "depth out of range"),                           # below MIS_MAX_DEPTH
    (target(IGNORE_VEL | IGNORE_YAWS), "type_mask"),
    (target(frame=M.MAV_FRAME_GLOBAL), "frame"),
])
def test_bad_set_points_are_ignored_counted_and_change_nothing(msg, reason):
    d = _dispatcher()
    assert d.guided_position_target(target(IGNORE_ACC | IGNORE_YAWS, x=3.0, y=4.0))
    mode = d.modes.mode
    before = mode.run(d.vehicle.state)[0]
    assert not d.guided_position_target(msg)
    assert d.setpoints_ignored == {reason: 1} and d.refused == 1
    assert mode.run(d.vehicle.state)[0] == before and mode.stream.accepted == 1


def test_outside_guided_a_set_point_is_ignored():
    d = _dispatcher(guided=False)
    assert not d.guided_position_target(target())
    assert d.setpoints_ignored == {"mode": 1} and not d.modes.modes[GUIDED].stream.active


class FakeLink:
    def __init__(self):
        self.mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
        self.sent, self.peers = [], []

    def send(self, msg):
        self.sent.append(msg)


def test_a_set_point_for_another_system_or_component_is_counted_not_applied():
    d = _dispatcher()
    gcs = GroundStationLink(FakeLink(), d.params, snapshot=None)
    gcs.commands = d
    gcs.handle(target(system=7), 0.0)
    gcs.handle(target(component=42), 0.0)
    assert d.setpoints_ignored == {"target": 2} and not d.modes.mode.stream.active
    gcs.handle(target(system=0, component=0), 0.0)                  # broadcast: for us
    assert d.modes.mode.stream.active and d.setpoints_ignored == {"target": 2}
    assert gcs.link.sent == []                                       # SET_POSITION_TARGET has no ACK
