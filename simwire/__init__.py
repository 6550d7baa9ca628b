"""The sim link's wire: a MAVLink 2 codec for the few messages sitl and the
autopilot exchange every frame, generated at import time from pymavlink's own
dialect classes (field order, struct format, array lengths, CRC extra).

pymavlink's generic path costs 15-30 us a message (a message object, a
header object, a byte-at-a-time CRC in Python, a byte-at-a-time parser); a
frame carries several each way. Here a message is one ``struct.pack`` and a
CRC computed in C: MAVLink's CRC-16/MCRF4XX is the bit-reflected form of
CRC-16/CCITT, so it is ``binascii.crc_hqx`` of the bit-reversed bytes,
bit-reversed back.

Both programs import this package; it imports neither. What it cannot do
exactly as pymavlink does (signed or MAVLink 1 packets, a message it was not
built for, a truncated or corrupt datagram) it hands back to pymavlink, so
the bytes on the wire and the messages decoded are pymavlink's in every
case (tests/simwire/ checks both byte for byte on randomised messages).
"""

from __future__ import annotations

import binascii
import struct

# What the sim link carries each frame: sitl's sensor messages and the autopilot's reply.
SIM_LINK_MESSAGES = ("HIL_SENSOR", "ODOMETRY", "DISTANCE_SENSOR", "HIL_GPS", "LANDING_TARGET", "HIL_ACTUATOR_CONTROLS")
MAGIC_V2 = 0xFD
_MAGIC_V2_BYTE = bytes([MAGIC_V2])
HEADER_LEN_V2 = 10
_HEADER_AFTER_MAGIC = struct.Struct("<BBBBBBHB")
_CRC = struct.Struct("<H")
_BIT_REVERSED = bytes(int(f"{b:08b}"[::-1], 2) for b in range(256))


def _reverse16(v: int) -> int:
    return (_BIT_REVERSED[v & 0xFF] << 8) | _BIT_REVERSED[v >> 8]


def crc_x25(data: bytes, crc: int = 0xFFFF) -> int:
    """MAVLink's checksum (CRC-16/MCRF4XX) of ``data``, continuing from ``crc``."""
    return _reverse16(binascii.crc_hqx(data.translate(_BIT_REVERSED), _reverse16(crc)))


class MessageSpec:
    """One message's wire layout, read off its pymavlink class."""

    def __init__(self, cls):
        self.cls = cls
        self.id = cls.id
        self.crc_extra_byte = bytes([cls.crc_extra])
        self.struct = cls.unpacker                   # struct.Struct of the wire order, arrays expanded
        self.size = cls.unpacker.size
        self.fieldnames = list(cls.fieldnames)       # the constructor's order
        wire = list(cls.ordered_fieldnames)
        # per constructor argument: where its value starts in the unpacked tuple and how many items
        starts = [sum(cls.lengths[:w]) for w in range(len(wire))]
        self._slots = []
        for i in range(len(self.fieldnames)):
            w = cls.orders[i]
            count = cls.lengths[w]
            self._slots.append((starts[w], count if count > 1 else 0))
        # per wire position: the constructor position, and the item count of a numeric array (else 0)
        self._wire = [(self.fieldnames.index(name), cls.lengths[w] if cls.lengths[w] > 1 else 0)
                      for w, name in enumerate(wire)]
        self.has_arrays = any(n for _, n in self._slots)
        self.has_strings = any(t == "char" for t in cls.fieldtypes)

    def wire_values(self, args) -> list:
        """The constructor's arguments in wire order, arrays expanded (what ``struct`` packs)."""
        if not self.has_arrays:
            return [args[i] for i, _ in self._wire]
        out = []
        for i, count in self._wire:
            if count:
                out.extend(args[i][:count])
            else:
                out.append(args[i])
        return out

    def constructor_args(self, values: tuple) -> list:
        """The unpacked wire tuple back in the constructor's order (arrays as lists, strings trimmed)."""
        if self.has_arrays:
            args = [list(values[s:s + n]) if n else values[s] for s, n in self._slots]
        else:
            args = [values[s] for s, _ in self._slots]
        if self.has_strings:
            args = [a.rstrip(b"\x00") if isinstance(a, bytes) else a for a in args]
        return args


