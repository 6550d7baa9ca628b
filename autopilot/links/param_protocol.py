"""MAVLink parameter microservice (https://mavlink.io/en/services/parameter.html).

Pure logic: ``handle(msg, now_s)`` takes decoded pymavlink messages,
``tick(now_s)`` paces the list download, replies go out through ``send``.

Wire choices (docs/REFERENCES.md):
- every value is MAV_PARAM_TYPE_REAL32 on the wire, as ArduPilot does. Integer
  parameters are exact below 2**24, MAVProxy's C-cast sets and MAVSDK's
  "same type as PARAM_VALUE" sets both land right;
- param_count and param_index are always right, because MAVSDK re-asks
  missing indices by PARAM_REQUEST_READ(index) after about 2 s;
- a refused PARAM_SET is answered with the unchanged value (the GCS sees its
  set did not take) and a STATUSTEXT saying why.
- MAVProxy tries MAVFTP (``@PARAM/param.pck``) before PARAM_REQUEST_LIST:
  ``ftp_nak_reply`` answers any FTP request with NAK FileNotFound so it falls
  back at once instead of after ~4.5 s.
"""

from __future__ import annotations

import math
import struct
from collections import deque
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

from autopilot.params import ParamError, ParamRegistry, ParamStore, from_real32

Send = Callable[[object], None]
StatusText = Callable[[int, str], None]

_INT_TYPES = {
    mavlink.MAV_PARAM_TYPE_UINT8: "<B", mavlink.MAV_PARAM_TYPE_INT8: "<b",
    mavlink.MAV_PARAM_TYPE_UINT16: "<H", mavlink.MAV_PARAM_TYPE_INT16: "<h",
    mavlink.MAV_PARAM_TYPE_UINT32: "<I", mavlink.MAV_PARAM_TYPE_INT32: "<i",
}


def decode_set_value(value: float, param_type: int, int_encoding: str = "c_cast") -> float:
    """The number a PARAM_SET means. Raises ParamError for 64-bit or unknown types.

    REAL32 is the value itself. For integer types the spec allows two
    encodings: C cast (the float holds the number; ArduPilot, MAVProxy) and
    bytewise (the integer's bytes sit in the float's four bytes; PX4,
    MAVSDK with a GENERIC autopilot). ``int_encoding`` must match the
    MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_* bit the vehicle advertises.
    """
    if param_type == mavlink.MAV_PARAM_TYPE_REAL32 or param_type == 0:
        return from_real32(value)          # 0: some clients leave the type unset
    if param_type in _INT_TYPES:
        if int_encoding == "bytewise":
            raw = struct.pack("<f", value)
            fmt = _INT_TYPES[param_type]
            return float(struct.unpack(fmt, raw[:struct.calcsize(fmt)])[0])
        return float(value)
    raise ParamError(f"param type {param_type} not supported (use REAL32)")


class ParamProtocol:
    """Serves a ParamRegistry over MAVLink.

    Handles PARAM_REQUEST_LIST, PARAM_REQUEST_READ, PARAM_SET (``handle``
    returns True for those, False for anything else). Emits PARAM_VALUE on
    every accepted change, whoever made it (a PARAM_SET, a .param import, the
    mode manager), because it listens to the registry.

    The list download is paced by a token bucket: ``burst`` messages at once,
    then ``rate_hz`` per second, released by ``tick``; 300 parameters at the
    defaults take about 0.12 s, and a burst of 64 small datagrams is far below
    a UDP receive buffer.
    """

    def __init__(self, registry: ParamRegistry, send: Send, statustext: StatusText,
                 *, system_id: int = 1, component_id: int = 1,
                 rate_hz: float = 2000.0, burst: int = 64, int_encoding: str = "c_cast"):
        self.registry = registry
        self.send = send
        self.statustext = statustext
        self.system_id = system_id
        self.component_id = component_id
        self.rate_hz = rate_hz
        self.burst = burst
        self.int_encoding = int_encoding
        self._queue: deque[int] = deque()
        self._queued: set[int] = set()
        self._tokens = float(burst)
        self._last_tick_s: float | None = None
        self._quiet = False        # set while a PARAM_SET echoes by itself
        self.stats = {"list_requests": 0, "sent": 0, "refused_sets": 0, "lists_coalesced": 0}
        registry.on_change(self._on_change)

    # ------------------------------------------------------------------ API
    def handle(self, msg, now_s: float) -> bool:
        """Process one decoded message; True if it was a parameter message for us."""
        kind = msg.get_type()
        if kind not in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            return False
        if not self._for_us(msg):
            return False
        if kind == "PARAM_REQUEST_LIST":
            self.stats["list_requests"] += 1
            self._start_list(now_s)
        elif kind == "PARAM_REQUEST_READ":
            self._read(msg)
        else:
            self._set(msg)
        return True

    def tick(self, now_s: float) -> None:
        """Release queued list messages as the pacing allows."""
        if self._last_tick_s is not None:
            self._tokens = min(float(self.burst),
                               self._tokens + max(0.0, now_s - self._last_tick_s) * self.rate_hz)
        self._last_tick_s = now_s
        while self._queue and self._tokens >= 1.0:
            index = self._queue.popleft()
            self._queued.discard(index)
            self._send_value(self.registry.name_at(index))
            self._tokens -= 1.0

    @property
    def list_pending(self) -> int:
        """PARAM_VALUEs of a list download not yet sent."""
        return len(self._queue)

    def param_value(self, name: str):
        """The PARAM_VALUE message for ``name`` (REAL32, with index and count)."""
        return mavlink.MAVLink_param_value_message(
            name.encode("ascii"), float(self.registry[name]), mavlink.MAV_PARAM_TYPE_REAL32,
            len(self.registry), self.registry.index(name))

    # ------------------------------------------------------------ internals
    def _for_us(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.system_id) and tc in (0, self.component_id)

    def _start_list(self, now_s: float) -> None:
        # A request while a list is being sent is coalesced into it: the one download answers both
        # (a client that missed values re-asks them by index), so requests cannot multiply replies.
        if self._queue:
            self.stats["lists_coalesced"] += 1
            return
        for index in range(len(self.registry)):
            if index not in self._queued:
                self._queue.append(index)
                self._queued.add(index)
        self.tick(now_s)

    def _read(self, msg) -> None:
        name = msg.param_id
        if msg.param_index >= 0:          # spec: index -1 means "use the name"
            try:
                name = self.registry.name_at(msg.param_index)
            except ParamError:
                self.statustext(mavlink.MAV_SEVERITY_WARNING, f"param index {msg.param_index} unknown")
                return
        elif name not in self.registry:
            self.statustext(mavlink.MAV_SEVERITY_WARNING, f"param {name} unknown")
            return
        self._send_value(name)

    def _set(self, msg) -> None:
        name = msg.param_id
        if name not in self.registry:
            # No value to echo; the STATUSTEXT tells the user, the GCS times out.
            self.stats["refused_sets"] += 1
            self.statustext(mavlink.MAV_SEVERITY_WARNING, f"param {name} unknown")
            return
        before = self.registry[name]
        try:
            value = decode_set_value(msg.param_value, msg.param_type, self.int_encoding)
            if not math.isfinite(value):
                raise ParamError(f"{name}: {value} is not finite")
            stored = self.registry.set(name, value)
        except ParamError as exc:
            self.stats["refused_sets"] += 1
            self.statustext(mavlink.MAV_SEVERITY_WARNING, f"set refused: {exc}"[:50])
            self._send_value(name)                     # the unchanged value
            return
        if stored == before:
            self._send_value(name)                     # no change event, but the GCS waits for an echo
        elif self.registry.definition(name).reboot_required:
            self.statustext(mavlink.MAV_SEVERITY_NOTICE, f"{name}: reboot to apply")

    def _on_change(self, name: str, _value: float) -> None:
        self._send_value(name)

    def _send_value(self, name: str) -> None:
        self.stats["sent"] += 1
        self.send(self.param_value(name))


