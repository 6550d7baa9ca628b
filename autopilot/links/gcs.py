"""The ground-station link: heartbeat, telemetry streams and commands.

Thin: it decodes, dispatches to the vehicle's methods and encodes the
answers. Stream rates are in the autopilot's own time (simulated time in
lockstep), as a flight controller's are.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from .udp import MavlinkUdp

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
    "NAMED_VALUE_FLOAT": 2.0,
}


class GroundStationLink:
    def __init__(self, link: MavlinkUdp, vehicle):
        self.link = link
        self.vehicle = vehicle
        self.intervals_s = {name: 1.0 / hz for name, hz in DEFAULT_STREAMS_HZ.items()}
        self._next_due = {name: 0.0 for name in self.intervals_s}
        self.unhandled = 0
        self._handlers = {
            "COMMAND_LONG": self._command_long,
            "SET_MODE": self._set_mode_msg,
            "HEARTBEAT": lambda m, now: None,
        }

    # -- outgoing ---------------------------------------------------------
    def statustext(self, severity: int, text: str) -> None:
        self.link.send(self.link.mav.statustext_encode(severity, text[:50].encode()))

    def send_heartbeat(self) -> None:
        v = self.vehicle
        base = _BASE_MODE | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if v.modes.armed else 0)
        state = mavlink.MAV_STATE_ACTIVE if v.modes.armed else mavlink.MAV_STATE_STANDBY
        self.link.send(self.link.mav.heartbeat_encode(mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_GENERIC,
                                                      base, v.modes.mode.number, state))

    def send_streams(self, now_s: float) -> None:
        for name, interval in self.intervals_s.items():
            if interval <= 0 or now_s + 1e-9 < self._next_due[name]:
                continue
            self._next_due[name] = max(self._next_due[name] + interval, now_s)
            self._send_stream(name, now_s)

    def _send_stream(self, name: str, now_s: float) -> None:
        v = self.vehicle
        mav = self.link.mav
        nav = v.nav_state
        boot_ms = int(now_s * 1000) & 0xFFFFFFFF
        if name == "HEARTBEAT":
            self.send_heartbeat()
        elif name == "SYS_STATUS":
            present, enabled, health = v.sensor_bits()
            self.link.send(mav.sys_status_encode(present, enabled, health, int(v.load() * 1000), 16000, -1, -1,
                                                 0, v.dropped_packets() & 0xFFFF, 0, 0, 0, 0))
        elif nav is None:
            return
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
            self.link.send(mav.servo_output_raw_encode((int(now_s * 1e6)) & 0xFFFFFFFF, 0, *pwm[:8],
                                                       *pwm[8:16]))
        elif name == "NAMED_VALUE_FLOAT":
            for key, value in v.named_values().items():
                self.link.send(mav.named_value_float_encode(boot_ms, key.encode()[:10], float(value)))

    # -- incoming ---------------------------------------------------------
    def handle(self, msg, now_s: float) -> None:
        handler = self._handlers.get(msg.get_type())
        if handler is None:
            self.unhandled += 1
            return
        handler(msg, now_s)

    def add_handler(self, msg_type: str, fn) -> None:
        self._handlers[msg_type] = fn

    def _for_us(self, msg) -> bool:
        return msg.target_system in (0, self.link.mav.srcSystem) and \
            getattr(msg, "target_component", 0) in (0, self.link.mav.srcComponent)

    def ack(self, command: int, result: int, msg) -> None:
        self.link.send(self.link.mav.command_ack_encode(command, result, 0, 0, msg.get_srcSystem(),
                                                        msg.get_srcComponent()))

    def _command_long(self, msg, now_s: float) -> None:
        if not self._for_us(msg):
            return
        result = self.vehicle.command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4,
                                                    msg.param5, msg.param6, msg.param7))
        self.ack(msg.command, result, msg)

    def _set_mode_msg(self, msg, now_s: float) -> None:
        # The legacy SET_MODE message (MAVProxy sends it for "mode NAME" on some versions).
        if msg.target_system in (0, self.link.mav.srcSystem):
            self.vehicle.command(mavlink.MAV_CMD_DO_SET_MODE, (msg.base_mode, msg.custom_mode, 0, 0, 0, 0, 0))


def _i16(v: float) -> int:
    return int(max(-32767, min(32767, round(v))))
