"""The ground-station link: heartbeat, telemetry streams, and the dispatch of
incoming messages to the microservices (parameters, missions, commands,
GUIDED set-points, MAVFTP refusal).

Thin: it decodes, dispatches and encodes. Stream intervals are in the
autopilot's own time (simulated time in lockstep), as a flight controller's
are, and can be changed by SET_MESSAGE_INTERVAL and REQUEST_DATA_STREAM.
The link speaks the ardupilotmega dialect (a superset of common) so that
EKF_STATUS_REPORT reaches MAVProxy and MAVExplorer.
"""

from __future__ import annotations

import math
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .intake import ReplyBudget
from .udp import MavlinkUdp
from .px4 import landed_state, px4_custom_mode

# MAV_MODE_FLAG bits ArduSub sets.
_BASE_MODE = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED

DEFAULT_STREAMS_HZ = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 1.0,
    "ATTITUDE": 10.0,
    "GLOBAL_POSITION_INT": 5.0,
    "LOCAL_POSITION_NED": 5.0,
    "VFR_HUD": 2.0,
    "SERVO_OUTPUT_RAW": 5.0,
    "MISSION_CURRENT": 1.0,
    "EKF_STATUS_REPORT": 1.0,
    "HOME_POSITION": 0.2,
    "NAMED_VALUE_FLOAT": 2.0,
    "NAV_CONTROLLER_OUTPUT": 2.0,
    "EXTENDED_SYS_STATE": 1.0,
}
STREAM_IDS = {getattr(mavlink, f"MAVLINK_MSG_ID_{name}"): name for name in DEFAULT_STREAMS_HZ}

# REQUEST_DATA_STREAM groups (MAV_DATA_STREAM) -> the streams they govern.
DATA_STREAM_GROUPS = {
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS", "MISSION_CURRENT", "EKF_STATUS_REPORT",
                                              "NAV_CONTROLLER_OUTPUT", "EXTENDED_SYS_STATE"),
    mavlink.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
    mavlink.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
    mavlink.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
    mavlink.MAV_DATA_STREAM_RAW_CONTROLLER: ("SERVO_OUTPUT_RAW",),
    mavlink.MAV_DATA_STREAM_RC_CHANNELS: ("SERVO_OUTPUT_RAW",),
    mavlink.MAV_DATA_STREAM_EXTRA3: ("NAMED_VALUE_FLOAT",),
}

# Sent whatever a GCS asks: a vehicle that stops its heartbeat is a lost vehicle.
_ALWAYS = ("HEARTBEAT",)


