"""Ground-station input under floods, on real loopback sockets (no processes): the per-cycle budget,
fairness between senders, what is dropped and counted, reply pacing, the bounded peer table."""

import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.app import all_param_defs
from autopilot.links.gcs import GroundStationLink
from autopilot.links.intake import PARAMS, Intake, ReplyBudget
from autopilot.links.param_protocol import ParamProtocol
from autopilot.links.udp import MAX_LEARNED_PEERS, MavlinkUdp
from autopilot.mission import MissionProtocol, MissionStore
from autopilot.params import ParamDef, ParamRegistry

# Under pytest-xdist this module runs with no other test beside it: the per-cycle budget under a flood is wall-clock.
pytestmark = pytest.mark.alone


def registry(**values):
    reg = ParamRegistry(PARAMS)
    for name, value in values.items():
        reg.set(name, value)
    return reg


class Sender:
    def __init__(self, sysid=254):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=190)

    def send(self, msg, addr, n=1):
        data = msg.pack(self.mav)
        for _ in range(n):
            self.sock.sendto(data, addr)

    def close(self):
        self.sock.close()


def read_request(mav):
    return mav.param_request_read_encode(1, 1, b"DH_DEPTH_M", -1)


def settle():
    time.sleep(0.05)          # loopback delivery is immediate, but let the kernel queue it


def test_a_flood_is_handled_within_the_message_budget_and_the_rest_waits():
    link = MavlinkUdp(("127.0.0.1", 0))
    flooder, gcs = Sender(254), Sender(255)
    try:
        intake = Intake(link, registry(GCS_RX_MAX=20, GCS_RX_US=50000, GCS_RX_QUEUE=4096))
        flooder.send(read_request(flooder.mav), link.address, n=300)
        gcs.send(read_request(gcs.mav), link.address)
        settle()
        got = []
        intake.service(got.append)
        assert len(got) == 20 and intake.exhausted
        # Fair turns: the other station's one request is among the first handled, not behind 300.
        assert 255 in [m.get_srcSystem() for m in got[:2]]
        intake.service(got.append)                       # spent: nothing more this cycle
        assert len(got) == 20
        cycles = 0
        while len(got) < 301 and cycles < 100:             # what was left is handled in the next cycles
            intake.new_cycle()
            intake.service(got.append)
            cycles += 1
        assert len(got) == 301 and cycles == 15
        assert intake.dropped == 0 and intake.exhausted_cycles >= 14
    finally:
        flooder.close()
        gcs.close()
        link.sock.close()


def test_the_time_budget_bounds_a_cycle_whatever_the_handler_costs():
    link = MavlinkUdp(("127.0.0.1", 0))
    flooder = Sender()
    try:
        intake = Intake(link, registry(GCS_RX_MAX=1000, GCS_RX_US=4000))
        flooder.send(read_request(flooder.mav), link.address, n=200)
        settle()
        got = []

        def slow(msg):
            got.append(msg)
            time.sleep(0.001)

        intake.service(slow)
        assert 1 <= len(got) <= 5 and intake.exhausted      # 4 ms of budget, 1 ms or more per message
    finally:
        flooder.close()
        link.sock.close()


def test_overflow_is_dropped_and_counted_by_queue_and_by_the_kernel():
    link = MavlinkUdp(("127.0.0.1", 0))
    flooder = Sender()
    try:
        intake = Intake(link, registry(GCS_RX_MAX=10, GCS_RX_US=50000, GCS_RX_QUEUE=16))
        flooder.send(read_request(flooder.mav), link.address, n=20000)   # far more than a 1 MB buffer holds
        settle()
        got = []
        intake.service(got.append)
        assert len(got) == 10
        assert intake.dropped > 0                           # beyond this sender's queue of 16
        assert link.kernel_drops > 0                        # the kernel's own, read with the datagrams
        assert intake.drops == intake.dropped + link.kernel_drops
        assert intake.waiting <= 16
    finally:
        flooder.close()
        link.sock.close()


def test_each_datagram_is_parsed_afresh():
    # A frame cut short must not swallow the next datagram (another sender's valid message).
    link = MavlinkUdp(("127.0.0.1", 0))
    a, b = Sender(254), Sender(255)
    try:
        frame = read_request(a.mav).pack(a.mav)
        a.sock.sendto(frame[:12], link.address)
        b.send(read_request(b.mav), link.address)
        settle()
        msgs = link.receive()
        assert [m.get_srcSystem() for m in msgs] == [255]
    finally:
        a.close()
        b.close()
        link.sock.close()


