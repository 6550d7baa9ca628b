"""QGroundControl's mission file (``.plan``, JSON): the reader and the writer.

A plan holds ``mission.items`` and ``mission.plannedHomePosition`` ([lat, lon, alt AMSL]).
As QGC does for an ArduPilot-style vehicle, reading puts home first (seq 0, frame
MAV_FRAME_GLOBAL: the vehicle stores it and never flies it) and numbers the plan's items
from 1, so a plan and a QGC WPL 110 file of the same mission upload the same items.
Only ``SimpleItem`` entries (one MAVLink mission item each) are read; QGC's complex items
(survey, corridor and structure scans, landing patterns) are patterns QGC expands for
vehicles it knows, and are refused by name: re-save them from QGC as simple waypoints.
Numbers a command ignores may be null in the file (NaN on the link), as QGC writes them.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

HOME_FRAMES = (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT)


class PlanError(ValueError):
    """A plan file this tool cannot read, naming where."""


def _number(value, where: str) -> float:
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PlanError(f"{where}: {value!r} is not a number")
    return float(value)


def _item(seq: int, frame: int, command: int, params, autocontinue: bool = True, current: int = 0):
    p = list(params) + [math.nan] * (7 - len(params))
    return mavlink.MAVLink_mission_item_message(0, 0, seq, frame, command, current, int(bool(autocontinue)),
                                                *p[:7], mavlink.MAV_MISSION_TYPE_MISSION)


def load_plan(path: str | os.PathLike) -> list:
    """The plan's mission as MISSION_ITEM messages (float degrees), home first; PlanError naming
    the item (``mission.items[3]``) or the JSON line for anything it cannot read or fly."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise PlanError(f"{path}: line {exc.lineno} column {exc.colno}: not valid JSON ({exc.msg})") from None
    except UnicodeDecodeError:
        raise PlanError(f"{path}: not a text file") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise PlanError(f"{path}: not a QGroundControl plan (no \"fileType\": \"Plan\")")
    mission = doc.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise PlanError(f"{path}: no mission.items list")
    home = mission.get("plannedHomePosition")
    if not (isinstance(home, list) and len(home) == 3):
        raise PlanError(f"{path}: mission.plannedHomePosition must be [lat, lon, alt]")
    lat, lon, alt = (_number(v, f"{path}: mission.plannedHomePosition") for v in home)
    items = [_item(0, mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_NAV_WAYPOINT, (0, 0, 0, 0, lat, lon, alt),
                   current=1)]
    for index, entry in enumerate(mission["items"]):
        where = f"{path}: mission.items[{index}]"
        if not isinstance(entry, dict):
            raise PlanError(f"{where}: not an object")
        kind = entry.get("type")
        if kind == "ComplexItem":
            raise PlanError(f"{where}: a {entry.get('complexItemType', 'complex')!r} complex item: this vehicle "
                            "flies simple mission items only (re-save the pattern as waypoints)")
        if kind != "SimpleItem":
            raise PlanError(f"{where}: type {kind!r} is not SimpleItem")
        params = entry.get("params")
        if not (isinstance(params, list) and len(params) == 7):
            raise PlanError(f"{where}: params must be a list of 7 numbers or nulls")
        try:
            command, frame = int(entry["command"]), int(entry.get("frame", mavlink.MAV_FRAME_MISSION))
        except (KeyError, TypeError, ValueError):
            raise PlanError(f"{where}: command and frame must be whole numbers") from None
        values = [_number(v, f"{where}: params[{k}]") for k, v in enumerate(params)]
        items.append(_item(len(items), frame, command, values, entry.get("autoContinue", True)))
    return items


def _json_number(value: float):
    return None if math.isnan(value) else (int(value) if float(value).is_integer() and abs(value) < 2**53 else value)


def save_plan(path: str | os.PathLike, items) -> None:
    """Write ``items`` (MISSION_ITEM-like, float degrees) as a plan QGC opens: a home entry at
    seq 0 becomes plannedHomePosition (without one, the first position's lat/lon at 0 m)."""
    items = list(items)
    home = None
    if items and items[0].seq == 0 and items[0].frame in HOME_FRAMES \
            and items[0].command == mavlink.MAV_CMD_NAV_WAYPOINT:
        home, items = items[0], items[1:]
    if home is not None:
        planned = [home.x, home.y, home.z]
    else:
        first = next((it for it in items if it.frame in HOME_FRAMES + (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,)
                      and math.isfinite(it.x) and math.isfinite(it.y)), None)
        planned = [first.x, first.y, 0.0] if first is not None else [0.0, 0.0, 0.0]
    entries = []
    for n, it in enumerate(items, start=1):
        params = [it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z]
        entries.append({"type": "SimpleItem", "doJumpId": n, "command": int(it.command), "frame": int(it.frame),
                        "autoContinue": bool(it.autocontinue), "params": [_json_number(float(v)) for v in params],
                        "Altitude": _json_number(float(it.z)), "AltitudeMode": 1, "AMSLAltAboveTerrain": None})
    doc = {"fileType": "Plan", "version": 1, "groundStation": "auvpilot",
           "mission": {"version": 2, "firmwareType": mavlink.MAV_AUTOPILOT_GENERIC,
                       "vehicleType": mavlink.MAV_TYPE_SUBMARINE, "globalPlanAltitudeMode": 1,
                       "cruiseSpeed": 1, "hoverSpeed": 1, "items": entries,
                       "plannedHomePosition": [_json_number(float(v)) for v in planned]},
           "geoFence": {"version": 2, "circles": [], "polygons": []},
           "rallyPoints": {"version": 2, "points": []}}
    Path(path).write_text(json.dumps(doc, indent=4) + "\n", encoding="utf-8")
