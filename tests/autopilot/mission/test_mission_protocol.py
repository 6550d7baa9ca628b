"""MissionProtocol driven with packed-and-decoded pymavlink messages (no sockets)."""

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.mission import MissionProtocol, MissionStore
from autopilot.mission.store import format_wpl, read_wpl

GCS = (255, 190)
OTHER = (254, 1)
LAT, LON = 59.9, 10.7


class Gcs:
    """Packs messages as a client would and decodes the vehicle's replies."""

    def __init__(self, src=GCS):
        self.mav = mavlink.MAVLink(None, srcSystem=src[0], srcComponent=src[1])

    def __call__(self, msg):
        return self.mav.decode(bytearray(msg.pack(self.mav)))


def wire(msg):
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    return mav.decode(bytearray(msg.pack(mav)))


@pytest.fixture
def rig(tmp_path):
    store = MissionStore(tmp_path / "mission.waypoints")
    sent, texts, changed, currents = [], [], [], []
    proto = MissionProtocol(store, lambda m: sent.append(wire(m)),
                            statustext=lambda sev, t: texts.append(t),
                            on_mission_changed=lambda: changed.append(store.version),
                            on_set_current=lambda seq, reset: currents.append((seq, reset)))
    return store, proto, sent, texts, changed, currents


def wp(seq, depth=5.0, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=16, **kw):
    d = dict(param1=0.0, param2=2.0, param3=0.0, param4=math.nan, x=int((LAT + seq * 1e-4) * 1e7),
             y=int(LON * 1e7), z=-depth)
    d.update(kw)
    return mavlink.MAVLink_mission_item_int_message(1, 1, seq, frame, command, int(seq == 0), 1,
                                                    d["param1"], d["param2"], d["param3"], d["param4"],
                                                    d["x"], d["y"], d["z"], 0)


def upload(proto, sent, items, gcs=None, t=0.0):
    """Answer every request in turn, as MAVSDK does; returns the final ack."""
    gcs = gcs or Gcs()
    proto.handle(gcs(mavlink.MAVLink_mission_count_message(1, 1, len(items), 0)), t)
    while True:
        reply = sent[-1]
        if reply.get_type() == "MISSION_ACK":
            return reply
        assert reply.get_type() == "MISSION_REQUEST_INT" and reply.mission_type == 0
        proto.handle(gcs(items[reply.seq]), t)


def test_upload_happy_path_and_persistence(rig, tmp_path):
    store, proto, sent, texts, changed, _ = rig
    items = [wp(i) for i in range(4)]
    ack = upload(proto, sent, items)
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED and ack.mission_type == 0
    assert (ack.target_system, ack.target_component) == GCS
    assert [m.seq for m in sent if m.get_type() == "MISSION_REQUEST_INT"] == [0, 1, 2, 3]
    assert store.count == 4 and not store.has_home and store.first_seq == 0
    assert store.items[1].x == pytest.approx(LAT + 1e-4, abs=1e-9) and store.items[1].depth_m == 5.0
    assert store.items[1].frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT     # _INT frame folded
    assert changed == [1]
    again = MissionStore(tmp_path / "mission.waypoints")           # an autopilot restart
    assert again.load() == 4 and format_wpl(again.items) == format_wpl(store.items)   # NaN != NaN


def test_download_round_trip_int_and_legacy(rig):
    store, proto, sent, *_ = rig
    items = [wp(i) for i in range(3)]
    upload(proto, sent, items)
    gcs = Gcs()
    sent.clear()
    proto.handle(gcs(mavlink.MAVLink_mission_request_list_message(1, 1, 0)), 1.0)
    assert sent[-1].get_type() == "MISSION_COUNT" and sent[-1].count == 3 and sent[-1].mission_type == 0
    for i in range(3):
        proto.handle(gcs(mavlink.MAVLink_mission_request_int_message(1, 1, i, 0)), 1.0)
        got = sent[-1]
        assert got.get_type() == "MISSION_ITEM_INT"
        assert (got.seq, got.x, got.y, got.z) == (i, items[i].x, items[i].y, items[i].z)
    proto.handle(gcs(mavlink.MAVLink_mission_request_message(1, 1, 2, 0)), 1.0)
    assert sent[-1].get_type() == "MISSION_ITEM" and sent[-1].x == pytest.approx(LAT + 2e-4, abs=1e-5)
    proto.handle(gcs(mavlink.MAVLink_mission_request_int_message(1, 1, 3, 0)), 1.0)
    assert sent[-1].get_type() == "MISSION_ACK" and sent[-1].type == mavlink.MAV_MISSION_INVALID_SEQUENCE
    proto.handle(gcs(mavlink.MAVLink_mission_ack_message(1, 1, 0, 0)), 1.0)     # client's ack: no reply
    assert sent[-1].get_type() == "MISSION_ACK" and sent[-1].type == mavlink.MAV_MISSION_INVALID_SEQUENCE