def test_the_peer_table_is_bounded_and_silent_peers_expire():
    link = MavlinkUdp(("127.0.0.1", 0), outputs=[("127.0.0.1", 14550)])
    for port in range(MAX_LEARNED_PEERS + 10):
        link.parse(b"", ("127.0.0.1", 20000 + port), now_s=100.0)
    assert len(link.peers) == 1 + MAX_LEARNED_PEERS and link.peers_refused == 10
    link.parse(b"", ("127.0.0.1", 20000), now_s=125.0)              # one peer still talking
    link.expire_peers(131.0)                                          # the rest silent for 31 s > 30 s
    assert link.peers == [("127.0.0.1", 14550), ("127.0.0.1", 20000)]
    assert link.peers_expired == MAX_LEARNED_PEERS - 1
    link.parse(b"", ("127.0.0.1", 30000), now_s=131.0)              # room again
    assert ("127.0.0.1", 30000) in link.peers
    link.sock.close()


def test_reply_budget_is_per_sender():
    budget = ReplyBudget(lambda: 100.0)                      # burst 25, then 100 a second
    a = sum(budget.allow(0.0, "a") for _ in range(1000))
    b = sum(budget.allow(0.0, "b") for _ in range(10))
    assert a == 25 and b == 10 and budget.refused == 975
    assert sum(budget.allow(0.1, "a") for _ in range(1000)) == 10  # 0.1 s later: 10 more


def test_param_request_list_while_one_is_sent_is_coalesced():
    defs = [ParamDef(f"TST_P{i:03d}", 0.0, 0.0, 1.0, "", "p") for i in range(100)]
    reg = ParamRegistry(defs)
    sent = []
    proto = ParamProtocol(reg, sent.append, lambda *a: None, rate_hz=1000.0, burst=10)
    req = mavlink.MAVLink_param_request_list_message(1, 1)
    t = 0.0
    for _ in range(500):                                   # a flood of list requests during one download
        proto.handle(req, t)
        t += 0.001
        proto.tick(t)
    while proto.list_pending:
        t += 0.01
        proto.tick(t)
    # 0.5 s at 1000/s: the first list (100) and the lists restarted once each finished, never two at once.
    assert len(sent) <= 100 * 6
    assert proto.stats["lists_coalesced"] >= 490
    indices = [m.param_index for m in sent]
    assert all(indices.count(i) == indices.count(0) for i in range(100))   # whole lists, none duplicated


def test_mission_requests_beyond_the_reply_budget_are_dropped_unanswered(tmp_path):
    budget = ReplyBudget(lambda: 200.0)
    sent = []
    proto = MissionProtocol(MissionStore(tmp_path / "m.waypoints"), sent.append,
                            allow_reply=lambda now_s, msg: budget.allow(now_s, msg.get_srcSystem()))
    mav = mavlink.MAVLink(None, srcSystem=254, srcComponent=190)
    req = mav.decode(bytearray(mav.mission_request_list_encode(1, 1, 0).pack(mav)))
    for i in range(2000):
        proto.handle(req, i * 1e-4)                         # 2000 requests in 0.2 s
    assert 50 <= len(sent) <= 50 + 0.2 * 200 + 1           # burst + rate, not 2000
    assert proto.stats["unanswered"] == 2000 - len(sent)


def test_statustext_about_refusals_is_rate_limited_and_summarised():
    link = MavlinkUdp(("127.0.0.1", 0))
    sent = []
    link.send = sent.append
    gcs = GroundStationLink(link, ParamRegistry(all_param_defs()), snapshot=None)   # no telemetry sent here
    for _ in range(200):
        gcs.refusal_text(mavlink.MAV_SEVERITY_WARNING, "param X unknown")
    assert len(sent) == 5 and gcs.texts.refused == 195
    time.sleep(0.6)                                          # GCS_TEXT_RATE 2/s: one more
    gcs.refusal_text(mavlink.MAV_SEVERITY_WARNING, "param X unknown")
    texts = [m.text for m in sent]
    assert texts[5] == "195 similar messages suppressed" and texts[6] == "param X unknown"
    link.sock.close()