def preflight_storage(param1: float, registry: ParamRegistry, store: ParamStore | None) -> int:
    """MAV_CMD_PREFLIGHT_STORAGE's parameter part; returns a MAV_RESULT.

    param1: 0 read the user file again (discarding unsaved changes),
    1 write the user file now, 2 reset every parameter to its default
    (and save that). Other values: MAV_RESULT_DENIED (3 "reset to factory
    defaults including sensor calibration" has no meaning here). Mission
    storage (param2) is the mission store's business.
    """
    if param1 not in (0, 1, 2):
        return mavlink.MAV_RESULT_DENIED
    if store is None:
        return mavlink.MAV_RESULT_UNSUPPORTED
    try:
        if param1 == 0:
            # Values missing from the file go back to their defaults; a bad file changes nothing.
            store.load(registry, reset=True)
        elif param1 == 1:
            store.save(registry)
        else:
            registry.reset()
            store.save(registry)
    except (ParamError, OSError):
        return mavlink.MAV_RESULT_FAILED
    return mavlink.MAV_RESULT_ACCEPTED


# --------------------------------------------------------------------------- MAVFTP refusal

FTP_OP_ACK = 128
FTP_OP_NAK = 129
FTP_ERR_FAIL = 1
FTP_ERR_UNKNOWN_COMMAND = 7
FTP_ERR_FILE_NOT_FOUND = 10
_FTP_HEADER = struct.Struct("<HBBBBBBI")      # seq, session, opcode, size, req_opcode, burst_complete, padding, offset
# list, open RO, create, remove, mkdir, rmdir, open WO, truncate, rename, crc
_FTP_FILE_OPS = {3, 4, 6, 8, 9, 10, 11, 12, 13, 14}


def ftp_nak_reply(msg, target_network: int = 0):
    """A FILE_TRANSFER_PROTOCOL NAK answering ``msg``, or None for an ACK/NAK (never answer those).

    Payload layout (mavlink.io/en/services/ftp.html): seq_number u16,
    session u8, opcode u8, size u8, req_opcode u8, burst_complete u8,
    padding u8, offset u32, data[239]. The reply's seq_number is the
    request's + 1; a NAK carries the error code in data[0] (size 1).
    File operations get FileNotFound (MAVProxy then falls back to
    PARAM_REQUEST_LIST at once); session operations get Fail.
    """
    payload = bytes(msg.payload)
    if len(payload) < _FTP_HEADER.size:
        return None
    seq, session, opcode, _size, _req, _burst, _pad, _offset = _FTP_HEADER.unpack_from(payload)
    if opcode in (FTP_OP_ACK, FTP_OP_NAK):
        return None
    if opcode in _FTP_FILE_OPS:
        error = FTP_ERR_FILE_NOT_FOUND
    elif opcode in (0, 1, 2, 5, 7, 15):      # none, terminate, reset, read, write, burst read
        error = FTP_ERR_FAIL
    else:
        error = FTP_ERR_UNKNOWN_COMMAND
    header = _FTP_HEADER.pack((seq + 1) & 0xFFFF, session, FTP_OP_NAK, 1, opcode, 0, 0, 0)
    body = header + bytes([error])
    body += bytes(251 - len(body))
    return mavlink.MAVLink_file_transfer_protocol_message(
        target_network, msg.get_srcSystem(), msg.get_srcComponent(), list(body))
