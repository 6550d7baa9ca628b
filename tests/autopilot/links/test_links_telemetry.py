"""Telemetry from a frozen snapshot (autopilot/links/telemetry.py) and the streams of the
ground-station link (autopilot/links/gcs.py), without sockets."""

from __future__ import annotations

import dataclasses
import math

import pytest
from autopilot_stubs import nav_state, registry
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.coordination.modes import ALT_HOLD, AUTO, POSHOLD, SURFACE, Setpoints
from autopilot.links import telemetry
from autopilot.links.gcs import DEFAULT_STREAMS_HZ, GroundStationLink
from autopilot.links.px4 import px4_custom_mode
from autopilot.links.telemetry import DropRate, VehicleSnapshot, encode

MAV = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)


def snapshot(**changes) -> VehicleSnapshot:
    s = VehicleSnapshot(armed=True, mode_number=ALT_HOLD, rover_mode_number=None, failsafe=False,
                        nav=nav_state(north_m=3.0, east_m=4.0, depth_m=2.5, yaw_rad=math.radians(90), u_m_s=0.5),
                        lat_lon_deg=(60.5, 5.25), home_lat_lon_deg=(60.0, 5.0), sensor_bits=(1, 2, 4),
                        ekf={"flags": 831, "velocity_variance": 0.1, "pos_horiz_variance": 0.2,
                             "pos_vert_variance": 0.3, "compass_variance": 0.4, "terrain_alt_variance": 0.0},
                        load=0.25, dropped_packets=7, received_packets=93, commands=(0.5, -0.75, 0.0),
                        named_values=(("U_DEP", 1.5), ("LAW_H", 2.0)),
                        setpoints=Setpoints(depth_m=3.0, heading_rad=0.0, surge_speed_m_s=0.8, cross_track_m=1.5),
                        target_ne_m=(3.0, 14.0), surfaced_depth_m=0.45,
                        mission_state=mavlink.MISSION_STATE_NOT_STARTED)
    return dataclasses.replace(s, **changes)


def test_the_snapshot_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        snapshot().armed = False


def test_heartbeat_state_and_numbering():
    hb = telemetry.heartbeat(MAV, snapshot())
    assert (hb.type, hb.custom_mode, hb.system_status) == (mavlink.MAV_TYPE_SUBMARINE, ALT_HOLD,
                                                           mavlink.MAV_STATE_ACTIVE)
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert telemetry.heartbeat(MAV, snapshot(), px4=True).custom_mode == px4_custom_mode(ALT_HOLD)
    idle = telemetry.heartbeat(MAV, snapshot(armed=False))
    assert idle.system_status == mavlink.MAV_STATE_STANDBY and not idle.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert telemetry.heartbeat(MAV, snapshot(failsafe=True)).system_status == mavlink.MAV_STATE_CRITICAL
    boat = telemetry.heartbeat(MAV, snapshot(mode_number=AUTO, rover_mode_number=10))   # a boat: Rover's numbers
    assert (boat.type, boat.custom_mode) == (mavlink.MAV_TYPE_SURFACE_BOAT, 10)
    px4_boat = telemetry.heartbeat(MAV, snapshot(mode_number=AUTO, rover_mode_number=10), px4=True)
    assert (px4_boat.type, px4_boat.custom_mode) == (mavlink.MAV_TYPE_SURFACE_BOAT, px4_custom_mode(AUTO))


def test_sys_status_and_its_drop_rate_since_the_last_one():
    rate = DropRate()
    s = telemetry.sys_status(MAV, snapshot(), rate.update(7, 93))
    fence_motors = mavlink.MAV_SYS_STATUS_GEOFENCE | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    assert (s.onboard_control_sensors_present, s.onboard_control_sensors_health) == (1 | fence_motors, 4 | fence_motors)
    assert (s.load, s.drop_rate_comm, s.errors_comm) == (250, 700, 7)
    assert rate.update(7, 193) == 0 and rate.update(8, 196) == 2500


def test_streams_without_navigation_send_nothing():
    s = snapshot(nav=None)
    for name in ("ATTITUDE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "VFR_HUD", "SERVO_OUTPUT_RAW",
                 "NAMED_VALUE_FLOAT", "EXTENDED_SYS_STATE", "NAV_CONTROLLER_OUTPUT"):
        assert encode(name, MAV, s, 1.0) == [], name
    assert [m.get_type() for m in encode("EKF_STATUS_REPORT", MAV, s, 1.0)] == ["EKF_STATUS_REPORT"]
    assert encode("HOME_POSITION", MAV, snapshot(home_lat_lon_deg=None), 1.0) == []
    assert encode("NO_SUCH_STREAM", MAV, snapshot(), 1.0) == []


