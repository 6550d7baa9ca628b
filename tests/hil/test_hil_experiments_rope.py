"""sitl's SIM_EXT_MZ_NM (seed 001 section 7.2's "pull rope"): an external yaw
moment that turns a vehicle at rest, and nothing while it is zero."""

from __future__ import annotations

from sitl.dynamics import Plant, initial_state
from sitl.environment import Environment
from sitl.server import SimServer
from sitl.vehicle import load_vehicle


def _server() -> SimServer:
    env = Environment()
    return SimServer(Plant(load_vehicle("arctic", env), env), initial_state((0, 0, 5.0)), ("127.0.0.1", 0))


def test_external_yaw_moment_turns_the_vehicle():
    s = _server()
    for _ in range(100):
        s.advance()
    assert abs(s.x[12]) < 1e-6                       # no moment: no yaw rate
    s.params.set("SIM_EXT_MZ_NM", 5.0, "test")
    for _ in range(250):                             # 5 s
        s.advance()
    assert s.x[12] > 0.02                            # positive moment: turning clockwise (FRD)
    s.params.set("SIM_EXT_MZ_NM", 0.0, "test")
    assert s.external_yaw_nm == 0.0
