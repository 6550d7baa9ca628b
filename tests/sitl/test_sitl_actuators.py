"""Actuators: thrust curve, rotor lag, dead zone, asymmetric saturation,
transport delay (the heading dead time of seed 001), backlash-like
hysteresis (seed 003 eq. 3), efficiency faults."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sitl.dynamics import Plant, initial_state
from sitl.environment import Environment
from sitl.thrusters import ThrusterBank
from sitl.vehicle import Hysteresis, Thruster, load_vehicle

DT = 0.01


def bank_of(**spec) -> ThrusterBank:
    base = dict(name="t", position_m=np.zeros(3), direction=np.array([1.0, 0, 0]), max_forward_n=80.0,
                max_reverse_n=60.0, time_constant_s=0.0)
    base.update(spec)
    vehicle = dataclasses.replace(load_vehicle("arctic"), thrusters=(Thruster(**base),))
    return ThrusterBank(vehicle, DT)


def settle(bank, command, steps=2000) -> float:
    for _ in range(steps):
        out = bank.step([command])
    return out[0]


def test_linear_and_quadratic_curves_with_asymmetric_saturation():
    lin = bank_of()
    assert settle(lin, 0.5) == pytest.approx(40.0)
    assert settle(lin, -0.5) == pytest.approx(-30.0)
    assert settle(lin, 3.0) == pytest.approx(80.0)           # saturates at max_forward_n
    assert settle(lin, -3.0) == pytest.approx(-60.0)         # and max_reverse_n
    quad = bank_of(curve="quadratic")
    assert settle(quad, 0.5) == pytest.approx(80.0 * 0.25)   # T = k n|n|
    assert settle(quad, -0.5) == pytest.approx(-60.0 * 0.25)
    table = bank_of(curve="table", table=((-1.0, -50.0), (0.0, 0.0), (0.5, 10.0), (1.0, 70.0)))
    assert settle(table, 0.75) == pytest.approx(40.0)


def test_dead_zone():
    b = bank_of(dead_zone=0.1)
    assert settle(b, 0.09) == 0.0
    assert settle(b, -0.09) == 0.0
    assert settle(b, 0.55) == pytest.approx(80.0 * 0.5)      # rescaled: (0.55 - 0.1) / 0.9
    assert settle(b, 1.0) == pytest.approx(80.0)


def test_first_order_rotor_lag():
    b = bank_of(time_constant_s=0.5)
    out = [b.step([1.0])[0] for _ in range(200)]
    assert out[49] == pytest.approx(80.0 * (1 - math.exp(-1)), rel=1e-9)   # after 0.5 s
    assert out[-1] == pytest.approx(80.0 * (1 - math.exp(-4)), rel=1e-9)


def test_transport_delay_in_whole_steps():
    b = bank_of(delay_s=0.25)
    out = [b.step([1.0])[0] for _ in range(40)]
    assert out[24] == 0.0 and out[25] == 80.0


def test_efficiency_fault_scales_and_loses_thrust():
    b = bank_of()
    b.set_fault_efficiency(0, 0.5)
    assert settle(b, 1.0) == pytest.approx(40.0)
    b.set_fault_efficiency(0, 0.0)
    assert settle(b, 1.0) == 0.0


def euler_backlash(h: Hysteresis, v: np.ndarray) -> np.ndarray:
    """Seed 003 eq. 3 by brute force: dw = Lambda |dv| (c v - w) + B1 dv, tiny steps."""
    w = np.zeros_like(v)
    for k in range(1, len(v)):
        dv = v[k] - v[k - 1]
        w[k] = w[k - 1] + h.lam * abs(dv) * (h.c * v[k - 1] - w[k - 1]) + h.b1 * dv
    return w


def test_backlash_hysteresis_matches_seed_003_eq_3_and_makes_a_loop():
    h = Hysteresis(c=1.0, lam=1.0, b1=0.346)
    b = bank_of(hysteresis=h)
    t = np.arange(0, 2 * math.pi / 2.3 * 2, DT)
    v = 0.9 * np.sin(2.3 * t)                                 # seed 003 Fig. 1's input, scaled to |v| < 1
    thrust = np.array([b.step([c])[0] for c in v])
    out = np.where(thrust >= 0, thrust / 80.0, thrust / 60.0)  # back to the normalised command
    fine_t = np.arange(0, t[-1], DT / 200)
    fine = np.interp(t, fine_t, euler_backlash(h, 0.9 * np.sin(2.3 * fine_t)))
    assert np.max(np.abs(out - fine)) < 2e-3
    # a loop: the same input gives different outputs going up and coming down
    i_up = np.argmin(np.abs(t[:100] - 0.0))                      # v = 0 rising (start)
    half = int(round(math.pi / 2.3 / DT))                       # v = 0 falling
    assert abs(out[half] - out[i_up]) > 0.05


def test_arctic_heading_dead_time_equals_the_configured_delay():
    """A step in yaw demand (the lateral pair as a couple) first moves the vehicle
    after the steering thrusters' 3 s delay (seed 001 section 7.1.1), to one step."""
    env = Environment()
    v = load_vehicle("arctic", env)
    delay_s = v.extra["heading_dead_time"]["delay_s"]
    steering = [t.name for t in v.thrusters if t.delay_s > 0]
    assert delay_s == 3.0 and set(steering) == {"main_port", "main_stbd", "lat_fwd", "lat_aft"}
    assert all(t.delay_s == delay_s for t in v.thrusters if t.name in steering)
    plant, bank = Plant(v, env), ThrusterBank(v, DT)
    names = [t.name for t in v.thrusters]
    yaw = [0.0] * len(names)
    yaw[names.index("lat_fwd")], yaw[names.index("lat_aft")] = 0.2, -0.2
    x = plant.constrain(initial_state((0, 0, 20.0)))
    first = None
    for k in range(int(6 / DT)):
        x = plant.step(x, bank.step(yaw), DT)
        if first is None and abs(x[12]) > 1e-9:
            first = (k + 1) * DT
    assert first is not None and abs(first - delay_s) <= DT + 1e-9
    # the vertical pair has none (seed 001: depth loop d = 0)
    heave = [0.0] * len(names)
    heave[names.index("vert_fwd")] = heave[names.index("vert_aft")] = 0.3
    bank2 = ThrusterBank(v, DT)
    assert bank2.step(heave)[2] > 0


