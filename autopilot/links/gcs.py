"""The ground-station link: heartbeat, telemetry streams, and the dispatch of
incoming messages to the microservices (parameters, missions, commands,
GUIDED set-points, MAVFTP refusal).

Thin: it decodes, dispatches and sends. What it knows of the vehicle comes
through a narrow interface: a snapshot (telemetry.py encodes the streams from
it), the command dispatcher (commands.py) and the microservices. Stream
intervals are in the autopilot's own time (simulated time in lockstep), as a
flight controller's are, and can be changed by SET_MESSAGE_INTERVAL and
REQUEST_DATA_STREAM.
The link speaks the ardupilotmega dialect (a superset of common) so that
EKF_STATUS_REPORT reaches MAVProxy and MAVExplorer.
"""

from __future__ import annotations

import math
import sys
import time
import traceback
from collections.abc import Callable
from typing import Protocol

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from . import telemetry
from .intake import ReplyBudget
from .param_protocol import ftp_nak_reply
from .telemetry import VehicleSnapshot
from .udp import MavlinkUdp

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


class Commands(Protocol):
    """What the link hands the command dispatcher (commands.py)."""

    def command(self, command: int, p: tuple, frame: int | None) -> int: ...

    def guided_position_target(self, msg) -> bool: ...

    def ignore_setpoint(self, reason: str) -> bool: ...

    def guided_target_global(self, lat_deg: float, lon_deg: float, depth_m: float) -> bool: ...

    def depth_target(self, depth_m: float) -> bool: ...

    def pilot_input(self, msg, now_s: float) -> bool: ...

    def pilot_refused(self, reason: str) -> None: ...


