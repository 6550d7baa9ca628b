"""The command dispatcher: MAV_CMD from COMMAND_LONG / COMMAND_INT (and the legacy SET_MODE),
and GUIDED position targets, each answered with the MAV_RESULT a COMMAND_ACK carries.

A command that cannot apply is refused and changes nothing: DENIED for a value or state that
does not allow it, UNSUPPORTED for a command or option not implemented, TEMPORARILY_REJECTED
for what may succeed later. gcs.py decodes and acks; this module decides. It sees the vehicle
through the objects it is given, never the Autopilot.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from typing import Protocol

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ..coordination.context import VehicleContext
from ..coordination.modes import AUTO, GUIDED, ModeManager
from ..coordination.pilot import from_manual_control, from_rc_override
from ..guidance.offboard import limits_violation
from ..mission.protocol import MissionProtocol
from .gcs import DEFAULT_STREAMS_HZ, STREAM_IDS
from .param_protocol import preflight_storage
from .position_target import decode_local_ned
from .px4 import mode_from_px4


class Telemetry(Protocol):
    """The ground-station link as commands use it."""

    def send_message(self, name: str, now_s: float) -> bool: ...

    def set_interval(self, name: str, interval_s: float) -> None: ...

    def refusal_text(self, severity: int, text: str) -> None: ...

    def statustext(self, severity: int, text: str) -> None: ...


class CommandDispatcher:
    """``now()`` is the autopilot's time; ``reload_mission()`` reads the saved mission again; ``ship``
    is a surface vessel's pilot (coordination/ship.py), None for a submarine."""

    def __init__(self, params, modes: ModeManager, vehicle: VehicleContext, mission: MissionProtocol,
                 telemetry: Telemetry, now: Callable[[], float], param_store=None, ship=None,
                 reload_mission: Callable[[], None] = lambda: None):
        self.params, self.modes, self.vehicle, self.mission = params, modes, vehicle, mission
        self.telemetry, self.now, self.param_store, self.ship = telemetry, now, param_store, ship
        self.reload_mission = reload_mission
        self.reboot_requested = False
        self.shutdown_requested = False
        self.refused = 0                         # GUIDED targets refused (out of range, or not in GUIDED)
        self.setpoints_ignored: Counter = Counter()   # SET_POSITION_TARGET_LOCAL_NED ignored, by reason
        self.armed_by: int | None = None              # the station whose arm command was accepted: the pilot's
        self._sender: int | None = None

    def command(self, command: int, p: tuple, frame: int | None, sender: int | None = None) -> int:
        """Run one MAV_CMD (from COMMAND_LONG or COMMAND_INT, sent by system ``sender``); returns the
        MAV_RESULT for its COMMAND_ACK."""
        self._sender = sender
        handler = self._COMMANDS.get(command)
        if handler is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if command == mavlink.MAV_CMD_DO_REPOSITION:
            return handler(self, p, frame)                # DO_REPOSITION uses NaN for "unchanged"
        # MAVSDK fills the parameters a command does not use with NaN: those
        # read as 0 ("unset"). NaN in a parameter the command reads, or an
        # infinity anywhere in param1-4, is refused.
        reads = self._READS.get(command, (0, 1, 2, 3))
        if any(not math.isfinite(p[i]) for i in reads) or any(math.isinf(v) for v in p[:4]):
            return mavlink.MAV_RESULT_DENIED
        p = tuple(0.0 if math.isnan(v) else v for v in p[:4]) + tuple(p[4:])
        return handler(self, p, frame)

    def set_mode(self, number: int) -> int:
        v = self.vehicle
        if self.ship is not None:
            mode = self.modes.modes.get(number)
            if not self.ship.has_mode(number) and mode is not None and mode.needs_depth:   # no depth loop
                self.telemetry.statustext(mavlink.MAV_SEVERITY_WARNING, f"{mode.name}: no depth on a surface vessel")
                return mavlink.MAV_RESULT_DENIED
            self.ship.stop()
            if number == AUTO and v.nav_ok() and v.position_ok():
                why = self.ship.start(self.ship.mission_waypoints(v.mission_store.items, v.to_ned), v.state.yaw_rad)
                if why is not None:
                    self.telemetry.statustext(mavlink.MAV_SEVERITY_WARNING, why)
                    return mavlink.MAV_RESULT_DENIED
        ok, why = self.modes.set_mode(number, v.state, v.nav_ok(), v.position_ok())
        if not ok:
            self.telemetry.refusal_text(mavlink.MAV_SEVERITY_WARNING, why)
            return mavlink.MAV_RESULT_DENIED
        if self.ship is not None and number != AUTO:
            self.ship.enter(number, v.state)          # the ship's HOLD and GUIDED (coordination/ship.py)
        return mavlink.MAV_RESULT_ACCEPTED

    # -- GUIDED ------------------------------------------------------------
    def guided_position_target(self, msg) -> bool:
        """SET_POSITION_TARGET_LOCAL_NED (links/position_target.py): a destination, or one set-point of a
        trajectory stream. It has no ACK: what is not applied is counted by reason, and nothing changes."""
        nav = self.vehicle.state
        if self.modes.mode.number != GUIDED or nav is None or not self.vehicle.position_ok():
            return self.ignore_setpoint("mode")
        n, e, _ = nav.position_ned_m
        sp = decode_local_ned(msg, (n, e), nav.depth_m, nav.yaw_rad)
        if isinstance(sp, str):
            return self.ignore_setpoint(sp)
        if self.ship is not None:                     # a ship takes destinations, not set-point streams
            return self.ship_target(*sp.ne_m) if sp.is_destination else self.ignore_setpoint("ship")
        p = self.params
        why = limits_violation(sp, p["MIS_MAX_DEPTH"], p["GUID_SPEED_MAX"], p["GUID_ACCEL_MAX"])
        if why is not None:
            return self.ignore_setpoint(why)
        if sp.is_destination:
            return self.guided_target_local(*sp.ne_m, nav.depth_m if sp.depth_m is None else sp.depth_m)
        self.modes.mode.set_trajectory(nav, sp)
        return True

    def ignore_setpoint(self, reason: str) -> bool:
        self.setpoints_ignored[reason] += 1
        self.refused += 1
        return False

    def guided_target_local(self, north_m: float, east_m: float, down_m: float) -> bool:
        if not self.vehicle.position_ok() or down_m < 0:
            self.refused += 1
            return False
        lat, lon = self.vehicle.to_geo(north_m, east_m)
        return self.guided_target_global(lat, lon, down_m)

    def ship_target(self, north_m: float, east_m: float) -> bool:
        """A surface vessel's GUIDED destination (its altitude ignored, as Rover does)."""
        nav = self.vehicle.state
        if self.modes.mode.number != GUIDED or nav is None or not (math.isfinite(north_m) and math.isfinite(east_m)):
            self.refused += 1
            return False
        why = self.ship.go_to((north_m, east_m), nav)
        if why is not None:
            self.telemetry.statustext(mavlink.MAV_SEVERITY_WARNING, why)
            self.refused += 1
            return False
        # the mode's own target too: what NAV_CONTROLLER_OUTPUT reports (the ship's pilot flies it)
        self.modes.mode.set_target(nav, *self.vehicle.to_geo(north_m, east_m), nav.depth_m)
        return True

    def guided_target_global(self, lat_deg: float, lon_deg: float, depth_m: float) -> bool:
        mode, nav = self.modes.mode, self.vehicle.state
        if not (math.isfinite(lat_deg) and math.isfinite(lon_deg) and abs(lat_deg) <= 90 and abs(lon_deg) <= 180):
            self.refused += 1
            return False
        if self.ship is not None and self.vehicle.position_ok():     # a surface vessel: no depth
            return self.ship_target(*self.vehicle.to_ned(lat_deg, lon_deg))
        if self.ship is not None or mode.number != GUIDED or nav is None or \
                not 0.0 <= depth_m <= self.params["MIS_MAX_DEPTH"]:
            self.refused += 1
            return False
        mode.set_target(nav, lat_deg, lon_deg, depth_m)
        return True

    def depth_target(self, depth_m: float) -> bool:
        """A depth alone (SET_POSITION_TARGET_GLOBAL_INT with x and y ignored): the new depth of the
        depth-holding modes, as ArduSub takes it in ALT_HOLD."""
        mode = self.modes.mode
        if not hasattr(mode, "set_depth") or not 0.0 <= depth_m <= self.params["MIS_MAX_DEPTH"]:
            self.refused += 1
            return False
        mode.set_depth(depth_m)
        return True

    # -- the pilot ----------------------------------------------------------
    def pilot_input(self, msg, now_s: float) -> bool:
        """MANUAL_CONTROL or RC_CHANNELS_OVERRIDE (aimed at us; links/gcs.py checked): the sticks, if
        they come from the station that armed the vehicle (any station while disarmed)."""
        pilot = self.vehicle.pilot
        if self.modes.armed and self.armed_by is not None and msg.get_srcSystem() != self.armed_by:
            pilot.refuse("sender")
            return False
        if msg.get_type() == "MANUAL_CONTROL":
            sticks = from_manual_control(msg.x, msg.y, msg.z, msg.r, msg.buttons, pilot.counts)
        else:
            sticks = from_rc_override([getattr(msg, f"chan{i}_raw") for i in range(1, 9)], pilot.sticks, pilot.counts)
        pilot.accept(sticks, now_s)
        return True

    def pilot_refused(self, reason: str) -> None:
        self.vehicle.pilot.refuse(reason)

    # -- the handlers: (self, params 1-7, MAV_FRAME or None) -> MAV_RESULT ---
    def _arm(self, p, frame) -> int:
        if p[0] == 1.0:
            was_armed = self.modes.armed
            ok, why = self.modes.arm(self.vehicle.nav_ok())
            if not ok:
                self.telemetry.refusal_text(mavlink.MAV_SEVERITY_CRITICAL, why)
                return mavlink.MAV_RESULT_DENIED
            if not was_armed:
                self.armed_by = self._sender
                self.vehicle.pilot.rearm()
            return mavlink.MAV_RESULT_ACCEPTED
        if p[0] == 0.0:
            self.modes.disarm()
            return mavlink.MAV_RESULT_ACCEPTED
        return mavlink.MAV_RESULT_DENIED

    def _set_mode(self, p, frame) -> int:
        if not (int(p[0]) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
            return mavlink.MAV_RESULT_DENIED
        custom, sub = int(p[1]), int(p[2])
        if self.ship is not None:                     # a surface vessel speaks Rover's mode numbers, or PX4's
            number = mode_from_px4(custom, sub) if sub else self.ship.mode_from_rover(custom)
            return self.set_mode(number) if self.ship.has_mode(number) else mavlink.MAV_RESULT_DENIED
        if sub:
            # MAVSDK (PX4 numbering) puts a sub-mode in param3; ArduSub never does.
            number = mode_from_px4(custom, sub)
            if number is None:
                return mavlink.MAV_RESULT_DENIED
            return self.set_mode(number)
        return self.set_mode(custom)

    def _mission_start(self, p, frame) -> int:
        first = int(p[0])
        if first > 0 and not self.vehicle.mission_store.set_current(first):
            return mavlink.MAV_RESULT_DENIED
        return self.set_mode(AUTO)

    def _set_mission_current(self, p, frame) -> int:
        return self.mission.do_set_mission_current(p[0], p[1])

    def _change_speed(self, p, frame) -> int:
        speed = p[1]
        if speed < 0 or speed > self.params["MIS_MAX_SPEED"]:
            return mavlink.MAV_RESULT_DENIED
        self.modes.set_mission_speed(speed)
        return mavlink.MAV_RESULT_ACCEPTED

    def _request_message(self, p, frame) -> int:
        msg_id = int(p[0])
        name = "AUTOPILOT_VERSION" if msg_id == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION else STREAM_IDS.get(msg_id)
        if name is None or not self.telemetry.send_message(name, self.now()):
            return mavlink.MAV_RESULT_DENIED
        return mavlink.MAV_RESULT_ACCEPTED

    def _capabilities(self, p, frame) -> int:
        self.telemetry.send_message("AUTOPILOT_VERSION", self.now())
        return mavlink.MAV_RESULT_ACCEPTED

    def _home(self, p, frame) -> int:
        return mavlink.MAV_RESULT_ACCEPTED if self.telemetry.send_message("HOME_POSITION", self.now()) \
            else mavlink.MAV_RESULT_TEMPORARILY_REJECTED

    def _message_interval(self, p, frame) -> int:
        name = STREAM_IDS.get(int(p[0]))
        if name is None:
            return mavlink.MAV_RESULT_DENIED
        interval_us = p[1]
        if interval_us == 0:
            self.telemetry.set_interval(name, 1.0 / DEFAULT_STREAMS_HZ[name])
        else:
            self.telemetry.set_interval(name, interval_us * 1e-6 if interval_us > 0 else 0.0)
        return mavlink.MAV_RESULT_ACCEPTED

    def _storage(self, p, frame) -> int:
        result = preflight_storage(p[0], self.params, self.param_store)
        if result == mavlink.MAV_RESULT_ACCEPTED and int(p[1]) == 0 and self.vehicle.mission_store.path is not None:
            self.reload_mission()
        return result

    def _reboot(self, p, frame) -> int:
        if self.modes.armed:
            self.telemetry.refusal_text(mavlink.MAV_SEVERITY_WARNING, "Reboot refused: disarm first")
            return mavlink.MAV_RESULT_DENIED
        if p[0] == 1.0:
            self.reboot_requested = True
        elif p[0] == 2.0:
            self.shutdown_requested = True
        elif p[0] != 0.0:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if self.param_store is not None:
            self.param_store.save(self.params)
        return mavlink.MAV_RESULT_ACCEPTED

    def _reposition(self, p, frame) -> int:
        if p[1] and int(p[1]) & mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE and self.modes.mode.number != GUIDED:
            if self.set_mode(GUIDED) != mavlink.MAV_RESULT_ACCEPTED:
                return mavlink.MAV_RESULT_DENIED
        if self.modes.mode.number != GUIDED or frame is None:
            return mavlink.MAV_RESULT_DENIED
        lat, lon, alt = p[4], p[5], p[6]
        depth = self.vehicle.state.depth_m if not math.isfinite(alt) else -alt
        ok = self.guided_target_global(lat, lon, depth)
        return mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_DENIED

    # The parameters (0-based) each command reads; any others may be NaN.
    _READS = {
        mavlink.MAV_CMD_COMPONENT_ARM_DISARM: (0,),
        mavlink.MAV_CMD_DO_SET_MODE: (0, 1),
        mavlink.MAV_CMD_MISSION_START: (),
        mavlink.MAV_CMD_DO_SET_MISSION_CURRENT: (0,),
        mavlink.MAV_CMD_DO_CHANGE_SPEED: (1,),
        mavlink.MAV_CMD_REQUEST_MESSAGE: (0,),
        mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: (),
        mavlink.MAV_CMD_GET_HOME_POSITION: (),
        mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: (0, 1),
        mavlink.MAV_CMD_PREFLIGHT_STORAGE: (0,),
        mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: (0,),
    }

    _COMMANDS = {
        mavlink.MAV_CMD_COMPONENT_ARM_DISARM: _arm,
        mavlink.MAV_CMD_DO_SET_MODE: _set_mode,
        mavlink.MAV_CMD_MISSION_START: _mission_start,
        mavlink.MAV_CMD_DO_SET_MISSION_CURRENT: _set_mission_current,
        mavlink.MAV_CMD_DO_CHANGE_SPEED: _change_speed,
        mavlink.MAV_CMD_REQUEST_MESSAGE: _request_message,
        mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _capabilities,
        mavlink.MAV_CMD_GET_HOME_POSITION: _home,
        mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: _message_interval,
        mavlink.MAV_CMD_PREFLIGHT_STORAGE: _storage,
        mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: _reboot,
        mavlink.MAV_CMD_DO_REPOSITION: _reposition,
    }
