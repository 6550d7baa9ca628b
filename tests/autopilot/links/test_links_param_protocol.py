"""ParamProtocol against decoded pymavlink messages (no sockets)."""

import struct

from pymavlink.dialects.v20 import common as mavlink

from autopilot.links.param_protocol import (
    FTP_ERR_FILE_NOT_FOUND,
    FTP_OP_NAK,
    ParamProtocol,
    decode_set_value,
    ftp_nak_reply,
    preflight_storage,
)
from autopilot.params import ParamDef, ParamRegistry, ParamStore


def make(n=150, **kw):
    defs = [ParamDef(f"TST_P{i:03d}", float(i % 7), 0.0, 100.0, "m", "p") for i in range(n)]
    defs.append(ParamDef("TST_INT", 2, 0, 10, "", "int", is_int=True))
    reg = ParamRegistry(defs)
    sent, texts = [], []
    proto = ParamProtocol(reg, sent.append, lambda sev, text: texts.append((sev, text)), **kw)
    return reg, proto, sent, texts


def wire(msg):
    """Pack and decode, as the link would (catches fields that do not encode)."""
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    return mav.decode(bytearray(msg.pack(mav)))


def test_request_list_sends_each_index_once_with_count():
    reg, proto, sent, _ = make()
    assert proto.handle(wire(mavlink.MAVLink_param_request_list_message(1, 1)), 0.0)
    t = 0.0
    while proto.list_pending:
        t += 0.01
        proto.tick(t)
    assert t < 1.0
    values = [wire(m) for m in sent]
    assert sorted(v.param_index for v in values) == list(range(len(reg)))
    assert {v.param_count for v in values} == {len(reg)}
    assert all(v.param_type == mavlink.MAV_PARAM_TYPE_REAL32 for v in values)
    assert all(reg.name_at(v.param_index) == v.param_id for v in values)


def test_list_is_paced_by_burst():
    reg, proto, sent, _ = make(burst=20, rate_hz=100.0)
    proto.handle(mavlink.MAVLink_param_request_list_message(0, 0), 5.0)
    assert len(sent) == 20                  # first burst at once, the rest waits
    proto.tick(5.125)                       # 0.125 s * 100/s = 12.5 -> 12 more
    assert len(sent) == 32


def test_read_by_index_and_by_name():
    reg, proto, sent, texts = make()
    proto.handle(wire(mavlink.MAVLink_param_request_read_message(1, 1, b"", 5)), 0.0)
    proto.handle(wire(mavlink.MAVLink_param_request_read_message(1, 1, b"TST_INT", -1)), 0.0)
    a, b = (wire(m) for m in sent)
    assert (a.param_id, a.param_index, a.param_value) == ("TST_P005", 5, 5.0)
    assert (b.param_id, b.param_index, b.param_value) == ("TST_INT", len(reg) - 1, 2.0)
    proto.handle(mavlink.MAVLink_param_request_read_message(1, 1, b"", 9999), 0.0)
    proto.handle(mavlink.MAVLink_param_request_read_message(1, 1, b"NOPE", -1), 0.0)
    assert len(sent) == 2 and len(texts) == 2


def test_set_accepted_echoes_once_and_stores_short_decimal():
    reg, proto, sent, _ = make()
    proto.handle(wire(mavlink.MAVLink_param_set_message(1, 1, b"TST_P001", 0.1,
                                                        mavlink.MAV_PARAM_TYPE_REAL32)), 0.0)
    assert reg["TST_P001"] == 0.1                       # not 0.100000001490116
    assert len(sent) == 1 and wire(sent[0]).param_id == "TST_P001"
    assert abs(wire(sent[0]).param_value - 0.1) < 1e-7


def test_set_same_value_still_echoes():
    reg, proto, sent, _ = make()
    proto.handle(mavlink.MAVLink_param_set_message(1, 1, b"TST_P003", 3.0, 9), 0.0)
    assert len(sent) == 1 and sent[0].param_value == 3.0


def test_refused_set_echoes_old_value_and_says_why():
    reg, proto, sent, texts = make()
    for value, ptype in [(500.0, 9), (float("nan"), 9), (2.5, 9), (1.0, mavlink.MAV_PARAM_TYPE_REAL64)]:
        sent.clear()
        name = b"TST_INT" if value == 2.5 else b"TST_P002"
        old = reg[name.decode()]
        proto.handle(mavlink.MAVLink_param_set_message(1, 1, name, value, ptype), 0.0)
        assert reg[name.decode()] == old
        assert len(sent) == 1 and sent[0].param_value == old
    assert len(texts) == 4 and all("refused" in t for _, t in texts)
    assert proto.stats["refused_sets"] == 4


def test_change_from_elsewhere_emits_param_value():
    reg, proto, sent, _ = make()
    reg.set("TST_P010", 42.0)
    assert len(sent) == 1 and wire(sent[0]).param_id == "TST_P010" and sent[0].param_index == 10


def test_other_targets_ignored():
    reg, proto, sent, _ = make()
    assert not proto.handle(mavlink.MAVLink_param_request_list_message(2, 1), 0.0)
    assert not proto.handle(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), 0.0)
    assert sent == []


def test_int_encodings():
    bytewise = struct.unpack("<f", struct.pack("<i", 7))[0]
    assert decode_set_value(bytewise, mavlink.MAV_PARAM_TYPE_INT32, "bytewise") == 7.0
    assert decode_set_value(7.0, mavlink.MAV_PARAM_TYPE_INT32, "c_cast") == 7.0


def test_preflight_storage(tmp_path):
    reg, proto, sent, _ = make(n=3)
    store = ParamStore(tmp_path / "u.param")
    reg.set("TST_P001", 50.0)
    assert preflight_storage(1, reg, store) == mavlink.MAV_RESULT_ACCEPTED
    reg.set("TST_P001", 60.0)
    reg.set("TST_P002", 61.0)
    assert preflight_storage(0, reg, store) == mavlink.MAV_RESULT_ACCEPTED
    assert reg["TST_P001"] == 50.0 and reg["TST_P002"] == 2.0
    assert preflight_storage(2, reg, store) == mavlink.MAV_RESULT_ACCEPTED
    assert reg["TST_P001"] == 1.0 and "TST_P001" not in store.path.read_text()
    assert preflight_storage(5, reg, store) == mavlink.MAV_RESULT_DENIED


def test_ftp_open_gets_nak_file_not_found():
    req = bytearray(251)
    struct.pack_into("<HBBBBBBI", req, 0, 41, 0, 4, 17, 0, 0, 0, 0)   # OpenFileRO
    req[12:12 + 17] = b"@PARAM/param.pck\0"
    msg = wire(mavlink.MAVLink_file_transfer_protocol_message(0, 1, 1, list(req)))
    reply = wire(ftp_nak_reply(msg))
    seq, _session, opcode, size, req_opcode = struct.unpack_from("<HBBBB", bytes(reply.payload))
    assert (seq, opcode, size, req_opcode) == (42, FTP_OP_NAK, 1, 4)
    assert reply.payload[12] == FTP_ERR_FILE_NOT_FOUND
    assert (reply.target_system, reply.target_component) == (255, 190)
    nak = mavlink.MAVLink_file_transfer_protocol_message(0, 1, 1, list(bytes(reply.payload)))
    assert ftp_nak_reply(wire(nak)) is None                        # never answer a NAK
