"""The predictive PID's two-mode predictor (autopilot/adaptive/twomode.py, autopilot/control/predictive.py).

A plant with two rate modes (fast and slow, as the yaw channel at 1 knot: docs/EXPERIMENTS.md,
predictive-heading) behind a 3 s delay, driven by a known input: the law identifies the two-mode
model from the rate and the inputs it is told of, and its heading predicted one delay ahead then
matches what comes, where the first-order predictor (even with the best first-order fit) cannot.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.adaptive.models import LoopModel
from autopilot.adaptive.twomode import TwoModeRateIdentifier, arx2_from_first_order, arx2_run, arx2_usable
from autopilot.control.base import LoopState
from autopilot.control.predictive import PARAMS, PredictiveConfig, PredictivePid

DT = 0.02
DELAY_S = 3.0
K_FAST, TAU_FAST = 0.02, 1.0      # deg/s per unit, s
K_SLOW, TAU_SLOW = 0.04, 15.0


def two_mode_plant(duration_s, seed=0, hold_s=2.0, u_amp=60.0, rate_bias=0.0):
    """(t, y, rate measured, u) of y' = r_fast + r_slow, each mode driven by u(t - 3 s); u random,
    held hold_s on the 0.5 s grid. Exact hold propagation of both modes."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s / DT))
    n_hold = int(round(hold_s / DT))
    n_del = int(round(DELAY_S / DT))
    u = np.repeat(rng.uniform(-u_amp, u_amp, n // n_hold + 1), n_hold)[:n]
    t = np.arange(n) * DT
    y = np.zeros(n)
    r = np.zeros(n)
    yk = rf = rs = 0.0
    for k in range(n):
        y[k], r[k] = yk, rf + rs
        ud = u[k - n_del] if k >= n_del else 0.0
        pf, ps = math.exp(-DT / TAU_FAST), math.exp(-DT / TAU_SLOW)
        yk += (TAU_FAST * (1 - pf) * rf + K_FAST * (DT - TAU_FAST * (1 - pf)) * ud
               + TAU_SLOW * (1 - ps) * rs + K_SLOW * (DT - TAU_SLOW * (1 - ps)) * ud)
        rf = pf * rf + K_FAST * (1 - pf) * ud
        rs = ps * rs + K_SLOW * (1 - ps) * ud
    return t, y, r + rate_bias, u


def best_first_order(t, r, u):
    """Least-squares first-order rate model r_k = a r_k-1 + b u_k-1-d on the 0.5 s samples."""
    step = int(round(0.5 / DT))
    d = int(round(DELAY_S / 0.5))
    rs = r[::step]
    us = np.array([u[i:i + step].mean() for i in range(0, len(u), step)])
    A = np.column_stack([rs[d:-1], us[:len(rs) - 1 - d]])
    a, b = np.linalg.lstsq(A, rs[d + 1:], rcond=None)[0]
    return b / (1 - a), 0.5 / -math.log(a)


def prediction_errors(law, t, y, r, u, after_s):
    """Predicted y one delay ahead at every grid time after ``after_s`` against the y that came."""
    preds = {}
    for k in range(len(t)):
        law.track(u[k], 0.0, LoopState(y[k], r[k], t[k]), DT)
        tk = round(t[k], 6)
        if tk >= after_s and abs(tk / 0.5 - round(tk / 0.5)) < 1e-6:
            preds[round(tk + DELAY_S, 6)] = law.last_prediction[0]
    index = {round(tk, 6): k for k, tk in enumerate(t)}
    return np.array([p - y[index[tk]] for tk, p in preds.items() if tk in index])


def test_two_mode_predictor_recovers_the_future_where_the_first_order_cannot():
    t, y, r, u = two_mode_plant(400.0)
    K, tau = best_first_order(t, r, u)
    travel = np.ptp(y[t > 250.0])
    two = PredictivePid(LoopModel(K, tau, DELAY_S),
                        PredictiveConfig(wn=0.5, zeta=1.0, two_mode=True, excitation_min=1.0))
    one = PredictivePid(LoopModel(K, tau, DELAY_S), PredictiveConfig(wn=0.5, zeta=1.0))
    e2 = prediction_errors(two, t, y, r, u, 250.0)
    e1 = prediction_errors(one, t, y, r, u, 250.0)
    assert two.using_two_mode and not one.using_two_mode
    assert len(e2) > 250 and len(e1) == len(e2)
    # the two-mode fit is exact for this plant (up to the 50 Hz trapezoid of the rate record)
    assert np.max(np.abs(e2)) < 0.02, np.max(np.abs(e2))
    assert np.max(np.abs(e1)) > 20 * np.max(np.abs(e2)) and np.max(np.abs(e1)) > 0.3
    assert travel > 10.0                                          # the errors are against real motion
    a1, a2 = two.learner.identifier.theta(6)[:2]
    poles = sorted(np.abs(np.roots([1.0, a1, a2])))
    assert poles == pytest.approx([math.exp(-0.5 / TAU_FAST), math.exp(-0.5 / TAU_SLOW)], abs=2e-3)


def test_rate_offset_is_taken_out_against_the_values_own_motion():
    # a gyro offset of 0.1 deg/s (the navigation's bias estimate off): with the offset estimate the
    # predictions stay tight; without, every one is off by the offset integrated over the delay
    t, y, r, u = two_mode_plant(400.0, rate_bias=0.1)
    K, tau = best_first_order(t, r - 0.1, u)
    kw = dict(wn=0.5, zeta=1.0, two_mode=True, excitation_min=1.0)
    fixed = PredictivePid(LoopModel(K, tau, DELAY_S), PredictiveConfig(bias_tc_s=20.0, **kw))
    plain = PredictivePid(LoopModel(K, tau, DELAY_S), PredictiveConfig(**kw))
    e_fixed = prediction_errors(fixed, t, y, r, u, 250.0)
    e_plain = prediction_errors(plain, t, y, r, u, 250.0)
    assert fixed.report()["r_bias"] == pytest.approx(0.1, abs=0.01)
    assert np.sqrt(np.mean(e_fixed ** 2)) < 0.05
    assert np.sqrt(np.mean(e_plain ** 2)) > 3 * np.sqrt(np.mean(e_fixed ** 2))


def test_first_order_in_sample_mean_form_is_exact():
    # the first-order model's mean rates by arx2_from_first_order against an exact hold simulation
    K, tau, T = 0.03, 4.0, 0.5
    th = arx2_from_first_order(K, tau, T)
    assert arx2_usable(th)
    assert sum(th[2:]) / (1 + th[0] + th[1]) == pytest.approx(K)
    rng = np.random.default_rng(1)
    u = rng.uniform(-50, 50, 40)
    a = math.exp(-T / tau)
    r_end, means = 0.0, []
    for uk in u:                         # d = 0: u_k-1 held over the sample ending at k
        means.append((tau * (1 - a) * r_end + K * (T - tau * (1 - a)) * uk) / T)
        r_end = a * r_end + K * (1 - a) * uk
    means = np.array(means)
    # means[i] is rbar_i+1 (u[i] held over its sample); from rbar_2, rbar_1: u_past[j] = u_j (NB = 3, d = 0)
    pred = arx2_run(th, means[1], means[0], list(u), len(u) - 2)
    assert np.allclose(pred, means[2:], atol=1e-12)


def test_unusable_models_are_refused():
    assert not arx2_usable([-2.1, 1.05, 0.01, 0.0, 0.0])          # a pole outside the unit circle
    assert not arx2_usable([-0.9, 0.0, -0.01, 0.0, 0.0])          # negative DC gain
    assert not arx2_usable([float("nan"), 0.0, 0.01, 0.0, 0.0])
    ident = TwoModeRateIdentifier(min_samples=10)
    assert ident.model(6) is None                                 # nothing learned yet


def test_params_declared():
    names = {p.name for p in PARAMS}
    assert {"PP_MODES", "PP_LAMBDA", "PP_MIN_N"} <= names
    assert all(len(p.name) <= 16 for p in PARAMS)


def test_pp_modes_2_brings_the_two_mode_companions():
    from autopilot.control.predictive import TWO_MODE_COMPANIONS
    from autopilot.params import ParamRegistry
    reg = ParamRegistry(PARAMS)
    one = PredictiveConfig.from_params(reg)
    assert not one.two_mode and one.bias_tc_s == 0.0 and not one.smith_integral and one.correction == 0.0
    reg.set("PP_MODES", 2)
    two = PredictiveConfig.from_params(reg)
    assert two.two_mode and (two.bias_tc_s, two.smith_integral, two.correction) == (20.0, True, 1.0)
    assert set(TWO_MODE_COMPANIONS) == {"bias_tc_s", "smith_integral", "correction"}


def closed_loop(law, duration_s, disturbance_units=0.0, step_at_s=200.0, step_deg=20.0):
    """The two-mode plant under ``law`` (heading reference 0, then ``step_deg`` from ``step_at_s``),
    with a constant input disturbance (control units, as a current's yaw moment)."""
    n = int(round(duration_s / DT))
    n_del = int(round(DELAY_S / DT))
    sent = np.zeros(n)
    y = np.zeros(n)
    yk = rf = rs = 0.0
    pf, ps = math.exp(-DT / TAU_FAST), math.exp(-DT / TAU_SLOW)
    for k in range(n):
        t = k * DT
        y[k] = yk
        ref = step_deg if t >= step_at_s else (5.0 if 20.0 <= t < 120.0 and int(t // 10) % 2 else 0.0)
        sent[k] = law.update(ref, LoopState(yk, rf + rs, t), DT)
        ud = (sent[k - n_del] if k >= n_del else 0.0) + disturbance_units
        yk += (TAU_FAST * (1 - pf) * rf + K_FAST * (DT - TAU_FAST * (1 - pf)) * ud
               + TAU_SLOW * (1 - ps) * rs + K_SLOW * (DT - TAU_SLOW * (1 - ps)) * ud)
        rf = pf * rf + K_FAST * (1 - pf) * ud
        rs = ps * rs + K_SLOW * (1 - ps) * ud
    return y, sent


def test_full_law_ends_on_target_against_a_steady_disturbance_and_beats_first_order():
    # what the predictive-heading file turns on (with the default 2 deg integral band), in closed
    # loop against a steady 10-unit input disturbance (a current's moment): the two-mode fit's
    # constant takes it (without it the closed-loop fit put a pole at 1.009 and was refused), and
    # the integral still ends at zero measured error
    t, y, r, u = two_mode_plant(400.0)
    K, tau = best_first_order(t, r, u)
    kw = dict(wn=0.5, zeta=1.3, eta=2.0, excitation_min=1.0)
    full = PredictivePid(LoopModel(K, tau, DELAY_S),
                         PredictiveConfig(two_mode=True, bias_tc_s=20.0, smith_integral=True, correction=1.0,
                                          **kw))
    plain = PredictivePid(LoopModel(K, tau, DELAY_S), PredictiveConfig(**kw))
    y_full, u_full = closed_loop(full, 400.0, disturbance_units=-10.0)
    y_plain, _ = closed_loop(plain, 400.0, disturbance_units=-10.0)
    t = np.arange(len(y_full)) * DT
    late = t > 380.0
    assert full.using_two_mode
    theta = full.learner.identifier.theta(6)
    assert theta[-1] == pytest.approx(-10.0 * sum(theta[2:5]), rel=0.2)
    assert abs(np.mean(y_full[late]) - 20.0) < 0.05
    assert abs(np.mean(u_full[late]) - 10.0) < 1.0                  # the integral carries it
    after = t >= 200.0
    os_full = max(0.0, y_full[after].max() - 20.0) / 20.0
    os_plain = max(0.0, y_plain[after].max() - 20.0) / 20.0
    # 0.91 vs 2.91 deg (0.56 with PP_COAST_S 1.5, deleted in issue 15: in the loop it traded IAE for little)
    assert os_full < 0.35 * os_plain, (os_full, os_plain)