class GroundStationLink:
    def __init__(self, link: MavlinkUdp, vehicle):
        self.link = link
        self.vehicle = vehicle
        self.intervals_s = {name: 1.0 / hz for name, hz in DEFAULT_STREAMS_HZ.items()}
        self._next_due = {name: 0.0 for name in self.intervals_s}
        self.unhandled = 0
        self.px4_mode_peers: set = set()                  # --gcs-px4: these get PX4's custom_mode numbering
        self.refused = 0                                  # hostile or malformed values, dropped
        self.last_heartbeat_s: float | None = None        # last GCS heartbeat, autopilot time
        self.services = []                                # objects with handle(msg, now) -> bool
        params = vehicle.params
        # Replies a flood would multiply (commands, missions) and STATUSTEXT about refusals are rate-bounded.
        self.replies = ReplyBudget(lambda: params["GCS_REPLY_RATE"])
        self.texts = ReplyBudget(lambda: params["GCS_TEXT_RATE"], burst_s=0.0)
        self._texts_summarised = 0
        self._handlers = {
            "COMMAND_LONG": self._command_long,
            "COMMAND_INT": self._command_int,
            "SET_MODE": self._set_mode_msg,
            "HEARTBEAT": self._heartbeat_in,
            "REQUEST_DATA_STREAM": self._request_data_stream,
            "SET_POSITION_TARGET_LOCAL_NED": self._target_local,
            "SET_POSITION_TARGET_GLOBAL_INT": self._target_global,
        }

    # -- outgoing ---------------------------------------------------------
    def send(self, msg) -> None:
        self.link.send(msg)

    def statustext(self, severity: int, text: str) -> None:
        self.link.send(self.link.mav.statustext_encode(severity, text[:50].encode()))

    def refusal_text(self, severity: int, text: str) -> None:
        """STATUSTEXT about a refused request, at most GCS_TEXT_RATE a second; the rest are counted and
        summarised in the next one that goes out."""
        if not self.texts.allow(time.monotonic()):
            return
        suppressed = self.texts.refused - self._texts_summarised
        if suppressed:
            self._texts_summarised = self.texts.refused
            self.statustext(mavlink.MAV_SEVERITY_NOTICE, f"{suppressed} similar messages suppressed")
        self.statustext(severity, text)

    def allow_reply(self, now_s: float, msg) -> bool:
        return self.replies.allow(now_s, (msg.get_srcSystem(), msg.get_srcComponent()))

    def send_heartbeat(self) -> None:
        v = self.vehicle
        base = _BASE_MODE | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if v.modes.armed else 0)
        state = mavlink.MAV_STATE_ACTIVE if v.modes.armed else mavlink.MAV_STATE_STANDBY
        if v.failsafe_active():
            state = mavlink.MAV_STATE_CRITICAL
        ship = getattr(v, "ship", None)
        kind, number = mavlink.MAV_TYPE_SUBMARINE, v.modes.mode.number
        px4_number = px4_custom_mode(number)
        if ship is not None:                          # a surface vessel: Rover's types and mode numbers
            kind, number = mavlink.MAV_TYPE_SURFACE_BOAT, ship.rover_number(number)
            px4_number = number                       # PX4 has no boat numbering of these modes
        heartbeat = self.link.mav.heartbeat_encode(kind, mavlink.MAV_AUTOPILOT_GENERIC, base, number, state)
        if not self.px4_mode_peers:
            self.link.send(heartbeat)
            return
        px4 = self.link.mav.heartbeat_encode(kind, mavlink.MAV_AUTOPILOT_GENERIC, base, px4_number, state)
        self.link.send_bytes(heartbeat.pack(self.link.mav),
                             [p for p in self.link.peers if p not in self.px4_mode_peers])
        self.link.send_bytes(px4.pack(self.link.mav), [p for p in self.link.peers if p in self.px4_mode_peers])

    def send_streams(self, now_s: float) -> None:
        for name, interval in self.intervals_s.items():
            if interval <= 0 or now_s + 1e-9 < self._next_due[name]:
                continue
            self._next_due[name] = max(self._next_due[name] + interval, now_s)
            self.send_message(name, now_s)

    def set_interval(self, name: str, interval_s: float) -> None:
        """interval_s <= 0 stops the stream (never the heartbeat)."""
        if name in _ALWAYS and interval_s <= 0:
            return
        self.intervals_s[name] = interval_s
        self._next_due[name] = 0.0

    def send_message(self, name: str, now_s: float) -> bool:
        """Send one ``name`` now; False if there is nothing to send yet."""
        v = self.vehicle
        mav = self.link.mav
        nav = v.nav_state
        boot_ms = int(now_s * 1000) & 0xFFFFFFFF
        if name == "HEARTBEAT":
            self.send_heartbeat()
        elif name == "SYS_STATUS":
            present, enabled, health = v.sensor_bits()
            self.link.send(mav.sys_status_encode(present, enabled, health, int(min(v.load(), 1.0) * 1000),
                                                 16000, -1, -1, v.drop_rate_comm(), v.dropped_packets() & 0xFFFF,
                                                 0, 0, 0, 0))
        elif name == "MISSION_CURRENT":
            self.link.send(v.mission_current_message())
        elif name == "AUTOPILOT_VERSION":
            self.link.send(v.autopilot_version_message())
        elif name == "HOME_POSITION":
            msg = v.home_position_message()
            if msg is None:
                return False
            self.link.send(msg)
        elif name == "NAV_CONTROLLER_OUTPUT":
            msg = v.nav_controller_message()
            if msg is None:
                return False
            self.link.send(msg)
        elif name == "EKF_STATUS_REPORT":
            f = v.ekf_status_fields()
            self.link.send(mav.ekf_status_report_encode(f["flags"], f["velocity_variance"], f["pos_horiz_variance"],
                                                        f["pos_vert_variance"], f["compass_variance"],
                                                        f["terrain_alt_variance"], 0.0))
        elif nav is None:
            return False
        elif name == "EXTENDED_SYS_STATE":
            self.link.send(mav.extended_sys_state_encode(
                mavlink.MAV_VTOL_STATE_UNDEFINED, landed_state(nav.depth_m, v.params["SURF_DEPTH_M"], v.modes.mode.number)))
        elif name == "ATTITUDE":
            p, q, r = nav.body_rate_rad_s
            self.link.send(mav.attitude_encode(boot_ms, nav.roll_rad, nav.pitch_rad, nav.yaw_rad, p, q, r))
        elif name == "GLOBAL_POSITION_INT":
            lat, lon = v.lat_lon_deg()
            vn, ve, vd = nav.velocity_ned_m_s
            hdg = int(round(math.degrees(nav.yaw_rad) % 360.0 * 100)) % 36000
            # ArduSub: depth is negative altitude, relative to the surface.
            self.link.send(mav.global_position_int_encode(
                boot_ms, int(lat * 1e7), int(lon * 1e7), int(-nav.depth_m * 1000), int(-nav.depth_m * 1000),
                _i16(vn * 100), _i16(ve * 100), _i16(vd * 100), hdg))
        elif name == "LOCAL_POSITION_NED":
            n, e, d = nav.position_ned_m
            vn, ve, vd = nav.velocity_ned_m_s
            self.link.send(mav.local_position_ned_encode(boot_ms, n, e, d, vn, ve, vd))
        elif name == "VFR_HUD":
            u = nav.velocity_body_m_s[0]
            hdg = int(round(math.degrees(nav.yaw_rad))) % 360
            self.link.send(mav.vfr_hud_encode(u, math.hypot(*nav.velocity_ned_m_s[:2]), hdg,
                                              int(round(v.throttle_pct())), -nav.depth_m, -nav.velocity_ned_m_s[2]))
        elif name == "SERVO_OUTPUT_RAW":
            pwm = [int(1500 + 400 * c) for c in v.commands()] + [0] * 16
            self.link.send(mav.servo_output_raw_encode(int(now_s * 1e6) & 0xFFFFFFFF, 0, *pwm[:16]))
        elif name == "NAMED_VALUE_FLOAT":
            for key, value in v.named_values().items():
                self.link.send(mav.named_value_float_encode(boot_ms, key.encode()[:10], float(value)))
        else:
            return False
        return True

    # -- incoming ---------------------------------------------------------
    def handle(self, msg, now_s: float) -> None:
        handler = self._handlers.get(msg.get_type())
        if handler is not None:
            handler(msg, now_s)
            return
        for service in self.services:
            if service.handle(msg, now_s):
                return
        if msg.get_type() == "FILE_TRANSFER_PROTOCOL":
            reply = self.vehicle.ftp_reply(msg)
            if reply is not None:
                self.link.send(reply)
            return
        self.unhandled += 1

    def _for_us(self, msg) -> bool:
        return msg.target_system in (0, self.link.mav.srcSystem) and \
            getattr(msg, "target_component", 0) in (0, self.link.mav.srcComponent)

    def _heartbeat_in(self, msg, now_s: float) -> None:
        if msg.type == mavlink.MAV_TYPE_GCS:
            self.last_heartbeat_s = now_s

    def ack(self, command: int, result: int, msg) -> None:
        self.link.send(self.link.mav.command_ack_encode(command, result, 0, 0, msg.get_srcSystem(),
                                                        msg.get_srcComponent()))

    def _command_long(self, msg, now_s: float) -> None:
        if not self._for_us(msg) or not self.allow_reply(now_s, msg):
            return                        # over GCS_REPLY_RATE: dropped unanswered (counted), the GCS retries
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self.ack(msg.command, self.vehicle.command(msg.command, params, None), msg)

    def _command_int(self, msg, now_s: float) -> None:
        if not self._for_us(msg) or not self.allow_reply(now_s, msg):
            return
        # x, y are degrees * 1e7 in global frames (MAV_CMD_DO_REPOSITION and friends).
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7, msg.z)
        self.ack(msg.command, self.vehicle.command(msg.command, params, msg.frame), msg)

    def _set_mode_msg(self, msg, now_s: float) -> None:
        # The legacy SET_MODE message (MAVProxy sends it for "mode NAME" on some versions).
        if msg.target_system in (0, self.link.mav.srcSystem):
            self.vehicle.command(mavlink.MAV_CMD_DO_SET_MODE, (msg.base_mode, msg.custom_mode, 0, 0, 0, 0, 0), None)

    def _request_data_stream(self, msg, now_s: float) -> None:
        if not self._for_us(msg):
            return
        groups = DATA_STREAM_GROUPS.values() if msg.req_stream_id == mavlink.MAV_DATA_STREAM_ALL else \
            [DATA_STREAM_GROUPS.get(msg.req_stream_id, ())]
        rate = msg.req_message_rate if msg.start_stop else 0
        for names in groups:
            for name in names:
                self.set_interval(name, 1.0 / rate if rate > 0 else 0.0)

    def _target_local(self, msg, now_s: float) -> None:
        if not self._for_us(msg):
            return
        if msg.coordinate_frame != mavlink.MAV_FRAME_LOCAL_NED or \
                not all(map(math.isfinite, (msg.x, msg.y, msg.z))) or msg.type_mask & 0b111:
            self.refused += 1          # only a full NED position target is understood
            return
        self.vehicle.guided_target_local(msg.x, msg.y, msg.z)

    def _target_global(self, msg, now_s: float) -> None:
        if not self._for_us(msg):
            return
        if msg.coordinate_frame not in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_FRAME_GLOBAL_INT,
                                        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL) or \
                not math.isfinite(msg.alt) or msg.type_mask & 0b111:
            self.refused += 1
            return
        self.vehicle.guided_target_global(msg.lat_int * 1e-7, msg.lon_int * 1e-7, -msg.alt)


def _i16(v: float) -> int:
    return int(max(-32767, min(32767, round(v))))
