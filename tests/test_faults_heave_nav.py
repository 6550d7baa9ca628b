"""The heave thruster check under the paper's hard depth PD (seed 001 7.1.2, Kp 60 / Kd 40 per cm).

With the calibrated heave damping (1167 N s/m) the residual is sensitive to the navigation's
vertical-velocity error: 4 mm/s (one EKF sigma) is 5 N, and near the smallest judged demand
(FS_THR_MIN x 120 N) that is a 30 % "fault". params/scenarios/ident-depth.yaml tripped it at
135 s (heave -38 %); the same schedule in process trips it at the same time when the bound
leaves the navigation error out, and stays quiet with it (faults._NAV_SIGMAS)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.app import all_param_defs
from autopilot.cli import PARAMS_DIR
from autopilot.control import layer as control_layer
from autopilot.control.allocation import Allocator, load_frame
from autopilot.coordination import faults
from autopilot.coordination.faults import FaultInputs, FaultMonitor, load_nominal_model, sent_wrench
from autopilot.coordination.modes import Setpoints
from autopilot.navigation import NavConfig, Navigator
from autopilot.params import ParamRegistry, load_yaml_defaults

from test_faults import DT, VEHICLE


def depth_steps(duration_s: float = 140.0):
    """ident-depth's schedule (5.0 -> 5.3 -> 4.7 -> 5.0 -> 5.3 -> 5.0 m, every 25 s) under the paper's PD."""
    from sitl.dynamics import Plant, initial_state, step
    from sitl.environment import Environment
    from sitl.sensors import SensorSuite
    from sitl.thrusters import ThrusterBank
    from sitl.vehicle import load_vehicle

    env = Environment(current_ned_m_s=np.zeros(3))
    vehicle = load_vehicle(VEHICLE, env)
    plant, bank, sensors = Plant(vehicle, env), ThrusterBank(vehicle), SensorSuite(vehicle.sensors, env, 0)
    reg = ParamRegistry(all_param_defs())
    load_yaml_defaults(reg, PARAMS_DIR / "autopilot.yaml")
    reg.set_defaults({"HDG_LAW": 0, "DEP_LAW": 0, "DEP_KP": 294.2, "DEP_KD": 196.1, "DEP_KI": 0.0})
    nav = Navigator(NavConfig.from_params(reg))
    ctl = control_layer.ControlLayer(reg, Allocator(load_frame(VEHICLE)))
    mon = FaultMonitor(reg, load_nominal_model(VEHICLE))
    x, tau, commands, onsets, armed = list(map(float, initial_state((0.0, 0.0, 5.0)))), [0.0] * 6, [0.0] * 6, [], False
    refs = [0.0, 0.3, -0.3, 0.0, 0.3, 0.0]
    for frame in range(int(round(duration_s / DT))):
        t = frame * DT
        fs = sensors.sample(t, x, lambda: plant.derivative(x, tau)[7:13])
        if fs.gyro_rad_s is not None:
            nav.predict(t, fs.gyro_rad_s, fs.accel_m_s2)
        if fs.mag_gauss is not None:
            nav.update_magnetometer(fs.mag_gauss)
        if fs.abs_pressure_hpa is not None:
            nav.update_pressure(fs.abs_pressure_hpa * 100.0)
        if fs.dvl_new:
            nav.update_dvl(fs.dvl_velocity_m_s, fs.dvl_variance_m2_s2, fs.dvl_bottom_lock)
        if nav.initialised:
            h, st = nav.health, nav.state
            armed = armed or h.good_to_control
            onsets += [(t, e) for e in mon.update(FaultInputs(
                time_s=t, wall_time_s=t, nav=h, depth_m=st.depth_m, armed=armed,
                wrench=sent_wrench(ctl.allocator, commands), wrench_limited=ctl.limited,
                velocity_body_m_s=st.velocity_body_m_s, body_rate_rad_s=st.body_rate_rad_s,
                roll_rad=st.roll_rad, pitch_rad=st.pitch_rad)) if e.onset]
            if armed:
                ref = 5.0 + refs[min(len(refs) - 1, max(0, int((t - 5.0) // 25)))]
                commands = ctl.update(Setpoints(depth_m=ref, heading_rad=math.radians(100.0)), st, DT)
        for _ in range(2):
            tau = bank.step(commands)
            x = step(plant, x, tau, 0.01)
    return onsets, mon


def test_hard_depth_steps_do_not_trip_the_heave_check():
    onsets, mon = depth_steps()
    assert not onsets, [(t, e.text) for t, e in onsets]
    assert "heave" in mon.ratio                       # judged all along, not asleep


def test_without_the_navigation_error_in_the_bound_it_trips(monkeypatch):
    monkeypatch.setattr(faults, "_NAV_SIGMAS", 0.0)
    onsets, _ = depth_steps()
    assert [e.fault for _, e in onsets] == ["thruster"] and "heave" in onsets[0][1].text
    assert onsets[0][0] == pytest.approx(135.2, abs=1.0)   # as in flight (ident-depth, 135.2 s)
