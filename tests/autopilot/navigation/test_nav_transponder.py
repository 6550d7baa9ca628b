"""The homing transponder in the EKF (Navigator.update_transponder): a range-bearing measurement update
against the transponder's known position. Over a 400 m transect whose dead reckoning drifts (a compass
that reads 1.5 deg off, as an uncompensated hard iron would), the fixes bound the drift; a fix never
moves the estimate the wrong way; bad fixes are refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.mathutil import wrap_pi
from autopilot.navigation import Navigator
from autopilot.navigation.navigator import transponder_model
from tools.bench import nav as B

TRANSPONDER = (0.0, 0.0, 2.0)
RANGE_SD, BEARING_SD = 0.3, math.radians(0.5)


def _transect(seed: int):
    rng = np.random.default_rng(seed)
    prof = B.lawnmower_profile(0.02, B.KNOT_M_S, 400.0, 10.0, 400.0, 15.0, yaw0_rad=0.0)
    c, s = math.cos(math.radians(1.5)), math.sin(math.radians(1.5))     # the field 1.5 deg east of the model's
    f = B.EARTH_FIELD_NED_G
    field = (c * f[0] - s * f[1], s * f[0] + c * f[1], f[2])
    return B.make_truth(*prof, B.SensorNoise(), rng, earth_field=field), rng


def _fixes(truth, rng, every_s: float = 2.0):
    """A hook that fuses a noisy fix every ``every_s`` (taken at the last predicted sample: age 0)."""
    every = int(round(every_s / 0.02))
    fused = []

    def hook(k, nav: Navigator):
        if k == 0 or k % every or not nav.initialised:
            return
        p = truth.p[k - 1]
        d = [TRANSPONDER[i] - p[i] for i in range(3)]
        r = math.sqrt(sum(x * x for x in d)) + RANGE_SD * rng.standard_normal()
        b = math.atan2(d[1], d[0]) + BEARING_SD * rng.standard_normal()
        fused.append(nav.update_transponder(r, b, 0.0, TRANSPONDER, RANGE_SD, BEARING_SD))

    return hook, fused


def test_transponder_fixes_bound_the_dead_reckoning_drift_over_a_transect():
    truth, rng = _transect(1)
    dead = B.run_navigator(truth)
    hook, fused = _fixes(truth, rng)
    homed = B.run_navigator(truth, hooks=hook)
    far = np.hypot(truth.p[:, 0], truth.p[:, 1]) > 100.0
    err_dead = np.hypot(*(dead.p[:, :2] - truth.p[:, :2]).T)
    err_homed = np.hypot(*(homed.p[:, :2] - truth.p[:, :2]).T)
    assert truth.p[-1, 0] > 390.0 and err_dead[-1] > 6.0          # dead reckoning drifted metres over 400 m
    # measured (seeds 1-3): dead reckoning 10.4-10.5 m at 400 m, homed 2.9-3.1 m (docs/EXPERIMENTS.md)
    assert err_homed[far].max() < 4.0 and err_homed[-1] < 0.4 * err_dead[-1]
    assert sum(fused) > 0.9 * len(fused) > 300                      # nearly every fix passed the gate


def _navigator_at(north_m: float, east_m: float = 0.0, var_m2: float = 1.0) -> Navigator:
    """An initialised navigator (a short run of synthetic truth) placed at (north, east) with ``var_m2``."""
    prof = B.lawnmower_profile(0.02, B.KNOT_M_S, 5.0, 4.0, 2.0, 10.0, yaw0_rad=0.0)
    nav = B.run_navigator(B.make_truth(*prof, B.SensorNoise(), np.random.default_rng(5))).navigator
    nav.ekf.reset_position_horizontal(north_m, east_m, var_m2)
    return nav


def _fix_from(p_ne, depth_m):
    d = (TRANSPONDER[0] - p_ne[0], TRANSPONDER[1] - p_ne[1], TRANSPONDER[2] - depth_m)
    return math.sqrt(sum(x * x for x in d)), math.atan2(d[1], d[0])


def test_one_fix_pulls_the_estimate_to_where_the_range_and_bearing_say():
    truth_ne = (200.0, 0.0)
    nav = _navigator_at(192.0, 6.0, var_m2=100.0)                   # 10 m off, and it knows it is unsure
    r, b = _fix_from(truth_ne, nav.ekf.p[2])
    before = math.hypot(nav.ekf.p[0] - truth_ne[0], nav.ekf.p[1] - truth_ne[1])
    assert nav.update_transponder(r, b, 0.0, TRANSPONDER, RANGE_SD, BEARING_SD)
    after = math.hypot(nav.ekf.p[0] - truth_ne[0], nav.ekf.p[1] - truth_ne[1])
    assert before == pytest.approx(10.0) and after < 0.25 * before
    assert nav.transponder_counts["fused"] == 1
    # the fix's age: taken 4 s ago while moving, it is compared with where the vehicle was then
    nav = _navigator_at(200.0, 0.0, var_m2=1.0)
    nav.ekf.v[0] = 0.5
    r, b = _fix_from((198.0, 0.0), nav.ekf.p[2])                    # 4 s ago at 0.5 m/s: 2 m back
    assert nav.update_transponder(r, b, 4.0, TRANSPONDER, RANGE_SD, BEARING_SD)
    assert nav.ekf.p[0] == pytest.approx(200.0, abs=0.3)             # nothing to correct


def test_bad_fixes_are_refused_and_close_to_the_transponder_the_fix_is_not_used():
    nav = _navigator_at(200.0)
    p = tuple(nav.ekf.p)
    assert not nav.update_transponder(math.nan, 0.0, 0.0, TRANSPONDER, RANGE_SD, BEARING_SD)
    assert not nav.update_transponder(100.0, math.inf, 0.0, TRANSPONDER, RANGE_SD, BEARING_SD)
    assert not nav.update_transponder(-5.0, 0.0, 0.0, TRANSPONDER, RANGE_SD, BEARING_SD)
    assert not nav.update_transponder(100.0, 0.0, 60.0, TRANSPONDER, RANGE_SD, BEARING_SD)     # a minute old
    nav.ekf.reset_position_horizontal(1.0, 1.0, 1.0)                                            # over it
    assert not nav.update_transponder(15.0, 0.0, 0.0, TRANSPONDER, RANGE_SD, BEARING_SD)
    nav.ekf.reset_position_horizontal(*p[:2], 1.0)
    # 100 m off in range: far outside the gate, refused, the estimate unchanged
    d = math.hypot(p[0], p[1])
    assert not nav.update_transponder(d + 100.0, math.atan2(-p[1], -p[0]), 0.0, TRANSPONDER, RANGE_SD, BEARING_SD)
    assert nav.ekf.p[0] == pytest.approx(p[0]) and nav.transponder_counts["rejected"] >= 1


def test_the_measurement_jacobian_matches_finite_differences():
    p = np.array([180.0, -75.0, 14.0])
    (r, b), Ht = transponder_model(p, TRANSPONDER)
    assert r == pytest.approx(math.dist(p, TRANSPONDER)) and b == pytest.approx(math.atan2(75.0, -180.0))
    eps = 1e-4
    for i in range(3):
        dp = np.zeros(3)
        dp[i] = eps
        (r1, b1), _ = transponder_model(p + dp, TRANSPONDER)
        (r0, b0), _ = transponder_model(p - dp, TRANSPONDER)
        assert Ht[i, 0] == pytest.approx((r1 - r0) / (2 * eps), abs=1e-7)
        assert Ht[i, 1] == pytest.approx(wrap_pi(b1 - b0) / (2 * eps), abs=1e-7)
    assert not Ht[3:].any()                                         # position only
