"""A small MAVLink ground-station client for the `auv` tools, the scenario
runner and the link benchmark: parameters, missions, commands and modes, the
way MAVProxy and MAVSDK speak them.

One protocol implementation over two transports:

- ``MavutilLink(connection)``: a pymavlink ``mavutil`` connection string
  (``udpin:127.0.0.1:14550`` listens where the autopilot's ``--gcs`` output
  goes; ``udpout:HOST:PORT``, ``tcp:`` and serial ports work too). The
  people-facing tools use it.
- ``RigLink(ground_station)``: the harness's ``tools.gcs.GroundStation``, so
  a script that owns a Rig talks through the same socket that records
  sitl's ground truth.

Nothing answering is ``NoVehicle``; a vehicle that answers "no" is
``Refused`` with the reason (MAV_RESULT / MAV_MISSION_RESULT name and the
vehicle's last STATUSTEXT). Missions are lists of MISSION_ITEM-like objects
with float degrees in x/y (what ``pymavlink.mavwp`` gives); they travel as
MISSION_ITEM_INT, converted here in both directions.
"""

from __future__ import annotations

import collections
import math
import os
import struct
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")          # before mavutil: MAVLink 2 (mission_type, extensions)

from pymavlink import mavutil, mavwp  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from autopilot.mission.store import format_wpl  # noqa: E402
from autopilot.params import from_real32  # noqa: E402

from .qgcplan import load_plan, save_plan  # noqa: E402

DEFAULT_CONNECTION = "udpin:127.0.0.1:14550"

# ArduSub's custom modes: what MAVProxy and pymavlink show for MAV_TYPE_SUBMARINE (docs/ARCHITECTURE.md).
MODES = {"STABILIZE": 0, "ACRO": 1, "ALT_HOLD": 2, "AUTO": 3, "GUIDED": 4, "CIRCLE": 7, "SURFACE": 9,
         "POSHOLD": 16, "MANUAL": 19, "SURFTRAK": 21, "ICE_RETURN": 22}
MODE_NAMES = {v: k for k, v in MODES.items()}

# Frames whose x/y are latitude/longitude: 1e-7 degree integers in MISSION_ITEM_INT.
GLOBAL_FRAMES = frozenset({mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                           mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                           mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})


class NoVehicle(RuntimeError):
    """Nothing answered in time."""


class Refused(RuntimeError):
    """The vehicle answered, and said no."""


def enum_name(enum: str, value: int) -> str:
    entry = mavlink.enums.get(enum, {}).get(value)
    return entry.name if entry is not None else str(value)


def mode_number(name: str) -> int:
    """An ArduSub mode name (or a number) -> the custom mode number."""
    key = name.strip().upper()
    if key.isdigit():
        return int(key)
    if key == "DEPTH_HOLD":
        key = "ALT_HOLD"
    if key not in MODES:
        raise ValueError(f"unknown mode {name!r}; one of {' '.join(sorted(MODES))}")
    return MODES[key]


# ----------------------------------------------------------------------------- transports
class MavutilLink:
    """A pymavlink mavutil connection (string as for mavproxy.py --master)."""

    def __init__(self, connection: str = DEFAULT_CONNECTION, source_system: int = 255,
                 source_component: int = mavlink.MAV_COMP_ID_MISSIONPLANNER):
        self.conn = mavutil.mavlink_connection(connection, source_system=source_system,
                                               source_component=source_component, dialect="ardupilotmega",
                                               autoreconnect=True)
        self.mav = self.conn.mav
        self.mav.robust_parsing = True

    def send(self, msg) -> None:
        self.conn.mav.send(msg)

    def flush(self) -> None:
        pass

    def recv(self, timeout_s: float):
        return self.conn.recv_match(blocking=True, timeout=max(timeout_s, 0.0))

    def close(self) -> None:
        self.conn.close()


class RigLink:
    """The harness's GroundStation (tools/gcs.py) as a transport; it keeps recording as it reads."""

    sends_heartbeat = True        # the GroundStation beats for the rig (and stops when told to)

    def __init__(self, gcs):
        self.gcs = gcs
        self.mav = gcs.mav
        self._queue = collections.deque(maxlen=50000)     # the Rig polls between requests: bounded
        gcs.handlers.append(self._queue.append)

    def send(self, msg) -> None:
        self.gcs.send(msg)

    def recv(self, timeout_s: float):
        if not self._queue:
            self.gcs.poll(max(timeout_s, 0.0))
        return self._queue.popleft() if self._queue else None

    def flush(self) -> None:
        self.gcs.poll(0.0)                                # what is still in the socket is stale too
        self._queue.clear()

    def close(self) -> None:
        if self._queue.append in self.gcs.handlers:
            self.gcs.handlers.remove(self._queue.append)