def test_legacy_download_client_gets_legacy_requests(rig):
    store, proto, sent, *_ = rig
    upload(proto, sent, [wp(0)])
    gcs = Gcs()
    proto.handle(gcs(mavlink.MAVLink_mission_request_message(1, 1, 0, 0)), 0.0)
    proto.handle(gcs(mavlink.MAVLink_mission_count_message(1, 1, 1, 0)), 0.0)
    assert sent[-1].get_type() == "MISSION_REQUEST"


def test_legacy_item_answered_and_still_request_int(rig):
    store, proto, sent, *_ = rig
    gcs = Gcs()
    proto.handle(gcs(mavlink.MAVLink_mission_count_message(1, 1, 2, 0)), 0.0)
    for seq in (0, 1):
        assert sent[-1].get_type() == "MISSION_REQUEST_INT"
        proto.handle(gcs(mavlink.MAVLink_mission_item_message(
            1, 1, seq, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, 16, 0, 1, 0, 2, 0, 0,
            LAT, LON, -3.0, 0)), 0.0)
    assert sent[-1].type == mavlink.MAV_MISSION_ACCEPTED
    assert store.items[1].x == pytest.approx(LAT, abs=1e-5) and store.items[1].depth_m == 3.0


@pytest.mark.parametrize("bad,result", [
    (dict(z=2.0), mavlink.MAV_MISSION_INVALID_PARAM7),                      # above the surface
    (dict(z=-150.0), mavlink.MAV_MISSION_INVALID_PARAM7),                   # deeper than MIS_MAX_DEPTH
    (dict(command=31000), mavlink.MAV_MISSION_UNSUPPORTED),
    (dict(frame=mavlink.MAV_FRAME_LOCAL_NED), mavlink.MAV_MISSION_UNSUPPORTED_FRAME),
    (dict(param1=math.inf), mavlink.MAV_MISSION_INVALID_PARAM1),
    (dict(param2=math.nan), mavlink.MAV_MISSION_INVALID_PARAM2),
    (dict(x=int(91 * 1e7)), mavlink.MAV_MISSION_INVALID_PARAM5_X),
    (dict(y=int(-181 * 1e7)), mavlink.MAV_MISSION_INVALID_PARAM6_Y),
    (dict(z=math.nan), mavlink.MAV_MISSION_INVALID_PARAM7),
])
def test_bad_item_acked_with_result_and_active_mission_kept(rig, bad, result):
    store, proto, sent, texts, changed, _ = rig
    upload(proto, sent, [wp(0), wp(1)])
    before = store.items
    items = [wp(0), wp(1), wp(2, **bad)]
    ack = upload(proto, sent, items)
    assert ack.type == result and ack.mission_type == 0
    assert store.items == before and changed == [1]
    assert texts and "refused" in texts[-1]


def test_do_jump_to_missing_item_refused_at_the_end(rig):
    store, proto, sent, *_ = rig
    jump = mavlink.MAVLink_mission_item_int_message(1, 1, 1, mavlink.MAV_FRAME_MISSION, 177, 0, 1,
                                                    7, 1, 0, 0, 0, 0, 0, 0)
    ack = upload(proto, sent, [wp(0), jump])
    assert ack.type == mavlink.MAV_MISSION_INVALID_PARAM1 and store.count == 0


def test_no_space(rig):
    store, proto, sent, *_ = rig
    proto.handle(Gcs()(mavlink.MAVLink_mission_count_message(1, 1, 701, 0)), 0.0)
    assert sent[-1].type == mavlink.MAV_MISSION_NO_SPACE and not proto.upload_in_progress


def test_count_zero_clears(rig):
    store, proto, sent, *_ = rig
    upload(proto, sent, [wp(0)])
    ack = upload(proto, sent, [])
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED and store.count == 0


