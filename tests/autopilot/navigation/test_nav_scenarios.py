"""Navigation behaviour on synthetic truth: consistency, dropouts, stuck compass, surfacing, health."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav
from scipy.stats import chi2

from autopilot.mathutil import wrap_pi
from autopilot.navigation import NavConfig, Navigator, ekf_status_report_fields, sys_status_sensor_bits
from autopilot.navigation.navigator import _level_field
from tools.bench import nav as B


def _survey(seed, seconds, depth_m=3.0, leg_m=12.0, spacing_m=6.0, noise=None, **kw):
    rng = np.random.default_rng(seed)
    prof = B.lawnmower_profile(0.02, B.KNOT_M_S, leg_m, spacing_m, (seconds - 14.0) * B.KNOT_M_S, depth_m,
                               yaw0_rad=rng.uniform(-math.pi, math.pi), **kw)
    return B.make_truth(*prof, noise or B.SensorNoise(), rng)


def _errors(truth, res, ks):
    """Error state truth - estimate, computed here from truth (not by the filter)."""
    dth = B.attitude_error_body(truth.q[ks], res.q[ks])
    ba = np.broadcast_to(truth.ba, (len(ks), 3))
    return np.concatenate([truth.p[ks] - res.p[ks], truth.v[ks] - res.v[ks], dth,
                           truth.bg[ks] - res.bg[ks], ba - res.ba[ks]], axis=1)


def test_nees_inside_95pct_band_over_monte_carlo():
    runs, n = 8, 15
    cfg = NavConfig(gyro_bias_init_sd=math.radians(0.05) / math.sqrt(10))   # the rest-mean's true error
    nees = []
    for m in range(runs):
        rng = np.random.default_rng(100 + m)
        noise = B.SensorNoise(accel_bias_sd=cfg.accel_bias_init_sd)         # truth drawn from the prior
        prof = B.lawnmower_profile(0.02, B.KNOT_M_S, 12.0, 6.0, 46.0 * B.KNOT_M_S, 3.0,
                                   yaw0_rad=rng.uniform(-math.pi, math.pi))
        p0 = (rng.normal(0, cfg.pos_init_sd), rng.normal(0, cfg.pos_init_sd), 0.2)
        truth = B.make_truth(*prof, noise, rng, p0=p0)
        res = B.run_navigator(truth, cfg, cov_every=25)
        ks = res.p_steps
        e = _errors(truth, res, ks)
        nees.append(np.einsum("ki,kij,kj->k", e, np.linalg.inv(res.P), e))
    t = truth.t[ks]
    anees = np.mean(nees, axis=0)[t > 5.0]
    lo, hi = chi2.ppf(0.025, runs * n) / runs, chi2.ppf(0.975, runs * n) / runs
    inside = np.mean((anees > lo) & (anees < hi))
    assert inside >= 0.85, (inside, anees.round(1))
    assert 0.8 * n < anees.mean() < 1.25 * n, anees.mean()


def test_dvl_dropout_grows_position_variance_and_recovers():
    truth = _survey(11, 170.0, depth_m=5.0, leg_m=20.0, spacing_m=8.0)
    t = truth.t
    lost = (t > 50.0) & (t < 110.0)
    truth.dvl_lock[lost] = False
    res = B.run_navigator(truth, health_every=50)
    hs = {round(h.time_s, 2): h for h in res.health}
    before, end_lost, after = hs[50.0], hs[109.0], hs[160.0]
    assert before.dvl.healthy and not end_lost.dvl.healthy and after.dvl.healthy
    assert not end_lost.dvl_bottom_lock
    assert end_lost.pos_horiz_sd_m > 2.0 * before.pos_horiz_sd_m
    assert end_lost.vel_sd_m_s > 5.0 * before.vel_sd_m_s
    # dead reckoning flagged in EKF_STATUS_REPORT while the DVL is lost
    assert ekf_status_report_fields(end_lost)["flags"] & mav.ESTIMATOR_CONST_POS_MODE
    assert not ekf_status_report_fields(after)["flags"] & mav.ESTIMATOR_CONST_POS_MODE
    # recovery: velocity variance and error back down; position variance stops growing.
    # (Without DVL the velocity is pure inertial and drifts ~m/s per minute: a
    # vehicle-model velocity aid would bound it; not in this filter.)
    assert after.vel_sd_m_s < 0.2 * end_lost.vel_sd_m_s and after.vel_sd_m_s < 0.02
    k_after = int(160.0 / 0.02)
    assert np.linalg.norm(res.v[k_after] - truth.v[k_after]) < 0.02
    growth_lost = (end_lost.pos_horiz_sd_m - before.pos_horiz_sd_m) / 59.0
    t_end = max(hs)
    growth_after = (hs[t_end].pos_horiz_sd_m - hs[130.0].pos_horiz_sd_m) / (t_end - 130.0)
    assert growth_after < 0.1 * growth_lost
    # the error stayed inside what the filter claimed (3 sigma, horizontal)
    k = int(109.0 / 0.02)
    assert np.linalg.norm(res.p[k, :2] - truth.p[k, :2]) < 3.0 * end_lost.pos_horiz_sd_m


def _stuck_after(truth, t_stuck):
    k0 = int(round(t_stuck / 0.02))
    truth.mag[k0:] = truth.mag[k0]
    return k0


def test_stuck_compass_flagged_by_frozen_detector_within_1s():
    truth = _survey(12, 60.0)
    k0 = _stuck_after(truth, 30.0)
    res = B.run_navigator(truth, health_every=5)
    after = [h for h in res.health if h.time_s >= 30.0 + 1.0][0]
    assert after.mag.frozen and not after.mag.healthy
    fused_at_1s = after.mag.fused
    assert res.navigator.health.mag.fused == fused_at_1s            # nothing fused after that
    assert res.navigator.health.preprocess["mag"]["frozen"] > 1000
    bits = sys_status_sensor_bits(after)
    assert bits[0] & mav.MAV_SYS_STATUS_SENSOR_3D_MAG and not bits[2] & mav.MAV_SYS_STATUS_SENSOR_3D_MAG
    assert truth.t[k0] == pytest.approx(30.0)


def test_stuck_compass_while_turning_rejected_by_gate_within_1s():
    """Frozen detection off: the innovation gate alone must catch it (a turn makes it wrong)."""
    rng = np.random.default_rng(13)
    prof = B.lawnmower_profile(0.02, B.KNOT_M_S, 10.0, 4.0, 30.0, 2.0, yaw0_rad=0.3)
    truth = B.make_truth(*prof, B.SensorNoise(), rng)
    # the first turn starts after the 10 m leg: ~2 s rest + 5 s of ramp + the rest of the leg
    yaw_rate = np.gradient(np.unwrap(truth.yaw), truth.t)
    k_turn = int(np.argmax(np.abs(yaw_rate) > 0.1))
    t_stuck = truth.t[k_turn]
    _stuck_after(truth, t_stuck)
    res = B.run_navigator(truth, NavConfig(frozen_s=0.0), health_every=5)
    h1 = [h for h in res.health if h.time_s >= t_stuck + 1.0][0]
    assert not h1.mag.healthy and h1.mag.rejected >= 5 and h1.mag.test_ratio > 1.0
    # gated out, the heading stays on the gyro: error small at the end
    err = abs(wrap_pi(res.yaw[-1] - truth.yaw[-1]))
    assert math.degrees(err) < 2.0
    assert np.ptp(np.unwrap(truth.yaw)[k_turn:]) > math.radians(90)   # it really turned


def _surfacing(noise, distance_m, hold_s, seed):
    rng = np.random.default_rng(seed)
    prof = B.lawnmower_profile(0.02, B.KNOT_M_S, 1e4, 10.0, distance_m, 4.0, surface_at_end=True,
                               surface_hold_s=hold_s)
    truth = B.make_truth(*prof, noise, rng, gps_every=50)
    res = B.run_navigator(truth)
    surf = np.flatnonzero(truth.gps_mask & (truth.t > 60.0))
    assert len(surf) > 10, "no GPS at the end"
    k = surf[0] - 1
    drift_before = np.linalg.norm(res.p[k, :2] - truth.p[k, :2])
    drift_end = np.linalg.norm(res.p[-1, :2] - truth.p[-1, :2])
    return res.navigator, drift_before, drift_end


def test_surfacing_with_gps_fuses_small_drift_away():
    """A 2 % DVL scale error (unmodelled) builds ~3 m along a 150 m leg; a minute of fixes removes most."""
    nav, before, end = _surfacing(B.SensorNoise(dvl_scale_bias=0.02), 150.0, 60.0, 14)
    assert before > 2.0
    assert end < 0.5 * before
    assert nav.gps_realigns == 0 and nav.health.gps.fused >= 50 and nav.health.gps.healthy


def test_surfacing_with_gps_realigns_large_drift():
    """A 4.5 deg compass bias builds ~15 m over 200 m: beyond the gate, so the fixes realign position."""
    nav, before, end = _surfacing(B.SensorNoise(mag_bias_deg=4.5), 200.0, 15.0, 15)
    assert before > 10.0
    assert end < 3.0
    assert nav.gps_realigns >= 1 and nav.health.gps.rejected >= nav.config.gps_reset_n


def test_gps_realigns_after_persistent_rejection():
    nav = Navigator(NavConfig(frozen_s=0.0, frozen_baro_s=0.0))
    nav.set_origin(59.9, 10.7)
    for k in range(12):
        nav.predict(0.02 * k, (0, 0, 0), (0, 0, -9.80665))
        nav.update_magnetometer(B.EARTH_FIELD_NED_G)
        nav.update_pressure(101325.0)
    lat, lon, _ = nav.ned_to_geodetic(300.0, -200.0)   # 360 m away from the estimate
    results = [nav.update_gps(lat, lon, 2.0) for _ in range(5)]
    assert results[:4] == [False] * 4 and results[4] is True
    assert nav.gps_realigns == 1
    assert nav.state.position_ned_m[0] == pytest.approx(300.0, abs=1e-6)
    assert nav.state.position_ned_m[1] == pytest.approx(-200.0, abs=1e-6)
    assert nav.health.pos_horiz_sd_m == pytest.approx(2.0 * math.sqrt(2.0), rel=1e-6)


def test_first_gps_fix_sets_origin_keeping_local_position():
    nav = Navigator(NavConfig(frozen_s=0.0, frozen_baro_s=0.0))
    for k in range(12):
        nav.predict(0.02 * k, (0, 0, 0), (0, 0, -9.80665))
        nav.update_magnetometer(B.EARTH_FIELD_NED_G)
        nav.update_pressure(101325.0)
    assert nav.origin is None
    nav.update_gps(43.0, 5.0, 1.0)
    assert nav.origin is not None
    assert nav.geodetic_to_ned(43.0, 5.0)[:2] == pytest.approx((0.0, 0.0), abs=1e-6)


def test_first_fix_error_averages_out_at_the_surface():
    """The origin is one noisy fix; the estimate must know that and average the next fixes in.

    With the first fix held as accurate as NAV_POS_INIT_SD (0.1 m), its 2-3 m error stayed for
    minutes (the lawnmower's nav error was 2.4 m); with its own variance, 20 s of 5 Hz fixes at
    2.1 m per axis bring the estimate to within 2.1 / sqrt(100) ~ 0.2 m of the truth.
    """
    rng = np.random.default_rng(3)
    nav = Navigator(NavConfig(frozen_s=0.0, frozen_baro_s=0.0))
    for k in range(12):
        nav.predict(0.02 * k, (0, 0, 0), (0, 0, -9.80665))
        nav.update_magnetometer(B.EARTH_FIELD_NED_G)
        nav.update_pressure(101325.0)
    truth_lat, truth_lon = 63.44, 10.40
    frame_err = []
    t = 12 * 0.02
    for k in range(100):                                      # 20 s at 5 Hz, at rest
        for _ in range(10):
            t += 0.02
            nav.predict(t, (0, 0, 0), (0, 0, -9.80665))
            nav.update_magnetometer(B.EARTH_FIELD_NED_G)
            nav.update_pressure(101325.0)
            nav.update_dvl((0.0, 0.0, 0.0), 0.005 ** 2, True)           # the DVL holds the velocity
        dn, de = rng.normal(0.0, 2.1, 2) + ((2.5, -2.0) if k == 0 else (0.0, 0.0))   # a bad first fix
        lat = truth_lat + math.degrees(dn / 6371000.0)
        lon = truth_lon + math.degrees(de / (6371000.0 * math.cos(math.radians(truth_lat))))
        nav.update_gps(lat, lon, 2.1)
        if k == 0:
            assert nav.health.pos_horiz_sd_m == pytest.approx(2.1 * math.sqrt(2.0), rel=1e-6)
        n, e, _ = nav.geodetic_to_ned(truth_lat, truth_lon)
        frame_err.append(math.hypot(nav.state.position_ned_m[0] - n, nav.state.position_ned_m[1] - e))
    assert frame_err[0] > 2.5                                  # the first fix's error, at first
    assert frame_err[-1] < 0.6, frame_err[-1]
    assert nav.gps_realigns == 0


def _steady_nav():
    truth = _survey(15, 40.0)
    res = B.run_navigator(truth)
    return res.navigator, truth


def test_health_mapping_and_good_to_control():
    nav0 = Navigator()
    h0 = nav0.health
    assert not h0.initialised and not h0.good_to_control
    assert ekf_status_report_fields(h0)["flags"] == 0
    nav, truth = _steady_nav()
    h = nav.health
    assert h.good_to_control
    f = ekf_status_report_fields(h, nav.config)
    for flag in (mav.ESTIMATOR_ATTITUDE, mav.ESTIMATOR_VELOCITY_HORIZ, mav.ESTIMATOR_VELOCITY_VERT,
                 mav.ESTIMATOR_POS_HORIZ_REL, mav.ESTIMATOR_POS_HORIZ_ABS, mav.ESTIMATOR_POS_VERT_ABS):
        assert f["flags"] & flag, flag
    assert not f["flags"] & (mav.ESTIMATOR_CONST_POS_MODE | mav.ESTIMATOR_GPS_GLITCH | mav.ESTIMATOR_ACCEL_ERROR)
    assert 0.0 <= f["compass_variance"] < 0.8 and 0.0 <= f["velocity_variance"] < 0.8
    assert set(f) >= {"flags", "velocity_variance", "pos_horiz_variance", "pos_vert_variance",
                      "compass_variance", "terrain_alt_variance"}
    present, enabled, healthy = sys_status_sensor_bits(h)
    for bit in (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO, mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
                mav.MAV_SYS_STATUS_SENSOR_3D_MAG, mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
                mav.MAV_SYS_STATUS_AHRS):
        assert present & bit and enabled & bit and healthy & bit
    assert all(isinstance(x, int) for x in (present, enabled, healthy, f["flags"]))
    # compass 10 deg off and DVL 0.5 m/s off at once (both below the preprocessing jump
    # limits, so the innovation gates judge them): both test ratios over FS_THRESH => not good
    k = len(truth.t) - 1
    m = np.array(truth.mag[k])
    c, s = math.cos(math.radians(10)), math.sin(math.radians(10))
    m_bad = (c * m[0] - s * m[1], s * m[0] + c * m[1], m[2])
    assert not nav.update_magnetometer(m_bad)
    v_bad = np.array(truth.dvl[k]) + (0.5, 0.3, 0.0)
    assert not nav.update_dvl(tuple(v_bad), 1e-5, True)
    hb = nav.health
    assert hb.mag.test_ratio > 1.0 and hb.dvl.test_ratio > 1.0 and not hb.good_to_control
    fb = ekf_status_report_fields(hb, nav.config)
    assert fb["compass_variance"] > 1.0 and fb["velocity_variance"] > 1.0
    # good again once consistent data return
    assert nav.update_magnetometer(truth.mag[k]) and nav.update_dvl(truth.dvl[k], 1e-5, True)
    assert nav.health.good_to_control


def test_independent_nis_of_compass_update():
    """The reported test ratio equals sqrt(NIS/gate) computed here from the prior P and geometry."""
    nav, truth = _steady_nav()
    ekf = nav.ekf
    P0 = ekf.P.copy()
    k = len(truth.t) - 1
    m = truth.mag[k]
    roll = math.atan2(ekf.R[7], ekf.R[8])
    pitch = -math.asin(ekf.R[6])
    ml = _level_field(roll, pitch, m)
    yaw_pred = math.atan2(ekf.R[3], ekf.R[0])
    y = wrap_pi(math.atan2(-ml[1], ml[0]) - yaw_pred)
    # the compass row, rebuilt from the formula in docs/NAVIGATION.md
    hm2 = ml[0] ** 2 + ml[1] ** 2
    a, b = -ml[2] * ml[0] / hm2, -ml[2] * ml[1] / hm2
    T = np.array([[math.cos(pitch), math.sin(pitch) * math.sin(roll), math.sin(pitch) * math.cos(roll)],
                  [0.0, math.cos(roll), -math.sin(roll)],
                  [-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll)]])
    h = np.zeros(15)
    h[6:9] = np.array([a, b, 1.0]) @ T
    S = h @ P0 @ h + math.radians(nav.config.mag_heading_sd_deg) ** 2
    nav.update_magnetometer(m)
    gate = chi2.ppf(chi2.cdf(nav.config.gate_mag_sigma ** 2, 1), 1)
    assert nav.health.mag.test_ratio == pytest.approx(math.sqrt(y * y / S / gate), rel=1e-9)