class GroundStationLink:
    """``snapshot(health)`` is the vehicle's state for telemetry (with the navigation health when
    ``health``: only SYS_STATUS and EKF_STATUS_REPORT read it); ``commands`` and ``services`` are set by
    the wiring (they send through this link); ``mission_current(mission_state)`` is the mission
    protocol's MISSION_CURRENT."""

    def __init__(self, link: MavlinkUdp, params, snapshot: Callable[[bool], VehicleSnapshot]):
        self.link = link
        self.snapshot = snapshot
        self.commands: Commands | None = None
        self.mission_current: Callable[[int], object] | None = None
        self.intervals_s = {name: 1.0 / hz for name, hz in DEFAULT_STREAMS_HZ.items()}
        self._next_due = {name: 0.0 for name in self.intervals_s}
        self.unhandled = 0
        self.handler_errors = 0
        self.px4_mode_peers: set = set()                  # --gcs-px4: these get PX4's custom_mode numbering
        self.refused = 0                                  # hostile or malformed values, dropped
        self.last_heartbeat_s: float | None = None        # last GCS heartbeat, autopilot time
        self.services = []                                # objects with handle(msg, now) -> bool
        self.drop_rate = telemetry.DropRate()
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
            "MANUAL_CONTROL": self._pilot,
            "RC_CHANNELS_OVERRIDE": self._pilot,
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

    def send_heartbeat(self, snap: VehicleSnapshot | None = None) -> None:
        snap = snap or self.snapshot(False)
        heartbeat = telemetry.heartbeat(self.link.mav, snap)
        if not self.px4_mode_peers:
            self.link.send(heartbeat)
            return
        px4 = telemetry.heartbeat(self.link.mav, snap, px4=True)
        self.link.send_bytes(heartbeat.pack(self.link.mav),
                             [p for p in self.link.peers if p not in self.px4_mode_peers])
        self.link.send_bytes(px4.pack(self.link.mav), [p for p in self.link.peers if p in self.px4_mode_peers])

    def send_streams(self, now_s: float) -> None:
        due = []
        for name, interval in self.intervals_s.items():
            if interval <= 0 or now_s + 1e-9 < self._next_due[name]:
                continue
            self._next_due[name] = max(self._next_due[name] + interval, now_s)
            due.append(name)
        if due:
            snap = self.snapshot(not telemetry.HEALTH_STREAMS.isdisjoint(due))     # one snapshot for them all
            for name in due:
                self.send_message(name, now_s, snap)

    def set_interval(self, name: str, interval_s: float) -> None:
        """interval_s <= 0 stops the stream (never the heartbeat)."""
        if name in _ALWAYS and interval_s <= 0:
            return
        self.intervals_s[name] = interval_s
        self._next_due[name] = 0.0

    def send_message(self, name: str, now_s: float, snap: VehicleSnapshot | None = None) -> bool:
        """Send one ``name`` now; False if there is nothing to send yet."""
        snap = snap or self.snapshot(name in telemetry.HEALTH_STREAMS)
        if name == "HEARTBEAT":
            self.send_heartbeat(snap)
            return True
        if name == "SYS_STATUS":
            messages = [telemetry.sys_status(self.link.mav, snap,
                                             self.drop_rate.update(snap.dropped_packets, snap.received_packets))]
        elif name == "MISSION_CURRENT":
            messages = [self.mission_current(snap.mission_state)]
        else:
            messages = telemetry.encode(name, self.link.mav, snap, now_s)
        for msg in messages:
            self.link.send(msg)
        return bool(messages)

    # -- incoming ---------------------------------------------------------
    def receive(self, msg) -> None:
        """Handle one message from a ground station; a handler bug must not take the vehicle down:
        it is counted and reported once."""
        try:
            self.handle(msg, time.monotonic())
        except Exception as exc:
            self.handler_errors += 1
            if self.handler_errors == 1:
                traceback.print_exception(exc, file=sys.stderr)
                self.statustext(mavlink.MAV_SEVERITY_CRITICAL, f"GCS {msg.get_type()} failed: {type(exc).__name__}")

    def handle(self, msg, now_s: float) -> None:
        handler = self._handlers.get(msg.get_type())
        if handler is not None:
            handler(msg, now_s)
            return
        for service in self.services:
            if service.handle(msg, now_s):
                return
        if msg.get_type() == "FILE_TRANSFER_PROTOCOL":
            reply = ftp_nak_reply(msg)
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
        self.ack(msg.command, self.commands.command(msg.command, params, None, sender=msg.get_srcSystem()), msg)

    def _command_int(self, msg, now_s: float) -> None:
        if not self._for_us(msg) or not self.allow_reply(now_s, msg):
            return
        # x, y are degrees * 1e7 in global frames (MAV_CMD_DO_REPOSITION and friends).
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7, msg.z)
        self.ack(msg.command, self.commands.command(msg.command, params, msg.frame, sender=msg.get_srcSystem()), msg)

    def _set_mode_msg(self, msg, now_s: float) -> None:
        # The legacy SET_MODE message (MAVProxy sends it for "mode NAME" on some versions).
        if msg.target_system in (0, self.link.mav.srcSystem):
            self.commands.command(mavlink.MAV_CMD_DO_SET_MODE, (msg.base_mode, msg.custom_mode, 0, 0, 0, 0, 0), None)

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
            self.commands.ignore_setpoint("target")      # no ACK exists for it: counted, as every ignored set-point
            return
        self.commands.guided_position_target(msg)

    def _target_global(self, msg, now_s: float) -> None:
        if not self._for_us(msg):
            return
        z_ignored = bool(msg.type_mask & 0b100)
        if msg.coordinate_frame not in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_FRAME_GLOBAL_INT,
                                        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL) or \
                not (z_ignored or math.isfinite(msg.alt)) or (z_ignored and msg.type_mask & 0b011):
            self.refused += 1
            return
        if msg.type_mask & 0b011 == 0b011:
            self.commands.depth_target(-msg.alt)       # altitude only: a depth to hold (ArduSub in ALT_HOLD)
        elif msg.type_mask & 0b011:
            self.refused += 1
        else:   # no depth (z ignored, as Rover's clients may send): NaN, which only a surface vessel takes
            self.commands.guided_target_global(msg.lat_int * 1e-7, msg.lon_int * 1e-7,
                                               math.nan if z_ignored else -msg.alt)

    def _pilot(self, msg, now_s: float) -> None:
        # ArduSub takes pilot input aimed at it only (no broadcast): MANUAL_CONTROL has one target field.
        if msg.get_type() == "MANUAL_CONTROL":
            ours = msg.target == self.link.mav.srcSystem
        else:
            ours = msg.target_system == self.link.mav.srcSystem and \
                msg.target_component in (0, self.link.mav.srcComponent)
        if not ours:
            self.commands.pilot_refused("target")
            return
        self.commands.pilot_input(msg, now_s)

