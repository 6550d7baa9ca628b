"""Plant validation: the fast path equals the numpy reference, and the
physics does what the vehicle files predict (terminal speeds, the yaw time
constant, conservation, currents, held DOFs)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.dynamics import Plant, PlantOptions, initial_state, quat_to_euler, rk4, rk4_numpy, settle
from sitl.environment import Environment
from sitl.thrusters import ThrusterBank
from sitl.vehicle import load_vehicle

VEHICLES = ("arctic", "torpedo", "ship")
DT = 0.01


def plant_of(name: str, **options) -> Plant:
    env = Environment()
    return Plant(load_vehicle(name, env), env, PlantOptions(**options))


def random_state(rng) -> np.ndarray:
    x = rng.normal(size=13)
    x[3:7] /= np.linalg.norm(x[3:7])
    x[2] = rng.uniform(-1.0, 3.0)          # also near and above the surface
    return x


@pytest.mark.parametrize("name", VEHICLES)
def test_fast_derivative_equals_reference(name):
    rng = np.random.default_rng(7)
    plant = plant_of(name)
    for _ in range(300):
        plant.set_current(rng.normal(size=3))
        x, tau = random_state(rng), rng.normal(size=6) * 100.0
        fast = np.array(plant.derivative(x.tolist(), tau.tolist()))
        ref = plant.reference_derivative(x, tau)
        assert np.allclose(fast, ref, rtol=1e-12, atol=1e-12), np.max(np.abs(fast - ref))


@pytest.mark.parametrize("name", VEHICLES)
def test_fused_rk4_step_equals_numpy_rk4(name):
    rng = np.random.default_rng(8)
    plant = plant_of(name)
    for _ in range(100):
        plant.set_current(rng.normal(size=3))
        x, tau = random_state(rng), rng.normal(size=6) * 100.0
        fast = np.array(plant.step(x.tolist(), tau.tolist(), DT))
        ref = rk4_numpy(plant.reference_derivative, x.copy(), tau, DT)
        assert np.allclose(fast, ref, rtol=1e-12, atol=1e-12), np.max(np.abs(fast - ref))


def simulate(plant, x, tau, seconds, dt=DT):
    x = plant.constrain(x)
    for _ in range(int(round(seconds / dt))):
        x = plant.step(x, tau, dt)
    return x


def positive_root(a_lin: float, a_quad: float, force: float) -> float:
    """Speed where a_lin V + a_quad V^2 = force."""
    if a_quad == 0:
        return force / a_lin
    return (-a_lin + math.sqrt(a_lin * a_lin + 4 * a_quad * force)) / (2 * a_quad)


def test_released_at_rest_rises_at_terminal_speed():
    plant = plant_of("arctic")
    v = plant.vehicle
    net_up_n = v.buoyancy_n - v.weight_n                         # 2.7 N (seed 001)
    assert net_up_n == pytest.approx(2.7)
    expected = positive_root(v.linear_damping[2], v.quadratic_damping[2], net_up_n)
    x = simulate(plant, initial_state((0, 0, 30.0)), [0.0] * 6, 60.0)
    rise_m_s = -x[9]                                             # w < 0 is up
    assert rise_m_s == pytest.approx(expected, rel=0.05)
    assert x[2] < 30.0 - 0.5 * expected * 60                     # it actually went up


@pytest.mark.parametrize("name, thrusters, command", [("arctic", (0, 1), 0.25), ("torpedo", (0,), 0.3)])
def test_constant_surge_thrust_settles_where_thrust_equals_drag(name, thrusters, command):
    plant = plant_of(name)
    v = plant.vehicle
    bank = ThrusterBank(v, DT)
    commands = [command if i in thrusters else 0.0 for i in range(bank.count)]
    thrust_n = sum(command * v.thrusters[i].max_forward_n for i in thrusters)
    expected = positive_root(v.linear_damping[0], v.quadratic_damping[0], thrust_n)
    x = plant.constrain(initial_state((0, 0, 20.0)))
    for _ in range(int(150 / DT)):
        x = plant.step(x, bank.step(commands), DT)
    assert x[7] == pytest.approx(expected, rel=0.05)
    assert x[0] > 0.5 * expected * 100


def test_yaw_rate_time_constant_matches_the_yaml():
    plant = plant_of("arctic")
    v = plant.vehicle
    tau_s = (v.inertia_kg_m2[2] + v.added_mass[5]) / v.linear_damping[5]
    assert tau_s == pytest.approx(3.3531, rel=0.01)               # seed 001 eq. 54
    moment = [0, 0, 0, 0, 0, 0.02]                                # tiny: quadratic drag negligible
    x = plant.constrain(initial_state((0, 0, 20.0)))
    rates = []
    for _ in range(int(40 / DT)):
        x = plant.step(x, moment, DT)
        rates.append(x[12])
    r_final = rates[-1]
    k = next(i for i, r in enumerate(rates) if r >= (1 - math.exp(-1)) * r_final)
    assert (k + 1) * DT == pytest.approx(tau_s, rel=0.05)


def test_kinetic_energy_and_quaternion_norm_conserved_without_damping_and_restoring():
    plant = plant_of("arctic", damping=False, restoring=False)
    x = initial_state((0, 0, 10.0), (0.1, -0.2, 0.3), nu=[0.5, -0.2, 0.1, 0.3, -0.4, 0.6]).tolist()
    e0 = plant.kinetic_energy(x)
    xr = list(x)
    for _ in range(1000):
        x = plant.step(x, [0.0] * 6, DT)
        xr = rk4(plant.derivative, xr, [0.0] * 6, DT)          # no renormalisation
    assert plant.kinetic_energy(x) == pytest.approx(e0, rel=1e-6)
    assert math.sqrt(sum(c * c for c in xr[3:7])) == pytest.approx(1.0, abs=1e-6)
    assert abs(x[12]) > 0.1                                     # it really was tumbling


def test_vehicle_drifts_with_a_constant_current():
    """Damping acts on the velocity relative to the water: an unpowered vehicle ends at the current's speed."""
    plant = plant_of("arctic", restoring=False)
    plant.set_current((0.3, -0.2, 0.0))
    x = simulate(plant, initial_state((0, 0, 10.0), (0, 0, 0.7)), [0.0] * 6, 200.0)
    v_ned = plant.derivative(x, [0.0] * 6)[0:3]
    assert v_ned == pytest.approx([0.3, -0.2, 0.0], abs=1e-3)


