"""EKF algebra and models: exact tracking with perfect sensors, Jacobians, gating statistics, Joseph form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from autopilot.navigation import NavConfig, Navigator
from autopilot.navigation.ekf import (
    ErrorStateEKF,
    euler_from_dcm,
    quat_from_euler,
    quat_to_dcm,
    tilt_compensated_heading,
    wrap_pi,
)
from tools.bench import nav as B

PERFECT_CFG = NavConfig(frozen_s=0.0, frozen_baro_s=0.0)   # noise-free samples repeat exactly


def _perfect_truth(**kw):
    prof = B.lawnmower_profile(0.02, B.KNOT_M_S, leg_m=25.0, spacing_m=8.0, distance_m=90.0, depth_m=4.0, **kw)
    return B.make_truth(*prof, B.SensorNoise.perfect(), np.random.default_rng(0))


def test_perfect_sensors_track_truth_to_numerical_precision():
    truth = _perfect_truth(yaw0_rad=math.radians(123.0), roll_amp_deg=4.0, pitch_amp_deg=3.0)
    res = B.run_navigator(truth, PERFECT_CFG)
    k0 = int(0.5 / 0.02)  # after initialisation (10 samples)
    assert res.navigator.initialised
    pos_err = np.abs(res.p[k0:] - truth.p[k0:]).max()
    vel_err = np.abs(res.v[k0:] - truth.v[k0:]).max()
    att_err = np.abs(B.attitude_error_body(truth.q[k0:], res.q[k0:])).max()
    assert pos_err < 1e-8, pos_err
    assert vel_err < 1e-10, vel_err
    assert att_err < 1e-10, att_err
    # the trajectory really turned, pitched and dived (so the test covers those paths)
    assert np.ptp(np.unwrap(truth.yaw)) > 3.0 and truth.p[:, 2].max() > 3.9
    h = res.navigator.health
    assert h.mag.rejected == h.dvl.rejected == h.pressure.rejected == 0
    assert h.mag.fused > 1000 and h.dvl.fused > 100


def test_initialisation_from_rest_level_heading_depth():
    roll, pitch, yaw, depth = math.radians(5.0), math.radians(-3.0), math.radians(-150.0), 0.7
    nav = Navigator(PERFECT_CFG)
    r = Rotation.from_euler("ZYX", [yaw, pitch, roll])
    f_b = r.inv().apply([0.0, 0.0, -9.80665])
    m_b = r.inv().apply(B.EARTH_FIELD_NED_G)
    bias = np.radians([0.4, -0.3, 0.5])
    for k in range(12):
        nav.predict(0.02 * k, bias, f_b)
        nav.update_magnetometer(m_b)
        nav.update_pressure(B.P0_PA + B.RHO_KG_M3 * 9.80665 * depth)
    s = nav.state
    assert nav.initialised
    assert s.roll_rad == pytest.approx(roll, abs=1e-9)
    assert s.pitch_rad == pytest.approx(pitch, abs=1e-9)
    assert s.yaw_rad == pytest.approx(yaw, abs=1e-9)
    assert s.depth_m == pytest.approx(depth, abs=1e-9)
    assert np.allclose(nav.ekf.bg, bias, atol=1e-12)          # gyro bias from the rest mean
    assert np.allclose(s.body_rate_rad_s, 0.0, atol=1e-12)
    assert np.allclose(s.velocity_ned_m_s, 0.0, atol=1e-12)


def test_declination_shifts_heading():
    dec = 12.0
    nav = Navigator(NavConfig(mag_declination_deg=dec, frozen_s=0.0))
    field = Rotation.from_euler("z", math.radians(dec)).apply(B.EARTH_FIELD_NED_G)  # true north rotated
    yaw = math.radians(40.0)
    r = Rotation.from_euler("z", yaw)
    for k in range(12):
        nav.predict(0.02 * k, (0.0, 0.0, 0.0), r.inv().apply([0, 0, -9.80665]))
        nav.update_magnetometer(r.inv().apply(field))
        nav.update_pressure(101325.0)
    assert nav.state.yaw_rad == pytest.approx(yaw, abs=1e-9)


def _random_ekf(seed=0):
    rng = np.random.default_rng(seed)
    e = ErrorStateEKF(1e-4, 3e-3, 2e-5, 1e-4)
    M = rng.normal(size=(15, 15))
    P = M @ M.T * 1e-3 + np.eye(15) * 1e-4
    q = quat_from_euler(*rng.uniform(-0.5, 0.5, 2), rng.uniform(-3, 3))
    e.set_state(rng.normal(size=3), rng.normal(size=3), q, rng.normal(size=3) * 1e-3, rng.normal(size=3) * 1e-2, P)
    return e, rng


def _perturbed(e, dx):
    e2 = ErrorStateEKF(1e-4, 3e-3, 2e-5, 1e-4)
    e2.set_state(e.p, e.v, e.q, e.bg, e.ba, e.P)
    e2.inject(list(dx))
    return e2


def test_heading_jacobian_matches_finite_difference():
    e, rng = _random_ekf(1)
    yaw0, h = e.heading_model()
    h = h.copy()
    for _ in range(5):
        dx = rng.normal(size=15) * 1e-6
        yaw1, _ = _perturbed(e, dx).heading_model()
        assert wrap_pi(yaw1 - yaw0) == pytest.approx(float(h @ dx), rel=1e-4, abs=1e-12)


def test_dvl_jacobian_matches_finite_difference():
    e, rng = _random_ekf(2)
    vb0, Ht = e.body_velocity_model()
    H = Ht.T.copy()
    for _ in range(5):
        dx = rng.normal(size=15) * 1e-6
        vb1 = np.array(_perturbed(e, dx).body_velocity())
        assert np.allclose(vb1 - np.array(vb0), H @ dx, rtol=1e-4, atol=1e-12)


def _transition_fd(e, dt, gyro, accel):
    """Numerical F: propagate nominal and perturbed states, difference in error coordinates."""
    def prop(x):
        x.predict(dt, *gyro, *accel)
        return x
    base = prop(_perturbed(e, np.zeros(15)))
    F = np.zeros((15, 15))
    eps = 1e-7
    for j in range(15):
        dx = np.zeros(15)
        dx[j] = eps
        pj = prop(_perturbed(e, dx))
        col = np.zeros(15)
        col[0:3] = np.subtract(pj.p, base.p)
        col[3:6] = np.subtract(pj.v, base.v)
        rb = Rotation.from_quat(np.r_[base.q[1:], base.q[0]])
        rp = Rotation.from_quat(np.r_[pj.q[1:], pj.q[0]])
        col[6:9] = (rb.inv() * rp).as_rotvec()
        col[9:12] = np.subtract(pj.bg, base.bg)
        col[12:15] = np.subtract(pj.ba, base.ba)
        F[:, j] = col / eps
    return F


def test_predict_transition_matches_numerical_jacobian():
    e, _ = _random_ekf(3)
    dt, gyro, accel = 0.02, (0.1, -0.2, 0.3), (0.5, -0.4, -9.6)
    F_num = _transition_fd(e, dt, gyro, accel)
    e.predict(dt, *gyro, *accel)
    # F = I + Fc dt (+ the dt^2/2 position terms); what is left out is O(dt^2 |w|)
    assert np.allclose(e._F, F_num, atol=dt * dt * 0.5)
    assert not np.allclose(np.eye(15), F_num, atol=dt * dt * 0.5)


def test_gating_statistic_is_independent_nis_and_rejects_outliers():
    e, _ = _random_ekf(4)
    P0 = e.P.copy()
    _, h = e.heading_model()
    h = h.copy()
    r = math.radians(0.3) ** 2
    y = 0.01
    assert e.fuse_scalar(y, h, r, gate_nis=25.0)
    assert e.nis == pytest.approx(y * y / (h @ P0 @ h + r), rel=1e-12)
    # Joseph covariance equals the textbook product, is symmetric and positive definite
    k = P0 @ h / (h @ P0 @ h + r)
    IKH = np.eye(15) - np.outer(k, h)
    assert np.allclose(e.P, IKH @ P0 @ IKH.T + r * np.outer(k, k), atol=1e-15)
    assert np.allclose(e.P, e.P.T, atol=1e-16)
    assert np.linalg.eigvalsh(e.P).min() > 0
    # an outlier beyond the gate leaves state and covariance untouched
    P1, q1, p1 = e.P.copy(), e.q, list(e.p)
    s = h @ P1 @ h + r
    assert not e.fuse_scalar(6.0 * math.sqrt(s), h, r, gate_nis=25.0)
    assert e.nis == pytest.approx(36.0, rel=1e-9)
    assert np.array_equal(e.P, P1) and e.q == q1 and e.p == p1


def test_vector_gate_matches_independent_mahalanobis():
    e, rng = _random_ekf(5)
    P0 = e.P.copy()
    _, Ht = e.body_velocity_model()
    H = Ht.T.copy()
    R = np.diag([1e-4, 2e-4, 3e-4])
    y = tuple(rng.normal(size=3) * 0.01)
    e.fuse(y, Ht, R, gate_nis=1e9)
    S = H @ P0 @ H.T + R
    assert e.nis == pytest.approx(float(np.array(y) @ np.linalg.solve(S, np.array(y))), rel=1e-10)


def test_wrap_and_rotation_helpers():
    assert wrap_pi(math.pi) == pytest.approx(math.pi)
    assert wrap_pi(-math.pi) == pytest.approx(math.pi)          # (-pi, pi]
    assert wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_pi(-7.0) == pytest.approx(-7.0 + 2 * math.pi)
    for rpy in [(0.1, -0.2, 3.0), (-0.5, 0.4, -2.9), (0.0, 0.0, math.pi)]:
        q = quat_from_euler(*rpy)
        ref = Rotation.from_euler("ZYX", rpy[::-1]).as_matrix().ravel()
        assert np.allclose(quat_to_dcm(*q), ref, atol=1e-14)
        assert np.allclose(euler_from_dcm(quat_to_dcm(*q))[:2], rpy[:2], atol=1e-12)
    # tilt compensation: field seen by a tilted body at heading 200 deg gives 200 deg
    r = Rotation.from_euler("ZYX", [math.radians(-160.0), 0.3, -0.25])
    hdg, _ = tilt_compensated_heading(-0.25, 0.3, *r.inv().apply(B.EARTH_FIELD_NED_G))
    assert wrap_pi(hdg - math.radians(-160.0)) == pytest.approx(0.0, abs=1e-12)


def test_heading_across_pi_is_angle_safe():
    """Southward legs put the heading on the +-pi seam: no spurious residuals or rejections."""
    rng = np.random.default_rng(7)
    prof = B.lawnmower_profile(0.02, B.KNOT_M_S, leg_m=1e4, spacing_m=8.0, distance_m=20.0, depth_m=2.0,
                               yaw0_rad=math.pi, roll_amp_deg=0.0, pitch_amp_deg=0.0)
    truth = B.make_truth(*prof, B.SensorNoise(), rng)
    res = B.run_navigator(truth)
    h = res.navigator.health
    assert h.mag.rejected == 0 and h.mag.fused > 1000
    err = np.array([wrap_pi(a) for a in res.yaw[50:] - truth.yaw[50:]])
    assert np.degrees(np.abs(err).max()) < 0.5
    # measured headings really crossed the seam
    yaw_meas = [tilt_compensated_heading(0.0, 0.0, *m)[0] for m in truth.mag[::50]]
    assert min(yaw_meas) < -3.0 and max(yaw_meas) > 3.0


def test_compass_jacobian_matches_finite_difference():
    """Heading tilt-compensated with the *estimated* tilt, as a function of the true attitude."""
    from autopilot.navigation.navigator import _level_field
    m_n = np.array([0.2, 0.03, 0.45])
    for seed in range(3):
        e, rng = _random_ekf(10 + seed)
        roll, pitch, yaw = euler_from_dcm(e.R)

        def heading_of(dx, e=e, roll=roll, pitch=pitch):
            r_true = np.array(_perturbed(e, dx).R).reshape(3, 3)
            return tilt_compensated_heading(roll, pitch, *(r_true.T @ m_n))[0]

        z0 = heading_of(np.zeros(15))
        assert wrap_pi(z0 + math.atan2(m_n[1], m_n[0]) - yaw) == pytest.approx(0.0, abs=1e-12)
        ml = _level_field(roll, pitch, np.array(e.R).reshape(3, 3).T @ m_n)
        pred, h = e.compass_model(roll, pitch, *ml)
        h = h.copy()
        assert pred == pytest.approx(yaw)
        for _ in range(4):
            dx = np.zeros(15)
            dx[6:9] = rng.normal(size=3) * 1e-6
            assert wrap_pi(heading_of(dx) - z0) == pytest.approx(float(h @ dx), rel=1e-4, abs=1e-12)
        # the tilt leak is real and large (tan(inclination) ~ 2.2): a yaw-only row would miss it
        assert np.hypot(h[6], h[7]) > 1.0
