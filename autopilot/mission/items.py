"""Mission items as data, their wire conversions and their validation.

An item keeps what MAVLink's MISSION_ITEM carries, in SI and degrees:
``x``/``y`` latitude/longitude in degrees (float), ``z`` metres up, so a
depth is ``-z`` (MAV_FRAME_GLOBAL_RELATIVE_ALT, as ArduSub). The deprecated
``_INT`` frames are folded into their plain twins on the way in (the
integer scaling lives in MISSION_ITEM_INT itself), so the rest of the
autopilot sees one frame per meaning.

Validation answers with the MAV_MISSION_RESULT a GCS shows to its user;
see ``validate_item`` for the rules and docs/MISSIONS.md for the table.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from pymavlink.dialects.v20 import common as mavlink

from autopilot.params import ParamDef

PARAMS = [
    ParamDef("MIS_MAX_ITEMS", 700, 1, 65535, "",
             "Most mission items accepted in one upload (more: MAV_MISSION_NO_SPACE)", is_int=True),
    ParamDef("MIS_MAX_DEPTH", 100.0, 0.0, 11000.0, "m",
             "Deepest waypoint accepted (deeper: MAV_MISSION_INVALID_PARAM7)"),
    ParamDef("MIS_MAX_SPEED", 3.0, 0.0, 20.0, "m/s",
             "Fastest DO_CHANGE_SPEED accepted (faster: MAV_MISSION_INVALID_PARAM2)"),
    ParamDef("MIS_TIMEOUT", 1.5, 0.1, 10.0, "s",
             "Upload: time without the requested item before it is requested again"),
    ParamDef("MIS_RETRIES", 5, 0, 20, "", "Upload: re-requests of one item before the upload is cancelled",
             is_int=True),
]

NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT
NAV_LOITER_UNLIM = mavlink.MAV_CMD_NAV_LOITER_UNLIM
NAV_LOITER_TIME = mavlink.MAV_CMD_NAV_LOITER_TIME
NAV_RETURN_TO_LAUNCH = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
NAV_LAND = mavlink.MAV_CMD_NAV_LAND
NAV_DELAY = mavlink.MAV_CMD_NAV_DELAY
DO_CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED
DO_JUMP = mavlink.MAV_CMD_DO_JUMP
CONDITION_DELAY = mavlink.MAV_CMD_CONDITION_DELAY

NAV_COMMANDS = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME,
                          NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_DELAY})
SUPPORTED_COMMANDS = NAV_COMMANDS | {DO_CHANGE_SPEED, DO_JUMP, CONDITION_DELAY}
# Items that go to a place (x, y, z used); RTL goes home, NAV_DELAY stays put.
POSITION_COMMANDS = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_LAND})

FRAME_GLOBAL = mavlink.MAV_FRAME_GLOBAL                      # absolute; z above the sea-level datum
FRAME_RELATIVE = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT       # z above the surface (ArduSub)
FRAME_MISSION = mavlink.MAV_FRAME_MISSION                    # no position (DO / CONDITION items)
FRAME_TERRAIN = mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT         # z above the bottom (the DVL's range)
_FOLD_INT_FRAME = {mavlink.MAV_FRAME_GLOBAL_INT: FRAME_GLOBAL,
                   mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: FRAME_RELATIVE,
                   mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT}
_GLOBAL_FRAMES = {FRAME_GLOBAL, FRAME_RELATIVE, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
                  *_FOLD_INT_FRAME}
POSITION_FRAMES = frozenset({FRAME_GLOBAL, FRAME_RELATIVE, FRAME_TERRAIN})
# DO/CONDITION items and RTL ignore x/y/z, and clients label them with any of these.
NO_POSITION_FRAMES = frozenset({FRAME_GLOBAL, FRAME_RELATIVE, FRAME_MISSION})

# Which fields each command reads (1-4 = param1-4, 5 = x, 6 = y, 7 = z).
_USED_FIELDS = {
    NAV_WAYPOINT: (1, 2, 5, 6, 7),          # hold s, acceptance radius m; param3 pass radius, param4 yaw ignored
    NAV_LOITER_UNLIM: (5, 6, 7),
    NAV_LOITER_TIME: (1, 5, 6, 7),          # time s
    NAV_RETURN_TO_LAUNCH: (),
    NAV_LAND: (5, 6),                       # surface at x, y (0, 0: where the vehicle is)
    NAV_DELAY: (1,),                        # delay s (-1 with a time of day: not supported)
    DO_CHANGE_SPEED: (2,),                  # param1 speed type ignored, param2 speed m/s (-1: no change)
    DO_JUMP: (1, 2),                        # target seq, repeat count (-1: for ever)
    CONDITION_DELAY: (1,),                  # delay s
}
_INVALID_FIELD = {1: mavlink.MAV_MISSION_INVALID_PARAM1, 2: mavlink.MAV_MISSION_INVALID_PARAM2,
                  3: mavlink.MAV_MISSION_INVALID_PARAM3, 4: mavlink.MAV_MISSION_INVALID_PARAM4,
                  5: mavlink.MAV_MISSION_INVALID_PARAM5_X, 6: mavlink.MAV_MISSION_INVALID_PARAM6_Y,
                  7: mavlink.MAV_MISSION_INVALID_PARAM7}


def result_name(result: int) -> str:
    """'MAV_MISSION_INVALID_PARAM7' for 12, for messages and logs."""
    entry = mavlink.enums["MAV_MISSION_RESULT"].get(result)
    return entry.name if entry else str(result)


@dataclass(frozen=True)
class MissionItem:
    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0.0          # latitude, degrees (for global frames)
    y: float = 0.0          # longitude, degrees
    z: float = 0.0          # metres up; depth_m = -z

    @property
    def depth_m(self) -> float:
        return -self.z

    @property
    def height_m(self) -> float | None:
        """Height above the bottom for a terrain-frame item, else None (the item gives a depth)."""
        return self.z if self.frame == FRAME_TERRAIN else None

    @property
    def is_nav(self) -> bool:
        return self.command in NAV_COMMANDS

    def field(self, index: int) -> float:
        """Field by MAVLink's number: 1-4 param1-4, 5 x, 6 y, 7 z."""
        return (self.param1, self.param2, self.param3, self.param4, self.x, self.y, self.z)[index - 1]

    def with_seq(self, seq: int) -> MissionItem:
        return replace(self, seq=seq)

    @classmethod
    def from_msg(cls, msg) -> MissionItem:
        """From a decoded MISSION_ITEM_INT (x, y in 1e-7 degrees) or MISSION_ITEM (float degrees)."""
        frame = int(msg.frame)
        x, y = msg.x, msg.y
        if msg.get_type() == "MISSION_ITEM_INT" and frame in _GLOBAL_FRAMES:
            x, y = x * 1e-7, y * 1e-7
        return cls(seq=int(msg.seq), frame=_FOLD_INT_FRAME.get(frame, frame), command=int(msg.command),
                   current=int(msg.current), autocontinue=int(msg.autocontinue),
                   param1=float(msg.param1), param2=float(msg.param2), param3=float(msg.param3),
                   param4=float(msg.param4), x=float(x), y=float(y), z=float(msg.z))

    def to_item_int(self, target_system: int, target_component: int, mission_type: int = 0):
        """MISSION_ITEM_INT for download (degrees scaled to 1e7 and rounded, as the spec says)."""
        if self.frame in _GLOBAL_FRAMES:
            x, y = _deg_to_e7(self.x), _deg_to_e7(self.y)
        else:
            x, y = _int_field(self.x), _int_field(self.y)
        return mavlink.MAVLink_mission_item_int_message(
            target_system, target_component, self.seq, self.frame, self.command, self.current,
            self.autocontinue, self.param1, self.param2, self.param3, self.param4, x, y, self.z,
            mission_type)

    def to_item(self, target_system: int, target_component: int, mission_type: int = 0):
        """Legacy MISSION_ITEM (float32 degrees: about 1 m of resolution, hence deprecated)."""
        return mavlink.MAVLink_mission_item_message(
            target_system, target_component, self.seq, self.frame, self.command, self.current,
            self.autocontinue, self.param1, self.param2, self.param3, self.param4,
            self.x, self.y, self.z, mission_type)