def test_position_and_hud_as_ardusub_fills_them():
    (gp,) = encode("GLOBAL_POSITION_INT", MAV, snapshot(), 2.5)
    assert (gp.time_boot_ms, gp.lat, gp.lon, gp.alt, gp.relative_alt, gp.vx, gp.hdg) == \
        (2500, 605000000, 52500000, -2500, -2500, 50, 9000)
    (hud,) = encode("VFR_HUD", MAV, snapshot(), 2.5)
    assert (hud.heading, hud.throttle, hud.alt) == (90, 75, -2.5)
    (servo,) = encode("SERVO_OUTPUT_RAW", MAV, snapshot(), 2.5)
    assert (servo.servo1_raw, servo.servo2_raw, servo.servo3_raw, servo.servo4_raw) == (1700, 1200, 1500, 0)
    named = encode("NAMED_VALUE_FLOAT", MAV, snapshot(), 2.5)
    assert [(m.name, m.value) for m in named] == [("U_DEP", 1.5), ("LAW_H", 2.0)]


def test_nav_controller_output():
    (out,) = encode("NAV_CONTROLLER_OUTPUT", MAV, snapshot(), 1.0)
    assert (out.nav_bearing, out.target_bearing, out.wp_dist) == (0, 90, 10)
    assert (out.alt_error, out.aspd_error, out.xtrack_error) == pytest.approx((-0.5, 0.3, 1.5))
    assert encode("NAV_CONTROLLER_OUTPUT", MAV, snapshot(armed=False), 1.0) == []


def test_landed_state_and_home():
    (ext,) = encode("EXTENDED_SYS_STATE", MAV, snapshot(mode_number=SURFACE), 1.0)
    assert ext.landed_state == mavlink.MAV_LANDED_STATE_LANDING
    (home,) = encode("HOME_POSITION", MAV, snapshot(), 1.5)
    assert (home.latitude, home.longitude, home.time_usec) == (600000000, 50000000, 1500000)
    (version,) = encode("AUTOPILOT_VERSION", MAV, snapshot(), 1.0)
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2


def test_mission_state():
    assert telemetry.mission_state(AUTO, AUTO) == mavlink.MISSION_STATE_ACTIVE
    assert telemetry.mission_state(POSHOLD, AUTO) == mavlink.MISSION_STATE_NOT_STARTED


class FakeLink:
    """A MavlinkUdp without a socket: records what goes out."""

    def __init__(self, peers=()):
        self.mav, self.peers, self.sent, self.bytes_to = MAV, list(peers), [], []

    def send(self, msg):
        self.sent.append(msg)

    def send_bytes(self, data, peers=None):
        self.bytes_to.append((MAV.parse_char(data).custom_mode, list(peers)))


def test_streams_take_one_snapshot_per_cycle_and_health_only_when_needed():
    taken = []
    link = FakeLink()
    gcs = GroundStationLink(link, registry(), lambda health: taken.append(health) or snapshot())
    gcs.mission_current = lambda state: mavlink.MAVLink_mission_current_message(0, 0xFFFF, state, 0)
    gcs.send_streams(0.0)                              # everything is due at start
    assert taken == [True]
    assert {m.get_type() for m in link.sent} == set(DEFAULT_STREAMS_HZ)
    link.sent.clear()
    gcs.send_streams(0.1)                              # 10 Hz ATTITUDE only
    assert taken == [True, False] and [m.get_type() for m in link.sent] == ["ATTITUDE"]
    gcs.send_streams(0.11)                             # nothing due: no snapshot
    assert taken == [True, False]
    gcs.set_interval("ATTITUDE", 0.0)
    gcs.set_interval("HEARTBEAT", 0.0)                 # never stopped
    assert gcs.intervals_s["ATTITUDE"] == 0.0 and gcs.intervals_s["HEARTBEAT"] == 1.0


def test_px4_peers_get_their_own_heartbeat_numbering():
    a, b = ("127.0.0.1", 14550), ("127.0.0.1", 14540)
    link = FakeLink([a, b])
    gcs = GroundStationLink(link, registry(), lambda health: snapshot(mode_number=POSHOLD))
    gcs.px4_mode_peers = {b}
    gcs.send_heartbeat()
    assert link.bytes_to == [(POSHOLD, [a]), (px4_custom_mode(POSHOLD), [b])]
