"""MAVLink mission microservice, vehicle side (https://mavlink.io/en/services/mission.html).

Pure logic: ``handle(msg, now_s)`` takes decoded pymavlink messages,
``tick(now_s)`` drives the upload timeouts, replies go out through ``send``.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT(seq) per item -> MISSION_ITEM_INT
-> MISSION_ACK, mission_type echoed at every step. Items are collected in a
staging list and swapped into the store only when the last one is in and
the whole list is valid, so a refused, cancelled or timed-out upload leaves
the active mission as it was. Download: MISSION_REQUEST_LIST -> COUNT ->
REQUEST_INT/REQUEST -> ITEM_INT/ITEM -> the client's ACK (served statelessly:
any request for an existing seq gets its item).

Clients measured (docs/REFERENCES.md): MAVSDK gives up on a
vehicle that requests with the legacy MISSION_REQUEST, so uploads are
always requested with REQUEST_INT, except from a client seen using the
legacy MISSION_REQUEST itself in a download. A client that answers with the
legacy MISSION_ITEM is accepted.

Fence and rally (mission_type 1, 2) are not supported: a download gets
COUNT 0, an upload MAV_MISSION_UNSUPPORTED, a clear ACCEPTED (there is
nothing to clear) - never silence, which would make a client wait out its
timeouts.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from autopilot.mission.items import PARAMS, MissionItem, result_name, validate_item, validate_mission
from autopilot.mission.store import MissionStore

MISSION = mavlink.MAV_MISSION_TYPE_MISSION
FENCE = mavlink.MAV_MISSION_TYPE_FENCE
RALLY = mavlink.MAV_MISSION_TYPE_RALLY
ALL = mavlink.MAV_MISSION_TYPE_ALL

_DEFAULTS = {d.name: d.default for d in PARAMS}


@dataclass
class _Upload:
    partner: tuple[int, int]
    count: int
    items: list[MissionItem] = field(default_factory=list)
    last_request_s: float = 0.0
    retries: int = 0
    strikes: int = 0           # out-of-order items seen

    @property
    def expected(self) -> int:
        return len(self.items)


class MissionProtocol:
    """Serves a MissionStore over MAVLink.

    ``validate(item) -> MAV_MISSION_RESULT`` checks each uploaded item
    (default: ``validate_item`` with MIS_MAX_DEPTH and MIS_MAX_SPEED from
    ``params``). ``params`` is any mapping with the MIS_* names (the
    ParamRegistry), read at the moment of use; None uses the defaults.

    Callbacks: ``on_mission_changed()`` after an upload or clear replaced the
    active mission; ``on_set_current(seq, reset)`` after MISSION_SET_CURRENT
    or DO_SET_MISSION_CURRENT (``reset``: jump counters back to their start);
    ``statustext(severity, text)`` for the reason of a refusal.
    """

    def __init__(self, store: MissionStore, send: Callable[[object], None],
                 validate: Callable[[MissionItem], int] | None = None, *,
                 params: Mapping[str, float] | None = None,
                 statustext: Callable[[int, str], None] | None = None,
                 on_mission_changed: Callable[[], None] | None = None,
                 on_set_current: Callable[[int, bool], None] | None = None,
                 allow_reply: Callable[[float, object], bool] | None = None,
                 system_id: int = 1, component_id: int = 1):
        self.store = store
        self.send = send
        self.params = params
        self.validate = validate or (lambda item: validate_item(
            item, self._param("MIS_MAX_DEPTH"), self._param("MIS_MAX_SPEED")))
        self.statustext = statustext or (lambda severity, text: None)
        self.on_mission_changed = on_mission_changed or (lambda: None)
        self.on_set_current = on_set_current or (lambda seq, reset: None)
        # Reply pacing: a request over the link's reply budget is dropped before it changes anything
        # (the client retries as it would after a lost packet), so a flood of requests cannot amplify.
        self.allow_reply = allow_reply or (lambda now_s, msg: True)
        self.system_id = system_id
        self.component_id = component_id
        self._upload: _Upload | None = None
        self._finished: tuple[tuple[int, int], int, int] | None = None   # partner, count, result
        self._legacy: set[tuple[int, int]] = set()
        self.stats = {"uploads": 0, "uploads_failed": 0, "re_requests": 0, "ignored": 0, "unanswered": 0}

    # ------------------------------------------------------------------ API
    def handle(self, msg, now_s: float) -> bool:
        """Process one decoded message; True if it was a mission message addressed to us."""
        handler = self._HANDLERS.get(msg.get_type())
        if handler is None:
            return False
        if getattr(msg, "target_system", 0) not in (0, self.system_id) or \
                getattr(msg, "target_component", 0) not in (0, self.component_id):
            return False
        if not self.allow_reply(now_s, msg):
            self.stats["unanswered"] += 1
            return True
        handler(self, msg, now_s)
        return True

    def tick(self, now_s: float) -> None:
        """Re-request the pending upload item after MIS_TIMEOUT; cancel after MIS_RETRIES."""
        up = self._upload
        if up is None or now_s - up.last_request_s < self._param("MIS_TIMEOUT"):
            return
        if up.retries >= int(self._param("MIS_RETRIES")):
            self._fail(up.partner, MISSION, mavlink.MAV_MISSION_OPERATION_CANCELLED,
                       f"mission upload timed out at item {up.expected}")
            return
        up.retries += 1
        self.stats["re_requests"] += 1
        self._request(up, now_s)

    @property
    def upload_in_progress(self) -> bool:
        return self._upload is not None

    def do_set_mission_current(self, param1: float, param2: float = 0.0) -> int:
        """MAV_CMD_DO_SET_MISSION_CURRENT; returns the MAV_RESULT for the COMMAND_ACK.

        param1: seq, or -1 to keep the current item; param2: 1 resets the
        mission (jump counters), 0 or NaN (an "empty" field) not, anything
        else is DENIED. A seq out of
        range is FAILED (as the command's spec says). MISSION_CURRENT is sent
        on success whether or not the item changed.
        """
        if math.isnan(param2):
            param2 = 0.0
        if param2 not in (0.0, 1.0) or not math.isfinite(param1) or param1 != int(param1):
            return mavlink.MAV_RESULT_DENIED
        seq = int(param1)
        if seq == -1:
            seq = self.store.current_seq
            if self.store.count == 0:
                return mavlink.MAV_RESULT_FAILED
        elif not self.store.set_current(seq):
            return mavlink.MAV_RESULT_FAILED
        self.send(self.mission_current())
        self.on_set_current(self.store.current_seq, param2 == 1.0)
        return mavlink.MAV_RESULT_ACCEPTED

    def mission_current(self, mission_state: int = 0, mission_mode: int = 0):
        """MISSION_CURRENT for the store (total excludes a home entry; 65535: no mission)."""
        total = self.store.count - (1 if self.store.has_home else 0) if self.store.count else 0xFFFF
        return mavlink.MAVLink_mission_current_message(self.store.current_seq, total,
                                                       mission_state, mission_mode)

    @staticmethod
    def item_reached(seq: int):
        """MISSION_ITEM_REACHED for an executor event."""
        return mavlink.MAVLink_mission_item_reached_message(seq)

    # ---------------------------------------------------------------- upload
    def _on_count(self, msg, now_s: float) -> None:
        partner = _partner(msg)
        if msg.mission_type != MISSION:
            self._ack(partner, msg.mission_type, mavlink.MAV_MISSION_UNSUPPORTED)
            self.statustext(mavlink.MAV_SEVERITY_WARNING, "fence/rally upload not supported")
            return
        if self._upload is not None and self._upload.partner != partner:
            self._ack(partner, MISSION, mavlink.MAV_MISSION_DENIED)
            self.statustext(mavlink.MAV_SEVERITY_WARNING, "mission upload busy with another GCS")
            return
        self._upload = None            # a new COUNT from the same client restarts its upload
        if msg.count > int(self._param("MIS_MAX_ITEMS")):
            self._fail(partner, MISSION, mavlink.MAV_MISSION_NO_SPACE,
                       f"mission of {msg.count} items: max {int(self._param('MIS_MAX_ITEMS'))}")
            return
        if msg.count == 0:
            self._commit(partner, [])
            return
        self._upload = _Upload(partner, msg.count)
        self._request(self._upload, now_s)

    def _on_item(self, msg, now_s: float) -> None:
        partner = _partner(msg)
        up = self._upload
        if up is None or up.partner != partner:
            if self._finished and self._finished[0] == partner and msg.seq == self._finished[1] - 1:
                self._ack(partner, MISSION, self._finished[2])   # our final ACK was lost: say it again
            else:
                self.stats["ignored"] += 1
            return
        if msg.mission_type != MISSION:
            self.stats["ignored"] += 1
            return
        if msg.seq < up.expected:
            self._request(up, now_s)       # a repeat of an item we have: ask for the one we need
            return
        if msg.seq > up.expected:
            up.strikes += 1
            if up.strikes > int(self._param("MIS_RETRIES")):
                self._fail(partner, MISSION, mavlink.MAV_MISSION_INVALID_SEQUENCE,
                           f"mission item {msg.seq} out of order, expected {up.expected}")
            else:
                self._request(up, now_s)
            return
        item = MissionItem.from_msg(msg)
        result = self.validate(item)
        if result != mavlink.MAV_MISSION_ACCEPTED:
            self._fail(partner, MISSION, result, f"mission item {item.seq} refused: {result_name(result)}")
            return
        up.items.append(item)
        up.retries = 0
        if up.expected < up.count:
            self._request(up, now_s)
            return
        result, bad_seq = validate_mission(up.items)
        if result != mavlink.MAV_MISSION_ACCEPTED:
            self._fail(partner, MISSION, result, f"mission item {bad_seq} refused: {result_name(result)}")
            return
        self._commit(partner, up.items)

    def _commit(self, partner, items) -> None:
        self._upload = None
        try:
            self.store.replace(items)
        except OSError as exc:
            self._fail(partner, MISSION, mavlink.MAV_MISSION_ERROR, f"mission not saved: {exc}")
            return
        self.stats["uploads"] += 1
        self._finished = (partner, len(items), mavlink.MAV_MISSION_ACCEPTED)
        self._ack(partner, MISSION, mavlink.MAV_MISSION_ACCEPTED)
        self.on_mission_changed()

    def _fail(self, partner, mission_type: int, result: int, why: str) -> None:
        if self._upload is not None and self._upload.partner == partner:
            self._finished = (partner, self._upload.count, result)
            self._upload = None
        self.stats["uploads_failed"] += 1
        self._ack(partner, mission_type, result)
        self.statustext(mavlink.MAV_SEVERITY_WARNING, why[:50])

    def _request(self, up: _Upload, now_s: float) -> None:
        up.last_request_s = now_s
        cls = (mavlink.MAVLink_mission_request_message if up.partner in self._legacy
               else mavlink.MAVLink_mission_request_int_message)
        self.send(cls(up.partner[0], up.partner[1], up.expected, MISSION))

    # -------------------------------------------------------------- download
    def _on_request_list(self, msg, now_s: float) -> None:
        partner = _partner(msg)
        if msg.mission_type == MISSION:
            count = self.store.count
        elif msg.mission_type in (FENCE, RALLY):
            count = 0
        else:
            self._ack(partner, msg.mission_type, mavlink.MAV_MISSION_UNSUPPORTED)
            return
        self.send(mavlink.MAVLink_mission_count_message(partner[0], partner[1], count, msg.mission_type))

    def _on_request(self, msg, now_s: float) -> None:
        partner = _partner(msg)
        legacy = msg.get_type() == "MISSION_REQUEST"
        if msg.mission_type != MISSION or not 0 <= msg.seq < self.store.count:
            self._ack(partner, msg.mission_type, mavlink.MAV_MISSION_INVALID_SEQUENCE)
            return
        if legacy:
            self._legacy.add(partner)
        item = self.store.items[msg.seq]
        self.send(item.to_item(*partner) if legacy else item.to_item_int(*partner))

    def _on_ack(self, msg, now_s: float) -> None:
        # The end of a download, or a client cancelling its own upload.
        up = self._upload
        if up is not None and up.partner == _partner(msg) and msg.mission_type == MISSION:
            self._upload = None
            self.stats["uploads_failed"] += 1

    # ------------------------------------------------------- clear / current
    def _on_clear(self, msg, now_s: float) -> None:
        partner = _partner(msg)
        if msg.mission_type in (MISSION, ALL):
            try:
                self.store.clear()
            except OSError as exc:
                self._ack(partner, msg.mission_type, mavlink.MAV_MISSION_ERROR)
                self.statustext(mavlink.MAV_SEVERITY_WARNING, f"mission not cleared: {exc}"[:50])
                return
            self._ack(partner, msg.mission_type, mavlink.MAV_MISSION_ACCEPTED)
            self.on_mission_changed()
        elif msg.mission_type in (FENCE, RALLY):
            self._ack(partner, msg.mission_type, mavlink.MAV_MISSION_ACCEPTED)
        else:
            self._ack(partner, msg.mission_type, mavlink.MAV_MISSION_UNSUPPORTED)

    def _on_partial(self, msg, now_s: float) -> None:
        # Partial reads/writes are optional in the spec; say so rather than leave the GCS waiting.
        self._ack(_partner(msg), msg.mission_type, mavlink.MAV_MISSION_UNSUPPORTED)

    def _on_set_current(self, msg, now_s: float) -> None:
        if self.store.set_current(msg.seq):
            self.on_set_current(self.store.current_seq, False)
        else:
            self.statustext(mavlink.MAV_SEVERITY_WARNING, f"mission item {msg.seq} does not exist")
        self.send(self.mission_current())      # the spec's answer, changed or not

    # --------------------------------------------------------------- helpers
    def _ack(self, partner, mission_type: int, result: int) -> None:
        self.send(mavlink.MAVLink_mission_ack_message(partner[0], partner[1], result, mission_type))

    def _param(self, name: str) -> float:
        return self.params[name] if self.params is not None else _DEFAULTS[name]

    _HANDLERS = {
        "MISSION_COUNT": _on_count,
        "MISSION_ITEM_INT": _on_item,
        "MISSION_ITEM": _on_item,
        "MISSION_REQUEST_LIST": _on_request_list,
        "MISSION_REQUEST_INT": _on_request,
        "MISSION_REQUEST": _on_request,
        "MISSION_ACK": _on_ack,
        "MISSION_CLEAR_ALL": _on_clear,
        "MISSION_SET_CURRENT": _on_set_current,
        "MISSION_WRITE_PARTIAL_LIST": _on_partial,
        "MISSION_REQUEST_PARTIAL_LIST": _on_partial,
    }


def _partner(msg) -> tuple[int, int]:
    return msg.get_srcSystem(), msg.get_srcComponent()
