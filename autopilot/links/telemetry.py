"""Telemetry encoders: ground-station messages from a frozen snapshot of the vehicle.

``VehicleSnapshot`` is everything the streams say about the vehicle, taken once when some
stream is due (``Autopilot.snapshot``); each encoder is a plain function of it, the MAVLink
encoder and the time. The streams' scheduling and the sending live in gcs.py. The messages are
filled as ArduSub fills them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .px4 import landed_state, px4_custom_mode

VERSION = (0, 1, 0)
CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
# MAV_MODE_FLAG bits ArduSub sets.
_BASE_MODE = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
# SYS_STATUS: MAVProxy prints "fence breach" unless the geofence bit is healthy; there is no fence.
_ALWAYS_HEALTHY = mavlink.MAV_SYS_STATUS_GEOFENCE | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS


HEALTH_STREAMS = frozenset(("SYS_STATUS", "EKF_STATUS_REPORT"))


@dataclass(frozen=True)
class VehicleSnapshot:
    armed: bool
    mode_number: int                       # ArduSub's custom mode
    rover_mode_number: int | None          # a surface vessel's mode in Rover's numbering; None: a submarine
    failsafe: bool                         # some fault is active
    nav: object | None                     # NavState, None until navigation is initialised
    lat_lon_deg: tuple[float, float]       # of the nav position; (0, 0) without an origin
    home_lat_lon_deg: tuple[float, float] | None   # the navigation origin
    # From the navigation health (costly: taken only for the streams that need it, HEALTH_STREAMS)
    sensor_bits: tuple[int, int, int] | None     # SYS_STATUS present, enabled, health (navigation's)
    ekf: dict | None                             # EKF_STATUS_REPORT fields (navigation/health.py)
    load: float                            # scheduler load, fraction of the period
    dropped_packets: int                   # since start: malformed, refused or lost to the kernel
    received_packets: int
    commands: tuple[float, ...]            # thruster commands in [-1, 1]
    named_values: tuple[tuple[str, float], ...]
    setpoints: object | None               # the last cycle's Setpoints
    target_ne_m: tuple[float, float] | None   # where the mode is going
    surfaced_depth_m: float                # SURF_DEPTH_M
    mission_state: int                     # MISSION_CURRENT.mission_state


def mission_state(mode_number: int, auto_number: int) -> int:
    return mavlink.MISSION_STATE_ACTIVE if mode_number == auto_number else mavlink.MISSION_STATE_NOT_STARTED


class DropRate:
    """SYS_STATUS drop_rate_comm: the share of datagrams dropped since the last SYS_STATUS, in c%."""

    def __init__(self):
        self._mark = (0, 0)                # (dropped, received) at the last SYS_STATUS

    def update(self, dropped: int, received: int) -> int:
        d_drop, d_recv = dropped - self._mark[0], received - self._mark[1]
        self._mark = (dropped, received)
        return int(round(10000 * d_drop / (d_drop + d_recv))) if d_drop > 0 else 0


def heartbeat(mav, s: VehicleSnapshot, px4: bool = False):
    """HEARTBEAT in ArduSub's mode numbering (a surface vessel's in Rover's), or PX4's (``px4``)."""
    base = _BASE_MODE | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if s.armed else 0)
    state = mavlink.MAV_STATE_ACTIVE if s.armed else mavlink.MAV_STATE_STANDBY
    if s.failsafe:
        state = mavlink.MAV_STATE_CRITICAL
    if px4:                                        # PX4 numbers a boat's modes as any vehicle's
        number = px4_custom_mode(s.mode_number)
    else:
        number = s.mode_number if s.rover_mode_number is None else s.rover_mode_number
    kind = mavlink.MAV_TYPE_SUBMARINE if s.rover_mode_number is None else mavlink.MAV_TYPE_SURFACE_BOAT
    return mav.heartbeat_encode(kind, mavlink.MAV_AUTOPILOT_GENERIC, base, number, state)


def sys_status(mav, s: VehicleSnapshot, drop_rate_cpct: int):
    present, enabled, health = (bits | _ALWAYS_HEALTHY for bits in s.sensor_bits)
    return mav.sys_status_encode(present, enabled, health, int(min(s.load, 1.0) * 1000), 16000, -1, -1,
                                 drop_rate_cpct, s.dropped_packets & 0xFFFF, 0, 0, 0, 0)


def autopilot_version(mav, s: VehicleSnapshot, now_s: float):
    major, minor, patch = VERSION
    sw = (major << 24) | (minor << 16) | (patch << 8)
    return mav.autopilot_version_encode(CAPABILITIES, sw, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0, [0] * 18)


def home_position(mav, s: VehicleSnapshot, now_s: float):
    if s.home_lat_lon_deg is None:
        return None
    lat, lon = s.home_lat_lon_deg
    return mav.home_position_encode(int(lat * 1e7), int(lon * 1e7), 0, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
                                    0.0, 0.0, 0.0, int(now_s * 1e6))


def nav_controller_output(mav, s: VehicleSnapshot, now_s: float):
    """NAV_CONTROLLER_OUTPUT as ArduSub fills it: desired heading, the bearing and distance to the
    target, depth error as altitude error (target - current altitude) and the cross-track error."""
    sp, nav = s.setpoints, s.nav
    if sp is None or nav is None or not s.armed:
        return None
    hdg_sp = sp.heading_rad if sp.heading_rad is not None else nav.yaw_rad
    nav_bearing = int(round(math.degrees(hdg_sp))) % 360
    target_bearing, wp_dist, xtrack = nav_bearing, 0, 0.0
    target = s.target_ne_m
    if target is not None:
        n, e = nav.position_ned_m[0], nav.position_ned_m[1]
        target_bearing = int(round(math.degrees(math.atan2(target[1] - e, target[0] - n)))) % 360
        wp_dist = min(int(math.hypot(target[0] - n, target[1] - e)), 65535)
        xtrack = float(sp.cross_track_m)
    alt_error = nav.depth_m - sp.depth_m if sp.depth_m is not None else 0.0
    speed_error = sp.surge_speed_m_s - nav.velocity_body_m_s[0] if sp.surge_speed_m_s is not None else 0.0
    return mav.nav_controller_output_encode(math.degrees(nav.roll_rad), math.degrees(nav.pitch_rad), nav_bearing,
                                            target_bearing, wp_dist, alt_error, speed_error, xtrack)


def ekf_status_report(mav, s: VehicleSnapshot, now_s: float):
    f = s.ekf
    return mav.ekf_status_report_encode(f["flags"], f["velocity_variance"], f["pos_horiz_variance"],
                                        f["pos_vert_variance"], f["compass_variance"], f["terrain_alt_variance"], 0.0)


# The encoders below need a navigation solution (the caller checks).
def extended_sys_state(mav, s: VehicleSnapshot, now_s: float):
    return mav.extended_sys_state_encode(mavlink.MAV_VTOL_STATE_UNDEFINED,
                                         landed_state(s.nav.depth_m, s.surfaced_depth_m, s.mode_number))


def attitude(mav, s: VehicleSnapshot, now_s: float):
    nav = s.nav
    p, q, r = nav.body_rate_rad_s
    return mav.attitude_encode(_boot_ms(now_s), nav.roll_rad, nav.pitch_rad, nav.yaw_rad, p, q, r)


def global_position_int(mav, s: VehicleSnapshot, now_s: float):
    nav = s.nav
    lat, lon = s.lat_lon_deg
    vn, ve, vd = nav.velocity_ned_m_s
    hdg = int(round(math.degrees(nav.yaw_rad) % 360.0 * 100)) % 36000
    # ArduSub: depth is negative altitude, relative to the surface.
    return mav.global_position_int_encode(_boot_ms(now_s), int(lat * 1e7), int(lon * 1e7), int(-nav.depth_m * 1000),
                                          int(-nav.depth_m * 1000), _i16(vn * 100), _i16(ve * 100), _i16(vd * 100),
                                          hdg)


def local_position_ned(mav, s: VehicleSnapshot, now_s: float):
    n, e, d = s.nav.position_ned_m
    vn, ve, vd = s.nav.velocity_ned_m_s
    return mav.local_position_ned_encode(_boot_ms(now_s), n, e, d, vn, ve, vd)


def vfr_hud(mav, s: VehicleSnapshot, now_s: float):
    nav = s.nav
    hdg = int(round(math.degrees(nav.yaw_rad))) % 360
    throttle_pct = 100.0 * max((abs(c) for c in s.commands), default=0.0)
    return mav.vfr_hud_encode(nav.velocity_body_m_s[0], math.hypot(*nav.velocity_ned_m_s[:2]), hdg,
                              int(round(throttle_pct)), -nav.depth_m, -nav.velocity_ned_m_s[2])


def servo_output_raw(mav, s: VehicleSnapshot, now_s: float):
    pwm = [int(1500 + 400 * c) for c in s.commands] + [0] * 16
    return mav.servo_output_raw_encode(int(now_s * 1e6) & 0xFFFFFFFF, 0, *pwm[:16])


def named_value_float(mav, s: VehicleSnapshot, now_s: float) -> list:
    boot_ms = _boot_ms(now_s)
    return [mav.named_value_float_encode(boot_ms, key.encode()[:10], float(value)) for key, value in s.named_values]


# name -> (encoder, needs a navigation solution); HEARTBEAT, SYS_STATUS and MISSION_CURRENT are gcs.py's.
ENCODERS = {
    "AUTOPILOT_VERSION": (autopilot_version, False),
    "HOME_POSITION": (home_position, False),
    "NAV_CONTROLLER_OUTPUT": (nav_controller_output, False),
    "EKF_STATUS_REPORT": (ekf_status_report, False),
    "EXTENDED_SYS_STATE": (extended_sys_state, True),
    "ATTITUDE": (attitude, True),
    "GLOBAL_POSITION_INT": (global_position_int, True),
    "LOCAL_POSITION_NED": (local_position_ned, True),
    "VFR_HUD": (vfr_hud, True),
    "SERVO_OUTPUT_RAW": (servo_output_raw, True),
    "NAMED_VALUE_FLOAT": (named_value_float, True),
}


def encode(name: str, mav, s: VehicleSnapshot, now_s: float) -> list:
    """The messages of stream ``name`` for this snapshot; empty when there is nothing to send yet."""
    entry = ENCODERS.get(name)
    if entry is None or (entry[1] and s.nav is None):
        return []
    out = entry[0](mav, s, now_s)
    if out is None:
        return []
    return out if isinstance(out, list) else [out]


def _boot_ms(now_s: float) -> int:
    return int(now_s * 1000) & 0xFFFFFFFF


def _i16(v: float) -> int:
    return int(max(-32767, min(32767, round(v))))