def test_timeout_re_requests_then_cancels_keeping_mission(rig):
    store, proto, sent, texts, *_ = rig
    upload(proto, sent, [wp(0)])
    gcs = Gcs()
    sent.clear()
    proto.handle(gcs(mavlink.MAVLink_mission_count_message(1, 1, 3, 0)), 10.0)
    proto.handle(gcs(wp(0)), 10.1)
    proto.tick(11.0)                                   # 0.9 s: not yet
    assert [m.seq for m in sent] == [0, 1]
    t = 10.1
    for _ in range(5):                                 # MIS_RETRIES re-requests of item 1
        t += 1.5
        proto.tick(t)
    assert [m.seq for m in sent] == [0, 1, 1, 1, 1, 1, 1]
    proto.tick(t + 1.5)
    assert sent[-1].get_type() == "MISSION_ACK"
    assert sent[-1].type == mavlink.MAV_MISSION_OPERATION_CANCELLED and sent[-1].mission_type == 0
    assert not proto.upload_in_progress and store.count == 1
    assert "timed out" in texts[-1]


def test_duplicate_ignored_and_next_re_requested(rig):
    store, proto, sent, *_ = rig
    gcs = Gcs()
    proto.handle(gcs(mavlink.MAVLink_mission_count_message(1, 1, 3, 0)), 0.0)
    proto.handle(gcs(wp(0)), 0.0)
    proto.handle(gcs(wp(1)), 0.0)
    proto.handle(gcs(wp(1)), 0.0)                      # duplicate of the previous item
    assert sent[-1].get_type() == "MISSION_REQUEST_INT" and sent[-1].seq == 2
    proto.handle(gcs(wp(2)), 0.0)
    assert sent[-1].type == mavlink.MAV_MISSION_ACCEPTED and store.count == 3


def test_out_of_order_re_requests_then_invalid_sequence(rig):
    store, proto, sent, *_ = rig
    gcs = Gcs()
    proto.handle(gcs(mavlink.MAVLink_mission_count_message(1, 1, 3, 0)), 0.0)
    proto.handle(gcs(wp(0)), 0.0)
    proto.handle(gcs(wp(2)), 0.0)                      # skipped 1
    assert sent[-1].get_type() == "MISSION_REQUEST_INT" and sent[-1].seq == 1
    for _ in range(5):
        proto.handle(gcs(wp(2)), 0.0)
    assert sent[-1].get_type() == "MISSION_ACK" and sent[-1].type == mavlink.MAV_MISSION_INVALID_SEQUENCE
    assert store.count == 0


def test_lost_final_ack_is_repeated(rig):
    store, proto, sent, *_ = rig
    items = [wp(0), wp(1)]
    upload(proto, sent, items)
    sent.clear()
    proto.handle(Gcs()(items[1]), 1.0)                  # the client resends: it missed our ACK
    assert sent[-1].get_type() == "MISSION_ACK" and sent[-1].type == mavlink.MAV_MISSION_ACCEPTED


def test_second_gcs_denied_during_upload(rig):
    store, proto, sent, *_ = rig
    proto.handle(Gcs()(mavlink.MAVLink_mission_count_message(1, 1, 2, 0)), 0.0)
    proto.handle(Gcs(OTHER)(mavlink.MAVLink_mission_count_message(1, 1, 2, 0)), 0.0)
    assert sent[-1].type == mavlink.MAV_MISSION_DENIED and (sent[-1].target_system, sent[-1].target_component) == OTHER
    assert proto.upload_in_progress


def test_client_cancel_by_ack(rig):
    store, proto, sent, *_ = rig
    gcs = Gcs()
    proto.handle(gcs(mavlink.MAVLink_mission_count_message(1, 1, 2, 0)), 0.0)
    proto.handle(gcs(mavlink.MAVLink_mission_ack_message(1, 1, mavlink.MAV_MISSION_OPERATION_CANCELLED, 0)), 0.0)
    assert not proto.upload_in_progress


def test_clear_all(rig):
    store, proto, sent, texts, changed, _ = rig
    upload(proto, sent, [wp(0)])
    proto.handle(Gcs()(mavlink.MAVLink_mission_clear_all_message(1, 1, 0)), 0.0)
    assert sent[-1].type == mavlink.MAV_MISSION_ACCEPTED and store.count == 0 and changed == [1, 2]
    assert read_wpl(store.path) == []