def test_a_fin_lifts_with_deflection_and_flow_speed_squared_within_its_servo_limits():
    """A stern plane aft: lift k delta u|u| along +Z at x = -1.25 m (nose up), induced drag k delta^2 u^2."""
    fins = load_vehicle("torpedo-fins")
    plane = fins.thrusters[1]
    k = 0.5 * 1025.0 * 0.04 * 0.7
    assert plane.kind == "fin" and plane.lift_n_s2_m2_rad == pytest.approx(k)
    bank = ThrusterBank(fins, DT)
    half = 0.5 * math.radians(30.0)
    for _ in range(300):                                   # 3 s: past the 0.1 s lag and the 30 deg/s rate
        out = bank.step([0.0, 0.5, 0.0], flow=(1.5, 0, 0, 0, 0, 0))
    assert bank.actuators[1].deflection_rad == pytest.approx(half, rel=1e-6)
    assert out[2] == pytest.approx(k * half * 1.5 ** 2, rel=1e-6)
    assert out[4] == pytest.approx(1.25 * k * half * 1.5 ** 2, rel=1e-6)           # nose up
    assert out[0] == pytest.approx(-k * half ** 2 * 1.5 ** 2, rel=1e-6)             # drag, against the flow
    assert bank.step([0.0, 0.5, 0.0], flow=(3.0, 0, 0, 0, 0, 0))[2] == pytest.approx(4.0 * out[2], rel=1e-6)
    assert bank.step([0.0, 0.5, 0.0], flow=(0.0, 0, 0, 0, 0, 0)) == [0.0] * 6                 # no flow, no force
    # full command is the 30 deg limit, reached no faster than 30 deg/s
    fresh = ThrusterBank(fins, DT)
    angles = []
    for _ in range(300):
        fresh.step([0.0, 1.0, 0.0], flow=(1.5, 0, 0, 0, 0, 0))
        angles.append(fresh.actuators[1].deflection_rad)
    assert max(b - a for a, b in zip(angles, angles[1:])) <= math.radians(30.0) * DT + 1e-12
    assert angles[99] < math.radians(30.0) and angles[-1] == pytest.approx(math.radians(30.0), rel=1e-6)
    # the flow's angle at the fin: a yaw rate swings the tail, the rudders' lift opposes it (damping)
    still = ThrusterBank(fins, DT)
    turning = still.step([0.0, 0.0, 0.0], flow=(1.5, 0.0, 0.0, 0.0, 0.0, 0.2))
    assert turning[5] == pytest.approx(-1.25 * 10.25 * 1.5 * 1.25 * 0.2, rel=1e-6)      # N = x_r L, L ~ -|u| r x_r
    slipping = still.step([0.0, 0.0, 0.0], flow=(1.5, 0.3, 0.0, 0.0, 0.0, 0.0))
    assert slipping[5] > 0.0 and slipping[1] < 0.0           # weathercock: the nose turns into the slip
    # a lost fin (efficiency fault) lifts nothing
    fresh.set_fault_efficiency(1, 0.0)
    assert fresh.step([0.0, 1.0, 0.0], flow=(1.5, 0, 0, 0, 0, 0))[4] == 0.0


def test_the_plant_gives_a_fin_the_flow_through_the_water():
    fins = load_vehicle("torpedo-fins")
    plant = Plant(fins, Environment(current_ned_m_s=np.array([0.5, 0.0, 0.0])))
    x = list(map(float, initial_state((0.0, 0.0, 5.0))))
    x[7], x[12] = 1.5, 0.1                                  # heading north at 1.5 m/s over the ground, turning
    assert plant.flow(x) == pytest.approx((1.0, 0.0, 0.0, 0.0, 0.0, 0.1))          # with the current
    q = math.sqrt(0.5)
    x[3:7] = [q, 0.0, 0.0, q]                               # heading east: the current is from port
    assert plant.flow(x) == pytest.approx((1.5, 0.5, 0.0, 0.0, 0.0, 0.1))
