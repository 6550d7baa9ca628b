"""sitl's sim link through simwire's codec is byte for byte what pymavlink's path sends and reads
(the reference: SimServer(reference_codec=True)), over a dive with every sensor's messages."""

from __future__ import annotations

import math
import select

from pymavlink.dialects.v20 import common as mavlink

from sitl.dynamics import Plant, initial_state
from sitl.environment import Environment
from sitl.server import SimServer
from sitl.vehicle import load_vehicle


def _server(reference: bool) -> SimServer:
    env = Environment()
    return SimServer(Plant(load_vehicle("arctic", env), env), initial_state((0.0, 0.0, 0.0)), ("127.0.0.1", 0),
                     seed=3, settle_s=1.0, reference_codec=reference, log=lambda text: None)


def test_frames_and_truth_are_pymavlinks_bytes():
    fast, ref = _server(False), _server(True)
    kinds = set()
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    for k in range(600):                       # 12 s: surface (GPS) then a dive (DVL, no GPS)
        commands = [0.4 * math.sin(0.01 * k + i) for i in range(8)] + [0.0] * 8
        commands[4:6] = [0.6, 0.6]             # vertical thrust: down it goes
        for srv in (fast, ref):
            srv.commands = commands
        data = []
        for srv in (fast, ref):
            f = srv.sensors.sample(srv.time_us / 1e6, srv.x, srv._nu_dot)
            data.append(srv._encode_frame(f))
        assert data[0] == data[1], k
        kinds.update(m.get_type() for m in parser.parse_buffer(data[0]) or [])
        for srv in (fast, ref):
            srv.advance()
    assert {"HIL_SENSOR", "ODOMETRY", "DISTANCE_SENSOR", "HIL_GPS"} <= kinds


def test_replies_read_the_same_through_both_parsers():
    fast, ref = _server(False), _server(True)
    sender = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    controls = [0.1 * i for i in range(16)]
    data = sender.hil_actuator_controls_encode(20000, controls, 128, 0).pack(sender)
    for srv in (fast, ref):
        srv.sim.sock.sendto(data, srv.sim.address)
        srv.sim.sock.sendto(b"\xfd\x03garbage", srv.sim.address)       # dropped and counted by both
    for srv in (fast, ref):
        select.select([srv.sim.sock], [], [], 1.0)
    got = []
    for srv in (fast, ref):
        msgs = []
        for _ in range(20):
            msgs += srv.sim.receive()
            if len(msgs) >= 1 and srv.sim.bad_packets >= 1:
                break
            select.select([srv.sim.sock], [], [], 0.05)
        got.append(([m.get_type() for m in msgs], [list(m.controls) for m in msgs], srv.sim.bad_packets))
    assert got[0] == got[1]
    assert got[0][0] == ["HIL_ACTUATOR_CONTROLS"]
    assert fast.sim.wire.fallbacks == 1 and ref.sim.wire.fallbacks == 2
