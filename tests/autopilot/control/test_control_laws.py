"""Self-tuning PID (seed 001 eqs. 37-53) and predictive PID (Fig. 8) on the notes' heading plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from loop_plants import HEADING, pd_control, simulate_loop, square_reference

from autopilot.adaptive.models import HEADING_SCALE, LoopModel
from autopilot.control.base import LoopState
from autopilot.control.pid import PidGains
from autopilot.control.predictive import PARAMS as PP_PARAMS
from autopilot.control.predictive import PredictiveConfig, PredictivePid
from autopilot.control.selftuning import PARAMS as ST_PARAMS
from autopilot.control.selftuning import SelfTuningPid, design_gains
from autopilot.params import ParamRegistry

MODEL = LoopModel(K=0.0286, tau_s=3.35, delay_s=3.0)


def st(**kw):
    kw.setdefault("epsilon", 0.0)
    return SelfTuningPid(MODEL, **kw)


def S(value, rate=0.0, t=0.0):
    return LoopState(value=value, rate=rate, time_s=t)


# -- eqs. 41, 42, 50 --------------------------------------------------------------------------

def test_design_gains_hand_computed():
    g = design_gains(0.0286, 3.35, 0.5, 0.9)
    assert g.kp == pytest.approx(0.25 * 3.35 / 0.0286, rel=1e-12) == pytest.approx(29.2832, abs=1e-3)
    assert g.kd == pytest.approx((2 * 0.9 * 0.5 * 3.35 - 1) / 0.0286, rel=1e-12) == pytest.approx(70.4545, abs=1e-3)
    assert g.ki == pytest.approx(0.05 * g.kp, rel=1e-12)
    # eq. 42 negative (2 zeta wn tau < 1): rate feedback would turn positive, held at 0
    assert design_gains(0.0286, 3.35, 0.1, 0.9).kd == 0.0
    with pytest.raises(ValueError):
        design_gains(-0.01, 3.35, 0.5, 0.9)


def test_design_matches_the_closed_loop_poles_of_eq38():
    # eq. 38 (delay aside): s^2 + (K Kd + 1)/tau s + Kp K / tau has wn and zeta of the design
    g = design_gains(0.0286, 3.35, 0.4, 0.8)
    wn2 = g.kp * 0.0286 / 3.35
    two_zeta_wn = (0.0286 * g.kd + 1) / 3.35
    assert math.sqrt(wn2) == pytest.approx(0.4, rel=1e-12)
    assert two_zeta_wn / (2 * math.sqrt(wn2)) == pytest.approx(0.8, rel=1e-12)


# -- the law's terms --------------------------------------------------------------------------

def test_heading_error_wraps_the_short_way():
    law = st(scale=HEADING_SCALE, angular=True, eta=2.0)
    u = law.update(math.radians(313.0), S(math.radians(123.0)), 0.5)
    assert u == pytest.approx(law.gains.kp * -170.0, rel=1e-9)      # -170 deg, not +190
    law2 = st(scale=HEADING_SCALE, angular=True, eta=1.0)
    assert law2.update(math.radians(-179.0), S(math.radians(179.0)), 0.5) == pytest.approx(law2.gains.kp * 2.0)


def test_velocity_feedback_in_the_d_term():
    law = st(eta=0.0)
    g = law.gains
    assert law.update(10.0, S(10.0, rate=2.0), 0.5) == pytest.approx(-g.kd * 2.0)
    assert law.update(12.0, S(10.0, rate=0.0), 0.5) == pytest.approx(g.kp * 2.0)   # no kick from the step


def test_integral_separation_band():
    law = st(eta=2.0)
    g = law.gains
    law.update(10.0, S(0.0), 0.5)                      # |e| = 10 > eta: no integration
    assert law.core.integral == 0.0
    law.update(1.0, S(0.0), 0.5)                       # inside the band
    assert law.core.integral == pytest.approx(g.ki * 1.0 * 0.5)
    i1 = law.core.integral
    law.update(10.0, S(0.0), 0.5)                      # outside again: frozen, not dropped
    assert law.core.integral == i1


def test_limited_flag_stops_integrator_growth_but_lets_it_shrink():
    law = st(eta=5.0)
    for _ in range(4):
        law.update(1.0, S(0.0), 0.5)
    i0 = law.core.integral
    law.update(1.0, S(0.0), 0.5, limited=True)
    assert law.core.integral == i0
    law.update(-1.0, S(0.0), 0.5, limited=True)
    assert abs(law.core.integral) < abs(i0)
    # the law's own output clamp counts as limited too
    sat = st(eta=5.0, output_limit=1.0)
    sat.update(1.0, S(0.0), 0.5)
    i_sat = sat.core.integral
    sat.update(1.0, S(0.0), 0.5)
    assert sat.core.integral == i_sat


def test_robust_term_acts_only_while_the_error_grows():
    law = st(eta=0.0, epsilon=0.2)
    g = law.gains
    # e = +5, rate -0.5: de/dt = +0.5 > 0, e de/dt > 0 -> T = eps |PD| sig(e)
    pd = g.kp * 5.0 + g.kd * 0.5
    assert law.update(5.0, S(0.0, rate=-0.5), 0.5) == pytest.approx(pd * 1.2)
    # e = +5, rate +0.5: the error shrinks, no robust term
    assert law.update(5.0, S(0.0, rate=0.5), 0.5) == pytest.approx(g.kp * 5.0 - g.kd * 0.5)
    # e = -5, rate +0.5: grows negative -> T negative
    pd_n = -g.kp * 5.0 - g.kd * 0.5
    assert law.update(-5.0, S(0.0, rate=0.5), 0.5) == pytest.approx(pd_n - 0.2 * abs(pd_n))


def test_gain_change_is_bumpless():
    law = st(eta=0.0, bump_tc_s=2.0)
    u0 = law.update(5.0, S(0.0, rate=0.1), 0.5)
    law.set_model(0.0143, 3.35)                         # K halves: Kp, Kd double
    u1 = law.update(5.0, S(0.0, rate=0.1), 0.5)
    assert u1 == pytest.approx(u0, rel=1e-9)
    target = law.gains.kp * 5.0 - law.gains.kd * 0.1
    for _ in range(40):
        u = law.update(5.0, S(0.0, rate=0.1), 0.5)
    assert abs(u - target) < 1e-3 * abs(target)          # the offset has faded


def test_reset_presets_the_next_output():
    law = st(eta=0.0)
    law.update(3.0, S(0.0), 0.5)
    law.reset(123.0)
    assert law.update(-4.0, S(0.0, rate=1.0), 0.5) == pytest.approx(123.0)


def test_nonfinite_input_gives_zero_and_leaves_state():
    law = st(eta=5.0)
    law.update(1.0, S(0.0), 0.5)
    i0 = law.core.integral
    assert law.update(float("nan"), S(0.0), 0.5) == 0.0
    assert law.update(1.0, S(float("inf")), 0.5) == 0.0
    assert law.core.integral == i0 and law.n_nonfinite == 2


def test_from_params_reads_the_registry():
    reg = ParamRegistry(ST_PARAMS + PP_PARAMS)
    reg.set("ST_WN", 0.3)
    law = SelfTuningPid.from_params(reg, MODEL)
    assert law.gains.kp == pytest.approx(design_gains(0.0286, 3.35, 0.3, 1.0).kp)
    pp = PredictivePid.from_params(reg, MODEL)
    assert pp.core.gains.kp == pytest.approx(design_gains(0.0286, 3.35, 0.5, 0.9).kp)
    assert all(len(p.name) <= 16 and p.units is not None for p in ST_PARAMS + PP_PARAMS)


# -- closed loop on the delayed heading plant -------------------------------------------------

def step_response(law, step_deg=10.0, duration_s=120.0, dt=0.5, u_limit=math.inf, noise=(0.0, 0.0)):
    def control(k, t, ref, y, r):
        return law.update(ref, LoopState(y, r, t), dt)
    rec = simulate_loop(control, lambda t: step_deg if t >= 5.0 else 0.0, duration_s, control_dt_s=dt,
                        u_limit=u_limit, y_noise=noise[0], rate_noise=noise[1], **HEADING)
    iae = float(np.sum(np.abs(rec.ref - rec.y_true)) * dt)
    overshoot = float((rec.y_true.max() - step_deg) / step_deg)
    return iae, overshoot, rec


class PlainPD:
    name = "pd"

    def __init__(self, kp, kd):
        self.kp, self.kd = kp, kd

    def reset(self, output=0.0):
        pass

    def update(self, reference, state, dt_s, limited=False):
        return self.kp * (reference - state.value) - self.kd * state.rate

    def report(self):
        return {}


def test_predictive_pid_beats_plain_pd_with_the_same_gains():
    iae_pd, os_pd, _ = step_response(PlainPD(10.0, 20.0))
    pp = PredictivePid(MODEL, PredictiveConfig(gains=PidGains(kp=10.0, kd=20.0), eta=0.0))
    iae_pp, os_pp, rec = step_response(pp)
    assert iae_pp / iae_pd < 0.85                          # measured 0.763 (notes: 0.77)
    assert os_pd > 0.3 and os_pp < 0.05                    # 38 % vs 1.9 %
    assert np.max(np.abs(rec.u)) <= 100.0 + 1e-9           # a small, unsaturated step


def test_self_tuned_predictive_pid_is_faster_still():
    iae_pd, _, _ = step_response(PlainPD(10.0, 20.0), duration_s=200.0)
    pp = PredictivePid(MODEL, PredictiveConfig(wn=0.5, zeta=0.9, eta=0.0))
    iae, overshoot, _ = step_response(pp, duration_s=200.0)
    assert iae / iae_pd < 0.65 and overshoot < 0.01         # measured 0.57, 0.1 % (notes: 0.58, < 1 %)


def test_self_tuning_pid_default_design_is_stable_on_the_delayed_plant():
    iae, overshoot, rec = step_response(SelfTuningPid(MODEL), duration_s=200.0)
    assert overshoot < 0.10                                  # measured 4.4 % (wn 0.2, zeta 1, eta 2)
    assert abs(rec.y_true[-1] - 10.0) < 0.05


def test_predictor_is_exact_on_the_true_model():
    pp = PredictivePid(MODEL, PredictiveConfig(gains=PidGains(kp=10.0, kd=20.0), eta=0.0))
    preds = {}

    def control(k, t, ref, y, r):
        u = pp.update(ref, LoopState(y, r, t), 0.5)
        preds[round(t + 3.0, 6)] = pp.last_prediction[0]
        return u
    rec = simulate_loop(control, square_reference(20.0, 60.0), 120.0, **HEADING)
    errs = [abs(preds[round(t, 6)] - y)
            for t, y in zip(rec.t, rec.y_true, strict=True) if round(t, 6) in preds and t > 10]
    assert len(errs) > 100 and max(errs) < 1e-9


def predictor_check(model, seed=0):
    pp = PredictivePid(model, PredictiveConfig(gains=PidGains(kp=10.0, kd=20.0), eta=0.0))
    pd = pd_control(10.0, 20.0)
    rms, valid = [], []

    def control(k, t, ref, y, r):
        u = pd(k, t, ref, y, r)
        pp.track(u, ref, LoopState(y, r, t), 0.5)
        rms.append(pp.prediction_rms())
        valid.append(pp.predictor_valid)
        return u
    simulate_loop(control, square_reference(20.0, 80.0), 200.0, y_noise=0.3, rate_noise=0.05, seed=seed, **HEADING)
    return np.nanmax(rms[60:]), np.mean(valid[60:]), valid


def test_predictor_validity_tells_a_right_model_from_wrong_ones():
    rms, frac, valid = predictor_check(MODEL)
    assert not any(valid[:20]) and frac > 0.95 and rms < 1.0          # measured max 0.56 deg
    for wrong in (LoopModel(2 * 0.0286, 3.35, 3.0), LoopModel(0.0286, 3.35, 1.0), LoopModel(0.0286, 1.5, 3.0)):
        rms_w, frac_w, _ = predictor_check(wrong)
        assert rms_w > 2.0 and frac_w < 0.7                           # measured 4.6-7.5 deg, 0.38-0.52


def test_predictive_heading_wraps_the_short_way():
    model = LoopModel(0.0286, 3.35, 0.0)                                # no delay: the law is the PID
    pp = PredictivePid(model, PredictiveConfig(gains=PidGains(kp=10.0, kd=20.0), eta=0.0, scale=HEADING_SCALE,
                                               angular=True, output_limit=1e4))
    u = pp.update(math.radians(313.0), LoopState(math.radians(123.0), 0.0, 0.0), 0.5)
    assert u == pytest.approx(10.0 * -170.0)


def test_predictive_integral_removes_a_constant_disturbance_offset():
    # a steady input disturbance (a current's yaw moment, 20 units): the held input makes the model
    # predict motion that never comes (0.58 deg over the 3 s delay here); the integral acts on the
    # measured error, so the heading ends on the target, not that phantom motion off it
    pp = PredictivePid(MODEL, PredictiveConfig(wn=0.5, zeta=0.9, eta=2.0))

    def control(k, t, ref, y, r):
        return pp.update(ref, LoopState(y, r, t), 0.5)
    rec = simulate_loop(control, lambda t: 10.0 if t >= 5.0 else 0.0, 400.0, control_dt_s=0.5,
                        disturbance=lambda t: -20.0, **HEADING)
    assert abs(rec.y_true[-1] - 10.0) < 0.05
    assert abs(np.mean(rec.u[-40:]) - 20.0) < 1.0       # the integral carries the disturbance


def test_predictor_closed_form_equals_the_hold_step_reference():
    """_propagate (closed form, one exp per input block) against _propagate_reference (one exact
    zero-order-hold step per block) on a record with merged blocks, holes and a changing model."""
    rng = np.random.default_rng(7)
    pp = PredictivePid(MODEL, PredictiveConfig(wn=0.5, zeta=0.9, eta=0.0))
    t, worst = 0.0, 0.0
    for k in range(3000):
        dt = float(rng.choice([0.02, 0.02, 0.02, 0.05, 0.3]))
        t += dt
        pp.update(float(rng.uniform(-1, 1)), LoopState(float(rng.normal()), float(rng.normal()), t), dt)
        if k % 500 == 499:
            pp.set_model(float(rng.uniform(0.02, 0.06)), float(rng.uniform(1.0, 8.0)), float(rng.uniform(0, 6)))
        if k % 7 == 0:
            y0, r0 = float(rng.normal() * 50), float(rng.normal() * 5)
            t0 = t - float(rng.uniform(0.0, 6.0))
            for t1 in (t0, t0 + 0.01, t, t + pp.model.delay_s):
                fast = pp._propagate(y0, r0, t0, t1)
                ref = pp._propagate_reference(y0, r0, t0, t1)
                worst = max(worst, abs(fast[0] - ref[0]), abs(fast[1] - ref[1]))
    assert worst < 1e-9, worst