def test_settled_start_floats_at_its_draft_adrift_with_the_current():
    """sitl's start: at the surface, a vehicle put in at rest would first sink to its draft and be
    dragged up to the current; settled, it starts there, at the asked position and heading."""
    plant = plant_of("arctic")
    plant.set_current((0.0, 0.3, 0.0))
    x0 = initial_state((0.0, 0.0, 0.0), (0.0, 0.0, math.radians(40.0)))
    x = settle(plant, x0, 60.0)
    assert x[0:2] == pytest.approx([0.0, 0.0])
    assert math.degrees(quat_to_euler(np.asarray(x[3:7]))[2]) == pytest.approx(40.0, abs=1e-6)
    xdot = plant.derivative(x, [0.0] * 6)
    assert xdot[0:3] == pytest.approx([0.0, 0.3, 0.0], abs=2e-3)          # moving with the water
    assert max(abs(a) for a in xdot[7:13]) < 5e-3                          # not accelerating
    v = plant.vehicle
    draft = v.height_m * v.weight_n / v.buoyancy_n - 0.5 * v.height_m      # buoyancy share = weight
    assert x[2] == pytest.approx(draft, abs=5e-3) and 0.2 < x[2] < v.height_m
    # Deep starts are not moved: they only take the current's velocity.
    deep = settle(plant, initial_state((0.0, 0.0, 5.0)), 30.0)
    assert deep[2] == 5.0 and deep[7:10] == pytest.approx([0.0, 0.3, 0.0])
    # Without settling, the same surface start is far from rest.
    assert max(abs(a) for a in plant.derivative(plant.constrain(x0), [0.0] * 6)[7:10]) > 0.1