@pytest.mark.parametrize("mtype", [mavlink.MAV_MISSION_TYPE_FENCE, mavlink.MAV_MISSION_TYPE_RALLY])
def test_fence_and_rally_answers(rig, mtype):
    store, proto, sent, *_ = rig
    gcs = Gcs()
    proto.handle(gcs(mavlink.MAVLink_mission_request_list_message(1, 1, mtype)), 0.0)
    assert sent[-1].get_type() == "MISSION_COUNT" and sent[-1].count == 0 and sent[-1].mission_type == mtype
    proto.handle(gcs(mavlink.MAVLink_mission_count_message(1, 1, 4, mtype)), 0.0)
    assert sent[-1].get_type() == "MISSION_ACK" and sent[-1].type == mavlink.MAV_MISSION_UNSUPPORTED
    assert sent[-1].mission_type == mtype and not proto.upload_in_progress
    proto.handle(gcs(mavlink.MAVLink_mission_clear_all_message(1, 1, mtype)), 0.0)
    assert sent[-1].type == mavlink.MAV_MISSION_ACCEPTED and sent[-1].mission_type == mtype


def test_set_current_and_do_set_mission_current(rig):
    store, proto, sent, texts, changed, currents = rig
    upload(proto, sent, [wp(i) for i in range(3)])
    proto.handle(Gcs()(mavlink.MAVLink_mission_set_current_message(1, 1, 2)), 0.0)
    assert store.current_seq == 2 and sent[-1].get_type() == "MISSION_CURRENT" and sent[-1].seq == 2
    proto.handle(Gcs()(mavlink.MAVLink_mission_set_current_message(1, 1, 9)), 0.0)
    assert store.current_seq == 2 and sent[-1].seq == 2 and "does not exist" in texts[-1]
    assert proto.do_set_mission_current(1, 0) == mavlink.MAV_RESULT_ACCEPTED and store.current_seq == 1
    assert proto.do_set_mission_current(-1, 1) == mavlink.MAV_RESULT_ACCEPTED and store.current_seq == 1
    assert proto.do_set_mission_current(7, 0) == mavlink.MAV_RESULT_FAILED
    assert proto.do_set_mission_current(1, 3) == mavlink.MAV_RESULT_DENIED
    assert proto.do_set_mission_current(math.nan, 0) == mavlink.MAV_RESULT_DENIED
    assert proto.do_set_mission_current(2, math.nan) == mavlink.MAV_RESULT_ACCEPTED
    assert proto.do_set_mission_current(1, 0) == mavlink.MAV_RESULT_ACCEPTED
    assert currents == [(2, False), (1, False), (1, True), (2, False), (1, False)]
    assert sent[-1].total == 3


def test_home_convention_from_wpl_upload(rig):
    """MAVProxy 'wp load': seq 0 is home in MAV_FRAME_GLOBAL at an altitude above sea level."""
    store, proto, sent, *_ = rig
    home = wp(0, frame=mavlink.MAV_FRAME_GLOBAL, z=35.0)
    ack = upload(proto, sent, [home, wp(1), wp(2)])
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED
    assert store.has_home and store.first_seq == 1 and store.current_seq == 1
    assert proto.mission_current().total == 2
    assert store.set_current(0) and store.current_seq == 1          # home is never flown


def test_messages_for_other_vehicles_ignored(rig):
    store, proto, sent, *_ = rig
    assert not proto.handle(Gcs()(mavlink.MAVLink_mission_count_message(7, 1, 2, 0)), 0.0)
    assert not proto.handle(Gcs()(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)), 0.0)
    assert sent == []


def test_partial_lists_answered_unsupported(rig):
    store, proto, sent, *_ = rig
    proto.handle(Gcs()(mavlink.MAVLink_mission_write_partial_list_message(1, 1, 0, 1, 0)), 0.0)
    assert sent[-1].get_type() == "MISSION_ACK" and sent[-1].type == mavlink.MAV_MISSION_UNSUPPORTED
    proto.handle(Gcs()(mavlink.MAVLink_mission_request_partial_list_message(1, 1, 0, 1, 0)), 0.0)
    assert sent[-1].type == mavlink.MAV_MISSION_UNSUPPORTED and len(sent) == 2
