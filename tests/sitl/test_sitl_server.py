"""The server in-process (no autopilot): every vehicle steps and sends frames;
SIM_* values reach the thrusters, sensors and sea."""

from __future__ import annotations

import pytest

from sitl.dynamics import Plant, initial_state
from sitl.environment import Environment
from sitl.server import SimServer
from sitl.vehicle import load_vehicle


def server_for(name: str, **kw) -> SimServer:
    env = Environment()
    plant = Plant(load_vehicle(name, env), env)
    return SimServer(plant, initial_state((0, 0, 0.0 if name == "ship" else 5.0)), ("127.0.0.1", 0), **kw)


@pytest.mark.parametrize("name", ["arctic", "torpedo", "ship"])
def test_every_vehicle_runs_frames(name):
    s = server_for(name)
    s.commands = [0.5] * 16
    sizes = []
    for _ in range(200):                       # 4 s (the Arctic AUV steers after 3 s)
        sizes.append(len(s._send_sensors()))
        s.advance()
    assert s.time_us == 4_000_000
    assert s.x[7] > 0.01                       # the surge actuator pushed it forward
    assert max(sizes) > min(sizes)             # DVL / GPS frames are larger: per-sensor rates


def test_sim_params_reach_thrusters_sea_and_sensors():
    s = server_for("arctic")
    s.params.set("SIM_THR1_EFF", 0.0, "test")
    assert s.thrusters.actuators[0].fault_efficiency == 0.0
    s.params.set("SIM_CUR_STEP_T", 20.0, "test")
    for n, v in (("SIM_CUR_STP_N", 4.0), ("SIM_CUR_STP_E", 4.0), ("SIM_CUR_STP_D", 0.5)):
        s.params.set(n, v, "test")
    assert s.sea.update(20.0, 0.01) == (4.0, 4.0, 0.5)            # seed 000's step
    s.params.set("SIM_MAG_BIASY", 0.05, "test")
    assert s.sensors.compass.bias_step == [0.0, 0.05, 0.0]
    s.params.set("SIM_FLOOR_M", 100.0, "test")
    assert s.plant.env.seafloor_depth_m == 100.0
    assert s.param_changes == 7


def test_current_step_moves_the_vehicle_at_20_s():
    s = server_for("arctic", current=None)
    s.params.set("SIM_CUR_STEP_T", 20.0, "test")
    s.params.set("SIM_CUR_STP_N", 1.0, "test")
    for _ in range(int(19.9 * 50)):
        s.advance()
    assert abs(s.x[7]) < 1e-6                 # still water: at rest
    for _ in range(int(20 * 50)):
        s.advance()
    assert s.plant.derivative(s.x, [0.0] * 6)[0] == pytest.approx(1.0, abs=0.1)   # carried along


def test_param_read_by_name_and_index_and_refused_set():
    from pymavlink.dialects.v20 import common as mavlink

    s = server_for("arctic")
    sent = []
    s.monitor.send = lambda msg: sent.append(msg)
    s._handle_monitor(mavlink.MAVLink_param_request_read_message(1, 200, b"SIM_CUR_N", -1))
    s._handle_monitor(mavlink.MAVLink_param_request_read_message(1, 200, b"", 0))
    s._handle_monitor(mavlink.MAVLink_param_request_read_message(1, 1, b"SIM_CUR_N", -1))   # the autopilot's
    values = [m for m in sent if m.get_type() == "PARAM_VALUE"]
    assert [(m.param_id, m.param_index) for m in values] == [
        ("SIM_CUR_N", s.params.index("SIM_CUR_N")), (s.params.name_at(0), 0)]
    sent.clear()
    s._handle_monitor(mavlink.MAVLink_param_set_message(1, 200, b"SIM_THR1_EFF", 2.0, mavlink.MAV_PARAM_TYPE_REAL32))
    kinds = [m.get_type() for m in sent]
    assert "STATUSTEXT" in kinds and sent[-1].get_type() == "PARAM_VALUE" and sent[-1].param_value == 1.0
    assert s.thrusters.actuators[0].fault_efficiency == 1.0
