"""RLS / extended LS / fusion (seed 001 eqs. 24-36, 44-45): algebra checked against batch solutions."""

from __future__ import annotations

import numpy as np
import pytest

from autopilot.adaptive.batch import arx_regression, fit_fused_arx
from autopilot.adaptive.rls import ArmaxEstimator, RecursiveLeastSquares, fuse_regressions

A1, A2, B1 = -1.5, 0.7, 0.5     # a stable second-order test model, y_k = 1.5 y_k-1 - 0.7 y_k-2 + 0.5 u_k-1-d


def arx_data(n, delay=2, noise=0.0, b1=lambda k: B1, seed=0, c1=0.0):
    rng = np.random.default_rng(seed)
    u = rng.choice([-1.0, 1.0], size=n)
    e = rng.normal(0.0, noise, size=n) if noise else np.zeros(n)
    y = np.zeros(n)
    for k in range(n):
        y1 = y[k - 1] if k >= 1 else 0.0
        y2 = y[k - 2] if k >= 2 else 0.0
        uk = u[k - 1 - delay] if k - 1 - delay >= 0 else 0.0
        y[k] = -A1 * y1 - A2 * y2 + b1(k) * uk + e[k] + (c1 * e[k - 1] if k else 0.0)
    return y, u


def run_estimator(est, y, u):
    for k in range(len(y)):
        est.push(y[k], u[k - 1] if k else 0.0)
    return est.theta


def test_rls_recovers_known_model_to_1e3_with_lambda_1():
    y, u = arx_data(400, noise=1e-4)
    theta = run_estimator(ArmaxEstimator(2, 1, 2, forgetting=1.0, p0=1e6), y, u)
    assert np.max(np.abs(theta - [A1, A2, B1])) < 1e-3
    # and it is the batch least-squares answer, computed independently
    H, Z = arx_regression(y, u, 2, 1, 2)
    batch, *_ = np.linalg.lstsq(H, Z, rcond=None)
    assert np.max(np.abs(theta - batch)) < 1e-4


def test_forgetting_tracks_a_parameter_step_and_lambda_1_does_not():
    def step(k):
        return B1 if k < 600 else 1.0
    y, u = arx_data(1000, noise=1e-3, b1=step)
    th_f = run_estimator(ArmaxEstimator(2, 1, 2, forgetting=0.95, p0=1e4), y, u)
    th_1 = run_estimator(ArmaxEstimator(2, 1, 2, forgetting=1.0, p0=1e4), y, u)
    assert abs(th_f[2] - 1.0) < 0.01
    assert abs(th_1[2] - 1.0) > 0.1          # plain LS averages the two regimes


def test_dead_zone_freezes_updates_inside_delta():
    rls = RecursiveLeastSquares(2, dead_zone=0.1, p0=10.0, theta0=[1.0, 2.0])
    P0 = rls.P.copy()
    rng = np.random.default_rng(1)
    for _ in range(200):
        phi = rng.normal(size=2)
        rls.update(phi, phi @ [1.0, 2.0] + rng.uniform(-0.09, 0.09))
    assert np.array_equal(rls.theta, [1.0, 2.0]) and np.array_equal(rls.P, P0)
    assert rls.n_frozen == 200 and rls.n_updates == 0
    rls.update([1.0, 0.0], 1.5)               # error 0.5 > Delta: it must learn
    assert rls.n_updates == 1 and rls.theta[0] > 1.0


def test_covariance_reset_on_trace_max():
    # forgetting with a regressor that never excites the second direction winds P up
    rls = RecursiveLeastSquares(2, forgetting=0.9, p0=1.0, trace_max=100.0)
    for _ in range(60):
        rls.update([1.0, 0.0], 1.0)
    assert rls.n_resets >= 1 and rls.last_reset_reason == "trace_max"
    assert rls.trace() <= 100.0


def test_covariance_reset_on_trace_min_and_period():
    rng = np.random.default_rng(2)
    rls = RecursiveLeastSquares(2, forgetting=1.0, p0=10.0, trace_min=0.05)
    for _ in range(500):
        rls.update(rng.normal(size=2), 0.0)
    assert rls.n_resets >= 1 and rls.last_reset_reason == "trace_min"
    per = RecursiveLeastSquares(2, p0=10.0, reset_period=10)
    for _ in range(30):
        per.update(rng.normal(size=2), 1.0)
    assert per.n_resets == 3 and per.last_reset_reason == "period"
    assert np.allclose(per.P, 10.0 * np.eye(2))        # the 30th update has just reset it
    per.update(rng.normal(size=2), 1.0)
    assert per.n_resets == 3 and per.trace() < 20.0


def test_reset_value_must_lie_inside_the_triggers():
    with pytest.raises(ValueError):
        RecursiveLeastSquares(2, p0=100.0, trace_max=100.0)


def test_extended_ls_estimates_the_noise_model():
    # ARMAX data, C = 1 + 0.8 q^-1: ELS (eq. 29) identifies c1 and is less biased than ARX
    y, u = arx_data(6000, noise=0.05, c1=0.8, seed=4)
    els = ArmaxEstimator(2, 1, 2, nc=1, forgetting=1.0, p0=1e4)
    th = run_estimator(els, y, u)
    arx = run_estimator(ArmaxEstimator(2, 1, 2, forgetting=1.0, p0=1e4), y, u)
    assert abs(th[3] - 0.8) < 0.1
    err_els = np.max(np.abs(th[:3] - [A1, A2, B1]))
    err_arx = np.max(np.abs(arx - [A1, A2, B1]))
    assert err_els < 0.02 and err_els < err_arx


def test_centralized_fusion_matches_the_normal_equations():
    y, u = arx_data(300, noise=0.0, seed=5)
    rng = np.random.default_rng(6)
    y1 = y + rng.normal(0, 0.02, len(y))
    y2 = y + rng.normal(0, 0.05, len(y))
    H1, Z1 = arx_regression(y1, u, 2, 1, 2)
    H2, Z2 = arx_regression(y2, u, 2, 1, 2)
    expect = np.linalg.solve(H1.T @ H1 + H2.T @ H2, H1.T @ Z1 + H2.T @ Z2)     # eq. 36 by hand
    assert np.allclose(fuse_regressions([(H1, Z1), (H2, Z2)]), expect, atol=1e-10)
    w = [1 / 0.02, 1 / 0.05]
    expect_w = np.linalg.solve(w[0] ** 2 * H1.T @ H1 + w[1] ** 2 * H2.T @ H2,
                               w[0] ** 2 * H1.T @ Z1 + w[1] ** 2 * H2.T @ Z2)
    assert np.allclose(fuse_regressions([(H1, Z1), (H2, Z2)], w), expect_w, atol=1e-10)
    # the recursive two-sensor estimator converges to the same batch answer
    est = ArmaxEstimator(2, 1, 2, n_sensors=2, forgetting=1.0, p0=1e8)
    for k in range(len(y)):
        est.push([y1[k], y2[k]], u[k - 1] if k else 0.0)
    batch = fit_fused_arx([y1, y2], u, 2, 0.5)
    assert np.allclose(est.theta, [batch.coeffs[c] for c in ("a1", "a2", "b1")], atol=1e-4)


def test_rls_refuses_bad_input():
    rls = RecursiveLeastSquares(2)
    with pytest.raises(ValueError):
        rls.update([1.0, float("nan")], 0.0)
    with pytest.raises(ValueError):
        rls.update([1.0, 2.0, 3.0], 0.0)
    with pytest.raises(ValueError):
        RecursiveLeastSquares(2, forgetting=1.5)