def test_rotating_vehicle_moving_with_the_water_stays_with_it():
    """The M_A nu_c_dot term: at rest relative to the current while turning, nu_r stays 0."""
    plant = plant_of("arctic", damping=False, restoring=False)
    plant.set_current((1.0, 0.0, 0.0))
    x = initial_state((0, 0, 10.0), nu=[1.0, 0.0, 0.0, 0.0, 0.0, 0.2]).tolist()
    for _ in range(1000):
        x = plant.step(x, [0.0] * 6, DT)
    v_ned = plant.derivative(x, [0.0] * 6)[0:3]
    assert v_ned == pytest.approx([1.0, 0.0, 0.0], abs=1e-6)
    assert abs(quat_to_euler(np.array(x[3:7]))[2]) > 0.5         # it turned


def test_ship_keeps_its_held_degrees_of_freedom():
    plant = plant_of("ship")
    bank = ThrusterBank(plant.vehicle, DT)
    x = plant.constrain(initial_state((0, 0, 0.0), nu=[0, 0, 0.5, 0.1, 0.1, 0]))
    assert x[9:12] == [0.0, 0.0, 0.0]
    for _ in range(int(60 / DT)):
        x = plant.step(x, bank.step([0.8, 0.3]), DT)
    roll, pitch, yaw = quat_to_euler(np.array(x[3:7]))
    assert (x[2], x[9], x[10], x[11], roll, pitch) == (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert x[7] > 1.0 and abs(yaw) > 0.1                          # it moved and turned


def test_ship_equations_match_seed_003_eq_2():
    """m_u u_dot = m_v v r - d u + tau_u ... with seed 003's totals m_u, m_v, m_r."""
    plant = plant_of("ship", damping=False)
    x = initial_state(nu=[3.0, 0.5, 0, 0, 0, 0.01]).tolist()
    tau_u, tau_r = 1e5, 2e5
    d = plant.derivative(x, [tau_u, 0, 0, 0, 0, tau_r])
    m_u, m_v, m_r = 121e3, 177.5e3, 637e5
    u, v, r = 3.0, 0.5, 0.01
    assert d[7] == pytest.approx((m_v * v * r + tau_u) / m_u, rel=1e-12)
    assert d[8] == pytest.approx(-m_u * u * r / m_v, rel=1e-12)
    assert d[12] == pytest.approx(((m_u - m_v) * u * v + tau_r) / m_r, rel=1e-12)


def test_roll_and_pitch_are_passively_stable_with_the_predicted_period():
    """BG_z = 0.1 m: released tilted, roll and pitch oscillate back to level;
    the damped pitch period follows from I_y - M_qdot, B BG_z and M_q (seed 001 eq. 13)."""
    plant = plant_of("arctic")
    v = plant.vehicle
    bg = -v.r_b_m[2]
    assert bg > 0
    x = plant.constrain(initial_state((0, 0, 20.0), (0.0, 0.05, 0.0)))
    pitches = []
    for _ in range(int(12 / DT)):
        x = plant.step(x, [0.0] * 6, DT)
        pitches.append(quat_to_euler(np.array(x[3:7]))[1])
    p = np.array(pitches)
    crossings = np.where(np.diff(np.sign(p)) != 0)[0]
    period = 2 * (crossings[1] - crossings[0]) * DT
    inertia, stiffness = v.inertia_kg_m2[1] + v.added_mass[4], v.buoyancy_n * bg
    zeta = v.linear_damping[4] / (2 * math.sqrt(inertia * stiffness))      # small angle: linear damping
    expected = 2 * math.pi * math.sqrt(inertia / stiffness) / math.sqrt(1 - zeta * zeta)
    assert period == pytest.approx(expected, rel=0.05)
    x = simulate(plant, initial_state((0, 0, 20.0), (0.3, -0.2, 0.0)), [0.0] * 6, 60.0)
    roll, pitch, _ = quat_to_euler(np.array(x[3:7]))
    assert abs(roll) < 0.01 and abs(pitch) < 0.01