# ----------------------------------------------------------------------------- the client
class VehicleClient:
    """Talks to one autopilot (system ``target_system``, component 1)."""

    def __init__(self, link, target_system: int | None = None, target_component: int = 1, timeout_s: float = 5.0):
        self.link = link
        self.mav = link.mav
        self.target_system = target_system
        self.target_component = target_component
        self.timeout_s = timeout_s
        self.latest: dict[str, object] = {}
        self.named_values: dict[str, float] = {}
        self.statustexts: list[tuple[int, str]] = []      # (severity, text)
        self.heartbeat_at: float | None = None
        self._last_gcs_heartbeat = 0.0

    def close(self) -> None:
        self.link.close()

    def __enter__(self) -> VehicleClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- receiving ---------------------------------------------------------
    def _from_vehicle(self, msg) -> bool:
        if msg.get_srcComponent() != self.target_component:
            return False
        if self.target_system is None:
            if msg.get_type() != "HEARTBEAT" or msg.type == mavlink.MAV_TYPE_GCS:
                return False
            self.target_system = msg.get_srcSystem()
        return msg.get_srcSystem() == self.target_system

    def _note(self, msg) -> None:
        t = msg.get_type()
        self.latest[t] = msg
        if t == "HEARTBEAT":
            self.heartbeat_at = time.monotonic()
        elif t == "STATUSTEXT":
            self.statustexts.append((msg.severity, msg.text))
        elif t == "NAMED_VALUE_FLOAT":
            self.named_values[msg.name] = msg.value

    def _keepalive(self) -> None:
        if getattr(self.link, "sends_heartbeat", False):
            return
        now = time.monotonic()
        if self.heartbeat_at is not None and now - self._last_gcs_heartbeat >= 1.0:
            self._last_gcs_heartbeat = now
            self.link.send(self.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))

    def recv(self, timeout_s: float):
        """The next message from the vehicle, or None after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while True:
            msg = self.link.recv(max(0.0, min(deadline - time.monotonic(), 0.1)))
            if msg is not None and msg.get_type() != "BAD_DATA" and self._from_vehicle(msg):
                self._note(msg)
                self._keepalive()
                return msg
            if time.monotonic() >= deadline:
                self._keepalive()
                return None

    def wait(self, types, timeout_s: float, condition=lambda m: True):
        """The next message of one of ``types`` meeting ``condition``, or None."""
        types = {types} if isinstance(types, str) else set(types)
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            msg = self.recv(remaining)
            if msg is not None and msg.get_type() in types and condition(msg):
                return msg

    def wait_heartbeat(self, timeout_s: float | None = None):
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        hb = self.wait("HEARTBEAT", timeout_s)
        if hb is None:
            raise NoVehicle(f"no autopilot heartbeat within {timeout_s:g} s")
        return hb

    def last_text(self) -> str:
        return self.statustexts[-1][1] if self.statustexts else ""

    def _texts_since(self, n: int) -> str:
        return "; ".join(t for _, t in self.statustexts[n:])

    # -- commands and modes --------------------------------------------------
    def command(self, command: int, *params: float, timeout_s: float = 3.0, retries: int = 3) -> int:
        """COMMAND_LONG, resent until its COMMAND_ACK; returns the MAV_RESULT."""
        self.link.flush()                 # stale replies must not answer this request
        p = (list(params) + [0.0] * 7)[:7]
        for attempt in range(retries):
            self.link.send(self.mav.command_long_encode(self.target_system, self.target_component, command,
                                                        attempt, *p))
            ack = self.wait("COMMAND_ACK", timeout_s / retries, lambda m: m.command == command)
            if ack is not None:
                return ack.result
        raise NoVehicle(f"no COMMAND_ACK for {enum_name('MAV_CMD', command)}")

    def _expect_accepted(self, what: str, command: int, *params: float) -> None:
        n = len(self.statustexts)
        result = self.command(command, *params)
        if result != mavlink.MAV_RESULT_ACCEPTED:
            self.recv(0.2)                                  # the STATUSTEXT saying why follows the ACK
            why = self._texts_since(n)
            raise Refused(f"{what} refused: {enum_name('MAV_RESULT', result)}" + (f" ({why})" if why else ""))

    def set_mode(self, mode: str | int) -> None:
        number = mode_number(mode) if isinstance(mode, str) else int(mode)
        self._expect_accepted(f"mode {MODE_NAMES.get(number, number)}", mavlink.MAV_CMD_DO_SET_MODE,
                              mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)

    def arm(self) -> None:
        self._expect_accepted("arming", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)

    def disarm(self) -> None:
        self._expect_accepted("disarming", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)

    # -- parameters -------------------------------------------------------------
    def param_list(self, timeout_s: float | None = None, gap_s: float = 0.3) -> dict[str, float]:
        """Every parameter in index order: PARAM_REQUEST_LIST, then missing indices one by one."""
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        self.link.flush()
        by_index: dict[int, tuple[str, float]] = {}
        count = None
        self.link.send(self.mav.param_request_list_encode(self.target_system, self.target_component))
        deadline = time.monotonic() + timeout_s
        while count is None or len(by_index) < count:
            if time.monotonic() > deadline:
                raise NoVehicle(f"parameter download incomplete: {len(by_index)} of {count or '?'} in {timeout_s:g} s")
            msg = self.wait("PARAM_VALUE", gap_s)
            if msg is None:
                # A gap: re-ask what is missing (MAVSDK does the same after ~2 s).
                if count is None:
                    self.link.send(self.mav.param_request_list_encode(self.target_system, self.target_component))
                else:
                    for i in [i for i in range(count) if i not in by_index][:32]:
                        self.link.send(self.mav.param_request_read_encode(self.target_system,
                                                                          self.target_component, b"", i))
                continue
            count = msg.param_count
            if 0 <= msg.param_index < count:
                by_index[msg.param_index] = (msg.param_id, msg.param_value)
        return {name: value for _, (name, value) in sorted(by_index.items())}

    def param_get(self, name: str, timeout_s: float = 2.0, retries: int = 3) -> float:
        self.link.flush()
        for _ in range(retries):
            self.link.send(self.mav.param_request_read_encode(self.target_system, self.target_component,
                                                              name.encode(), -1))
            msg = self.wait("PARAM_VALUE", timeout_s / retries, lambda m: m.param_id == name)
            if msg is not None:
                return msg.param_value
        raise Refused(f"no parameter {name}" + (f" ({self.last_text()})" if self.statustexts else ""))

    def param_set(self, name: str, value: float, timeout_s: float = 2.0, retries: int = 3) -> float:
        """PARAM_SET as REAL32; returns the stored value. A refusal (unchanged echo) is Refused."""
        self.link.flush()
        n = len(self.statustexts)
        wanted = _real32(value)
        for _ in range(retries):
            self.link.send(self.mav.param_set_encode(self.target_system, self.target_component, name.encode(),
                                                     float(value), mavlink.MAV_PARAM_TYPE_REAL32))
            msg = self.wait("PARAM_VALUE", timeout_s / retries, lambda m: m.param_id == name)
            if msg is None:
                continue
            if _real32(msg.param_value) != wanted:
                self.recv(0.1)
                raise Refused(f"{name} = {value:g} refused; still {msg.param_value:g}"
                              + (f" ({self._texts_since(n)})" if self._texts_since(n) else ""))
            return msg.param_value
        raise Refused(f"no answer to setting {name}" + (f" ({self._texts_since(n)})" if self._texts_since(n) else ""))

    # -- missions ---------------------------------------------------------------
    def mission_upload(self, items, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION,
                       timeout_s: float = 1.5, retries: int = 5) -> None:
        """Upload ``items`` (MISSION_ITEM-like, float degrees) as MISSION_ITEM_INT; Refused on a NACK."""
        self.link.flush()
        items = list(items)
        n_texts = len(self.statustexts)
        count_msg = self.mav.mission_count_encode(self.target_system, self.target_component, len(items), mission_type)
        self.link.send(count_msg)
        last_sent = count_msg
        misses = 0
        last_seq = None
        while True:
            msg = self.wait(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), timeout_s,
                            lambda m: getattr(m, "mission_type", 0) == mission_type)
            if msg is None:
                misses += 1
                if misses > retries:
                    raise NoVehicle("mission upload: the vehicle stopped asking for items")
                self.link.send(last_sent)
                continue
            misses = 0
            if msg.get_type() == "MISSION_ACK":
                if msg.type != mavlink.MAV_MISSION_ACCEPTED:
                    self.recv(0.1)
                    why = self._texts_since(n_texts)
                    where = "" if last_seq is None else f" at item {last_seq} ({describe_item(items[last_seq])})"
                    raise Refused(f"mission refused: {enum_name('MAV_MISSION_RESULT', msg.type)}{where}"
                                  + (f"; the vehicle says: {why}" if why else ""))
                return
            if not 0 <= msg.seq < len(items):
                continue
            it = items[msg.seq]
            last_seq = msg.seq
            legacy = msg.get_type() == "MISSION_REQUEST"
            last_sent = self._item_message(it, msg.seq, mission_type, legacy)
            self.link.send(last_sent)

    def _item_message(self, it, seq: int, mission_type: int, legacy: bool):
        frame = int(it.frame)
        # MISSION_ITEM_INT cannot carry a non-finite coordinate: the float form lets the vehicle judge it.
        if legacy or not (math.isfinite(it.x) and math.isfinite(it.y)):
            return self.mav.mission_item_encode(self.target_system, self.target_component, seq, frame,
                                                int(it.command), int(it.current), int(it.autocontinue),
                                                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z,
                                                mission_type)
        if frame in GLOBAL_FRAMES:
            x, y = _e7(it.x), _e7(it.y)
        else:
            x, y = _whole(it.x), _whole(it.y)
        return self.mav.mission_item_int_encode(self.target_system, self.target_component, seq, frame,
                                                int(it.command), int(it.current), int(it.autocontinue),
                                                it.param1, it.param2, it.param3, it.param4, x, y, it.z,
                                                mission_type)

    def mission_download(self, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION,
                         timeout_s: float = 1.5, retries: int = 5) -> list:
        """The vehicle's mission as MISSION_ITEM messages with float degrees (mavwp's form)."""
        count = self._request_count(mission_type, timeout_s, retries, "mission download")
        items = []
        misses = 0
        while len(items) < count:
            seq = len(items)
            self.link.send(self.mav.mission_request_int_encode(self.target_system, self.target_component, seq,
                                                               mission_type))
            msg = self.wait(("MISSION_ITEM_INT", "MISSION_ACK"), timeout_s,
                            lambda m, seq=seq: m.get_type() == "MISSION_ACK" or m.seq == seq)
            if msg is None:
                misses += 1
                if misses > retries:
                    raise NoVehicle(f"mission download: no item {seq}")
                continue
            if msg.get_type() == "MISSION_ACK":
                raise Refused(f"mission download: {enum_name('MAV_MISSION_RESULT', msg.type)} at item {seq}")
            misses = 0
            items.append(item_from_int(msg))
        self.link.send(self.mav.mission_ack_encode(self.target_system, self.target_component,
                                                   mavlink.MAV_MISSION_ACCEPTED, mission_type))
        return items

    def _request_count(self, mission_type: int, timeout_s: float, retries: int, what: str) -> int:
        """MISSION_REQUEST_LIST, resent until a MISSION_COUNT: the count (the transfer is then open)."""
        self.link.flush()
        req_list = self.mav.mission_request_list_encode(self.target_system, self.target_component, mission_type)
        for _ in range(retries + 1):
            self.link.send(req_list)
            msg = self.wait("MISSION_COUNT", timeout_s, lambda m: getattr(m, "mission_type", 0) == mission_type)
            if msg is not None:
                return msg.count
        raise NoVehicle(f"{what}: no MISSION_COUNT")

    def mission_count(self, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION, timeout_s: float = 1.0,
                      retries: int = 5) -> int:
        """How many items the vehicle holds: MISSION_REQUEST_LIST -> MISSION_COUNT, then the download
        is cancelled (MISSION_ACK OPERATION_CANCELLED), as QGC does when it only wants the count."""
        count = self._request_count(mission_type, timeout_s, retries, "mission count")
        self.link.send(self.mav.mission_ack_encode(self.target_system, self.target_component,
                                                   mavlink.MAV_MISSION_OPERATION_CANCELLED, mission_type))
        return count

    def mission_clear(self, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION, timeout_s: float = 3.0) -> None:
        self.link.flush()
        for _ in range(3):
            self.link.send(self.mav.mission_clear_all_encode(self.target_system, self.target_component, mission_type))
            ack = self.wait("MISSION_ACK", timeout_s / 3, lambda m: getattr(m, "mission_type", 0) == mission_type)
            if ack is not None:
                if ack.type != mavlink.MAV_MISSION_ACCEPTED:
                    raise Refused(f"mission clear refused: {enum_name('MAV_MISSION_RESULT', ack.type)}")
                return
        raise NoVehicle("mission clear: no MISSION_ACK")


def describe_item(it) -> str:
    """One mission item in words, as a refusal names it."""
    command = enum_name("MAV_CMD", int(it.command)).removeprefix("MAV_CMD_")
    frame = enum_name("MAV_FRAME", int(it.frame)).removeprefix("MAV_FRAME_")
    return (f"{command} frame {frame}, params {it.param1:g} {it.param2:g} {it.param3:g} {it.param4:g}, "
            f"x {it.x:g} y {it.y:g} z {it.z:g}")


def _e7(deg: float) -> int:
    return int(round(deg * 1e7)) if math.isfinite(deg) else 0


def _whole(v: float) -> int:
    return int(round(v)) if math.isfinite(v) else 0


def _real32(v: float) -> float:
    return struct.unpack("<f", struct.pack("<f", float(v)))[0]


def item_from_int(msg):
    """MISSION_ITEM_INT -> MISSION_ITEM with float degrees (what mavwp saves into the degree columns)."""
    frame = int(msg.frame)
    x, y = (msg.x * 1e-7, msg.y * 1e-7) if frame in GLOBAL_FRAMES else (float(msg.x), float(msg.y))
    # param1-4 and z are REAL32 on the wire: keep the shortest decimal that is that REAL32 (0.7, not 0.699999988).
    p1, p2, p3, p4, z = (from_real32(v) for v in (msg.param1, msg.param2, msg.param3, msg.param4, msg.z))
    return mavlink.MAVLink_mission_item_message(msg.target_system, msg.target_component, msg.seq, frame,
                                                msg.command, msg.current, msg.autocontinue, p1, p2, p3, p4,
                                                x, y, z, getattr(msg, "mission_type", 0))


# ----------------------------------------------------------------------------- files
def load_mission_file(path: str | os.PathLike) -> list:
    """A mission file as MISSION_ITEM messages, float degrees: a QGroundControl ``.plan``
    (tools/qgcplan.py), else QGC WPL 110 through mavwp, seq as in the file."""
    if Path(path).suffix.lower() == ".plan":
        return load_plan(path)
    loader = mavwp.MAVWPLoader()
    try:
        loader.load(str(path))
    except (mavwp.MAVWPError, ValueError, IndexError) as exc:
        raise ValueError(f"{path}: {getattr(exc, 'message', exc)}") from None
    return [loader.wp(i) for i in range(loader.count())]


def save_mission_file(path: str | os.PathLike, items) -> None:
    """A ``.plan`` path gets QGroundControl's plan (tools/qgcplan.py); any other QGC WPL 110 in mavwp's
    column layout, renumbered from 0 as mavwp does, with every digit (mavwp.save's %f keeps 6
    decimals: 0.1 m); the text is the one WPL writer's (autopilot/mission/store.py)."""
    if Path(path).suffix.lower() == ".plan":
        save_plan(path, items)
        return
    loader = mavwp.MAVWPLoader()
    for it in items:
        loader.add(it)
    Path(path).write_text(format_wpl(loader.wpoints), encoding="utf-8")


def mission_item(seq: int, command: int, lat_deg: float = 0.0, lon_deg: float = 0.0, z_m: float = 0.0,
                 params=(0.0, 0.0, 0.0, 0.0), frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                 current: int = 0, autocontinue: int = 1):
    """A MISSION_ITEM (float degrees), for building missions in code."""
    return mavlink.MAVLink_mission_item_message(0, 0, seq, frame, command, current, autocontinue, *params,
                                                lat_deg, lon_deg, z_m, 0)


def waypoints(n: int, depth_m: float = 5.0, lat_deg: float = 63.44, lon_deg: float = 10.40) -> list:
    """A test mission: ``n`` NAV_WAYPOINTs 10 m apart northwards at ``depth_m`` (2 m acceptance radius)."""
    return [mission_item(seq, mavlink.MAV_CMD_NAV_WAYPOINT, lat_deg + seq * 9e-5, lon_deg, -depth_m,
                         params=(0.0, 2.0, 0.0, math.nan), current=int(seq == 0)) for seq in range(n)]