class Codec:
    """Encode and decode the messages named, for one pymavlink ``MAVLink`` object.

    The ``MAVLink`` object stays the owner of the sequence number, the system and
    component ids and the signing state; the fallback is its own encoder and parser.
    ``reference=True`` always takes pymavlink's path: the reference the fast one is tested against.
    """

    def __init__(self, mav, dialect, names=SIM_LINK_MESSAGES, reference: bool = False):
        self.mav = mav
        self.reference = reference
        self.dialect = dialect
        self.specs = {}
        for name in names:
            cls = dialect.mavlink_map[getattr(dialect, f"MAVLINK_MSG_ID_{name}")]
            self.specs[name] = MessageSpec(cls)
        self._by_id = {s.id: s for s in self.specs.values()}
        self._header_cls = dialect.MAVLink_header
        self.fallbacks = 0          # datagrams handed to pymavlink's parser

    # ---------------------------------------------------------------- encode
    def encode(self, name: str, *args) -> bytes:
        """One packed MAVLink 2 message, the bytes ``<name>_encode(*args).pack(mav)`` gives."""
        mav = self.mav
        spec = self.specs.get(name)
        if spec is None or self.reference or mav.signing.sign_outgoing:
            return getattr(mav, name.lower() + "_encode")(*args).pack(mav)
        if len(args) < len(spec.fieldnames):                     # defaulted extension fields
            cls_defaults = spec.cls.__init__.__defaults__ or ()
            missing = len(spec.fieldnames) - len(args)
            args = args + tuple(cls_defaults[len(cls_defaults) - missing:])
        payload = spec.struct.pack(*spec.wire_values(args)).rstrip(b"\x00") or b"\x00"   # MAVLink 2 trims zeros
        msgid = spec.id
        body = _HEADER_AFTER_MAGIC.pack(len(payload), 0, 0, mav.seq, mav.srcSystem, mav.srcComponent,
                                        msgid & 0xFFFF, msgid >> 16) + payload
        return _MAGIC_V2_BYTE + body + _CRC.pack(crc_x25(body + spec.crc_extra_byte))

    # ---------------------------------------------------------------- decode
    def decode(self, data: bytes) -> list | None:
        """The messages of one datagram, as pymavlink's message objects; None when some packet in
        it is not plain MAVLink 2 of a known message with a good CRC (pymavlink's parser decides)."""
        out = []
        i, end = 0, len(data)
        by_id, header_cls = self._by_id, self._header_cls
        while i < end:
            if end - i < HEADER_LEN_V2 + 2 or data[i] != MAGIC_V2:
                return None
            mlen, incompat, compat, seq, sysid, compid, id_low, id_high = _HEADER_AFTER_MAGIC.unpack_from(data, i + 1)
            msgid = id_low | (id_high << 16)
            spec = by_id.get(msgid)
            stop = i + HEADER_LEN_V2 + mlen
            if incompat or spec is None or stop + 2 > end:
                return None
            crc = _CRC.unpack_from(data, stop)[0]
            if crc_x25(data[i + 1:stop] + spec.crc_extra_byte) != crc:
                return None
            payload = data[i + HEADER_LEN_V2:stop]
            if mlen < spec.size:
                payload += bytes(spec.size - mlen)
            elif mlen > spec.size:
                payload = payload[:spec.size]
            m = spec.cls(*spec.constructor_args(spec.struct.unpack(payload)))
            m._msgbuf = bytearray(data[i:stop + 2])
            m._payload = m._msgbuf[6:-2]
            m._crc = crc
            m._header = header_cls(msgid, incompat, compat, mlen, seq, sysid, compid)
            out.append(m)
            i = stop + 2
        mav = self.mav
        mav.total_packets_received += len(out)
        mav.total_bytes_received += end
        return out

    def parse(self, data: bytes) -> list:
        """The messages of one datagram: the fast path, else pymavlink's parser started afresh."""
        msgs = None if self.reference else self.decode(data)
        if msgs is not None:
            return msgs
        self.fallbacks += 1
        mav = self.mav
        mav.buf, mav.buf_index = bytearray(), 0
        mav.expected_length, mav.have_prefix_error = self.dialect.HEADER_LEN_V1 + 2, False
        return mav.parse_buffer(data) or []