def _deg_to_e7(deg: float) -> int:
    return int(round(deg * 1e7)) if math.isfinite(deg) else 0


def _int_field(value: float) -> int:
    return int(round(value)) if math.isfinite(value) else 0


def is_home_item(item: MissionItem) -> bool:
    """True if ``item`` is the ArduPilot-style home entry at seq 0 (stored, never flown).

    QGC WPL files (MAVProxy ``wp save``/``wp load``, Mission Planner) and QGC
    talking to ArduPilot put home at seq 0 as a NAV_WAYPOINT in the absolute
    frame MAV_FRAME_GLOBAL (0) or GLOBAL_INT (5). MAVSDK and QGC-for-PX4 make
    seq 0 the first item to fly, in GLOBAL_RELATIVE_ALT(_INT). The frame is
    the tell; the ``current`` flag is not (both conventions set it on seq 0).
    """
    return item.seq == 0 and item.command == NAV_WAYPOINT and item.frame == FRAME_GLOBAL


def validate_item(item: MissionItem, max_depth_m: float = math.inf,
                  max_speed_m_s: float = math.inf) -> int:
    """MAV_MISSION_ACCEPTED, or the result code that says what is wrong with one item.

    In order: unknown command -> UNSUPPORTED; frame -> UNSUPPORTED_FRAME;
    a field the command reads that is not finite -> INVALID_PARAMn for that
    field (a field it ignores may be NaN, as clients fill unused fields with
    NaN; infinity is refused anywhere); latitude outside +-90 ->
    INVALID_PARAM5_X, longitude outside +-180 -> INVALID_PARAM6_Y; a target
    above the surface (z > 0) or deeper than ``max_depth_m`` ->
    INVALID_PARAM7 (in MAV_FRAME_GLOBAL_TERRAIN_ALT z is the height above the
    bottom: negative, or more than ``max_depth_m``, -> INVALID_PARAM7);
    negative times or radii -> INVALID_PARAMn; a speed above
    ``max_speed_m_s`` -> INVALID_PARAM2; a DO_JUMP target or repeat count
    that is not a whole number >= 0 (-1 allowed for the count) ->
    INVALID_PARAM1/2. The home entry (see ``is_home_item``) is only checked
    for finite, in-range lat/lon: its altitude is above sea level by nature.
    """
    if item.command not in SUPPORTED_COMMANDS:
        return mavlink.MAV_MISSION_UNSUPPORTED
    allowed = POSITION_FRAMES if item.command in POSITION_COMMANDS else NO_POSITION_FRAMES
    if item.frame not in allowed:
        return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    home = is_home_item(item)
    used = (5, 6) if home else _USED_FIELDS[item.command]
    for index in range(1, 8):
        value = item.field(index)
        if math.isinf(value) or (index in used and math.isnan(value)):
            return _INVALID_FIELD[index]
    if 5 in used and not -90.0 <= item.x <= 90.0:
        return mavlink.MAV_MISSION_INVALID_PARAM5_X
    if 6 in used and not -180.0 <= item.y <= 180.0:
        return mavlink.MAV_MISSION_INVALID_PARAM6_Y
    if home:
        return mavlink.MAV_MISSION_ACCEPTED
    if 7 in used and item.frame == FRAME_TERRAIN:
        if not 0.0 <= item.z <= max_depth_m:
            return mavlink.MAV_MISSION_INVALID_PARAM7
    elif 7 in used and (item.z > 0.0 or -item.z > max_depth_m):
        return mavlink.MAV_MISSION_INVALID_PARAM7
    cmd = item.command
    if cmd in (NAV_WAYPOINT, NAV_LOITER_TIME, NAV_DELAY, CONDITION_DELAY) and item.param1 < 0.0:
        return mavlink.MAV_MISSION_INVALID_PARAM1
    if cmd == NAV_WAYPOINT and item.param2 < 0.0:
        return mavlink.MAV_MISSION_INVALID_PARAM2
    if cmd == DO_CHANGE_SPEED and item.param2 != -1.0 and not 0.0 <= item.param2 <= max_speed_m_s:
        return mavlink.MAV_MISSION_INVALID_PARAM2
    if cmd == DO_JUMP:
        if item.param1 < 0.0 or not float(item.param1).is_integer():
            return mavlink.MAV_MISSION_INVALID_PARAM1
        if item.param2 < -1.0 or not float(item.param2).is_integer():
            return mavlink.MAV_MISSION_INVALID_PARAM2
    return mavlink.MAV_MISSION_ACCEPTED


def validate_mission(items: Sequence[MissionItem]) -> tuple[int, int | None]:
    """Checks that need the whole list: (result, seq of the offending item or None).

    Items must be numbered 0..n-1 (INVALID_SEQUENCE); a DO_JUMP must land on
    an existing item other than itself and other than the home entry
    (INVALID_PARAM1).
    """
    home = bool(items) and is_home_item(items[0])
    for i, item in enumerate(items):
        if item.seq != i:
            return mavlink.MAV_MISSION_INVALID_SEQUENCE, item.seq
        if item.command == DO_JUMP:
            target = int(item.param1)
            if target >= len(items) or target == i or (home and target == 0):
                return mavlink.MAV_MISSION_INVALID_PARAM1, i
    return mavlink.MAV_MISSION_ACCEPTED, None


def validator_from_params(params) -> Callable[[MissionItem], int]:
    """A ``validate(item) -> MAV_MISSION_RESULT`` that reads MIS_MAX_DEPTH/MIS_MAX_SPEED live."""
    def validate(item: MissionItem) -> int:
        return validate_item(item, params["MIS_MAX_DEPTH"], params["MIS_MAX_SPEED"])
    return validate
