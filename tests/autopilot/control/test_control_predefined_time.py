"""Seed 002's predefined-time law, piece by piece (autopilot/control/predefined_time.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.control import predefined_time as pt

GAINS = pt.Gains()
MODEL = pt.ActuatedModel((196.0, 181.0, 181.0), (-49.0, -140.0, -160.0), (-16.0, -62.0, -78.0), 426.0, 413.0, 196.0,
                         183 * 9.81 * 0.0196)


def settling_time_s(z0: float, beta: float = 0.4, tc_s: float = 20.0, k: float = 5.0, dt_s: float = 1e-3) -> float:
    """The time the pure error dynamics of eq. 43 (three equal components) take to reach |z| < 1e-3."""
    c_fast, c_slow = pt.predefined_constants(beta, tc_s, k, k)
    z, t = np.full(3, z0), 0.0
    while np.max(np.abs(z)) >= 1e-3 and t < 3.0 * tc_s:
        z = z + dt_s * (-c_fast * k * pt.sig(z, 1.0 + beta) - c_slow * k * pt.sig(z, 1.0 - beta))
        t += dt_s
    return t


@pytest.mark.parametrize("z0", [0.1, 10.0, 1e3, 1e6])
def test_the_error_dynamics_settle_within_the_predefined_time_whatever_the_start(z0):
    # Theorem 1 with D = 0: V' <= -(pi / (beta T_c)) (V^(1 + beta/2) + V^(1 - beta/2)) settles within T_c.
    assert settling_time_s(z0) <= GAINS.tc_s


def test_the_settling_bound_scales_with_t_c_and_is_not_loose_by_orders():
    # From far away the time approaches T_c (the bound is nearly reached, not an artefact of tiny gains) ...
    assert 0.5 * 20.0 <= settling_time_s(1e6) <= 20.0
    # ... and halving T_c halves it.
    assert settling_time_s(1e6, tc_s=10.0) <= 10.0


def _kinematics_z1(state: pt.TrackingState, ref: pt.TrackingReference, t_s: float) -> np.ndarray:
    j1 = pt.rotation_j1(state.pitch_rad, state.yaw_rad)
    return j1.T @ (np.array(state.position_ned_m) - np.array(ref.position_ned_m)) + GAINS.rho(t_s)[0]


def test_with_upsilon_equal_to_alpha_the_body_error_follows_the_designed_dynamics():
    # The reading of eqs. 38-40: if u, q, r were alpha, z1' = -omega z1 + (the shaped terms of eq. 43).
    # Level (theta = 0): there J1' = J1 omega holds exactly; pitched, J2's 1/cos(theta) makes a roll rate the
    # 5-DOF model leaves out (Assumption 2).
    state = pt.TrackingState((3.0, -2.0, 5.0), 0.0, 0.7, (0.4, 0.05, -0.03), 0.0, 0.0)
    ref = pt.TrackingReference((0.5, 1.0, 4.0), (0.3, -0.2, 0.1))
    t_s, h = 2.0, 1e-6
    alpha, z1, _ = pt.virtual_control(GAINS, t_s, state, ref)
    u, q, r = alpha
    _, v, w = state.velocity_body_m_s
    j1 = pt.rotation_j1(state.pitch_rad, state.yaw_rad)
    moved = pt.TrackingState(tuple(np.array(state.position_ned_m) + h * j1 @ np.array([u, v, w])),
                             state.pitch_rad + h * q, state.yaw_rad + h * r / math.cos(state.pitch_rad),
                             state.velocity_body_m_s, q, r)
    ref_moved = pt.TrackingReference(tuple(np.array(ref.position_ned_m) + h * np.array(ref.velocity_ned_m_s)),
                                     ref.velocity_ned_m_s)
    z1_dot = (_kinematics_z1(moved, ref_moved, t_s + h) - _kinematics_z1(state, ref, t_s)) / h
    c_fast, c_slow = pt.predefined_constants(GAINS.beta, GAINS.tc_s, 5.0, 5.0)
    shaped = -c_fast * 5.0 * pt.sig(z1, 1.4) - c_slow * 5.0 * pt.sig(z1, 0.6)
    expected = -pt.omega_matrix(q, r) @ z1 + shaped
    assert z1_dot == pytest.approx(expected, rel=2e-3, abs=1e-4)   # first-order difference


def test_the_connection_matrix_is_invertible_for_any_positive_lever():
    for rho1 in (0.01, 0.1, 1.1):
        lam = pt.connection_matrix(np.array([rho1, 0.01, 0.01]))
        assert abs(np.linalg.det(lam)) == pytest.approx(rho1 ** 2)


def test_the_pitch_envelope_turns_the_asked_pitch_rate_back():
    g = pt.Gains(pitch_max=math.radians(30.0), pitch_gain=1.0)
    state = pt.TrackingState((0.0, 0.0, 9.0), math.radians(29.0), 0.0, (0.5, 0.0, 0.0), 0.0, 0.0)
    ref = pt.TrackingReference((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))      # far above: the law pitches up hard
    free, _, _ = pt.virtual_control(pt.Gains(), 1.0, state, ref)
    held, _, _ = pt.virtual_control(g, 1.0, state, ref)
    assert free[1] > 1.0 and held[1] == pytest.approx(math.radians(1.0))
    assert held[0] == free[0] and held[2] == free[2]


def test_the_rbf_network_learns_a_constant_and_its_weights_stay_bounded():
    net = pt.RbfNetwork(pt.Gains(nn_rate=2.0))
    assert net.centres.shape == (pt.NODES, 3) and np.all((net.centres > 0.0) & (net.centres < 10.0))
    x = np.array([0.1, -0.2, 0.05])
    for _ in range(500):                                  # 10 s at 50 Hz
        net.update(x, np.array([3.0, -4.0, 2.0]), 0.02)
    assert net.output(x) == pytest.approx([3.0, -4.0, 2.0], abs=0.01)
    for _ in range(500):                                  # a target beyond the bound: projected, not followed
        net.update(x, np.array([100.0, -100.0, 0.0]), 0.02)
    assert np.max(np.abs(net.weights)) <= GAINS.nn_w_max + 1e-12
    assert net.output(x)[0] == pytest.approx(GAINS.nn_w_max, abs=0.05)


def test_the_projection_removes_only_the_outward_part_on_the_bound():
    w = np.array([[5.0, -5.0, 1.0]])
    step = np.array([[1.0, -1.0, 1.0]])
    assert pt.project(w, step, 5.0).tolist() == [[0.0, 0.0, 1.0]]
    assert pt.project(w, -step, 5.0).tolist() == [[-1.0, 1.0, -1.0]]      # back inside: kept


def test_the_adaptive_bound_grows_with_the_velocity_error_and_leaks_back():
    ad = pt.AdaptiveBound(GAINS)
    upsilon = np.array([1.0, 0.2, 0.1])
    for _ in range(1000):
        ad.update(np.array([0.5, 0.1, 0.1]), upsilon, 0.02)
    grown = ad.l_hat.copy()
    assert np.all(grown > 0.0) and ad.sigma(upsilon) > 0.0
    for _ in range(20000):
        ad.update(np.zeros(3), upsilon, 0.02)
    assert np.all(ad.l_hat < 0.05 * grown) and np.all(ad.l_hat >= 0.0)


def test_the_observer_recovers_a_constant_disturbance_on_the_nominal_model():
    obs = pt.DisturbanceObserver(MODEL, 0.5)
    f = np.array([3.0, 5.0, 4.0])
    upsilon, dt = np.array([0.5, 0.0, 0.0]), 0.02
    for k in range(500):
        tau = np.array([60.0, 20.0 * math.sin(0.3 * k * dt), 10.0])
        state = pt.TrackingState((0.0, 0.0, 5.0), 0.05, 0.0, (upsilon[0], 0.0, 0.0), upsilon[1], upsilon[2])
        est = obs.update(tau, upsilon, state, dt)
        acc = (tau - f - MODEL.residual(np.zeros(3), upsilon, 0.0, 0.0, 0.05)) / np.array(MODEL.inertia)
        upsilon = upsilon + dt * acc
    assert est == pytest.approx(f, abs=0.05)


def test_only_the_trajectory_laws_are_trackers_and_only_seed_002_has_the_network():
    with pytest.raises(ValueError):
        pt.TrajectoryTracker(pt.NONE, GAINS)
    state = pt.TrackingState((14.0, 6.0, 6.0), 0.0, 0.0, (0.0, 0.0, 0.0), 0.0, 0.0)
    ref = pt.TrackingReference((10.0, 10.0, 2.0), (0.6, 0.3, 0.1))
    for law in (pt.SEED002_NO_RBF, pt.FIXED_TIME):
        out = pt.TrajectoryTracker(law, GAINS).update(0.0, state, ref, 0.02)
        assert out.f_nn.tolist() == [0.0, 0.0, 0.0] and np.all(np.isfinite(out.tau))
    tracker = pt.TrajectoryTracker(pt.SEED002, GAINS, pt.DisturbanceObserver(MODEL, 0.5))
    assert tracker.network is not None
    assert np.all(np.isfinite(tracker.update(0.0, state, ref, 0.02).tau))
