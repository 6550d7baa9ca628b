"""Identification of the notes' heading and depth plants (seed 001 eqs. 43-47, Tables 2-5)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from loop_plants import DEPTH, HEADING, depth_record, heading_record, simulate_loop

from autopilot.adaptive.batch import fit_angle_arx, fit_angle_arx2b, fit_output_error, fit_rate_arx, scan_delays
from autopilot.adaptive.buoyancy import ResidualBuoyancyEstimator, residual_buoyancy
from autopilot.adaptive.models import gain_from_b1, paper_coefficients, simulate_discrete, tau_from_a2, zoh_coefficients
from autopilot.adaptive.online import PARAMS as ID_PARAMS
from autopilot.adaptive.online import IdentConfig, OnlineIdentifier
from autopilot.params import ParamRegistry

T = 0.5


def rel(a, b):
    return abs(a - b) / abs(b)


# -- eqs. 46-47 on hand-computed cases --------------------------------------------------------

def test_eq46_eq47_reproduce_the_papers_heading_and_depth_numbers():
    # heading (section 7.1.1): a2 = 0.8615, b1 = 0.0020 -> tau 3.3531, K = 0.002 / (0.5 * 0.1385) = 0.02888
    assert tau_from_a2(0.8615, T) == pytest.approx(0.5 / -math.log(0.8615), rel=1e-12)
    assert tau_from_a2(0.8615, T) == pytest.approx(3.3531, abs=1e-3)     # a2 printed to 4 places
    assert gain_from_b1(0.0020, 0.8615, T) == pytest.approx(0.028881, abs=1e-6)
    # depth (section 7.1.2): a2 = 0.3653 -> tau 0.4965; b1 0.0013 -> K 0.0041 (the paper prints 0.0042, b1 rounded)
    assert tau_from_a2(0.3653, T) == pytest.approx(0.4965, abs=5e-4)
    assert gain_from_b1(0.0013, 0.3653, T) == pytest.approx(0.0013 / (0.5 * 0.6347), rel=1e-12)
    assert math.isnan(tau_from_a2(1.2, T)) and math.isnan(tau_from_a2(-0.1, T))


def test_paper_coefficients_invert_eqs_46_47():
    a1, a2, b1 = paper_coefficients(0.0286, 3.3531, T)
    assert a1 == pytest.approx(-1.8615, abs=1e-4) and a2 == pytest.approx(0.8615, abs=1e-4)
    assert b1 == pytest.approx(0.0020, abs=5e-5)
    assert tau_from_a2(a2, T) == pytest.approx(3.3531, rel=1e-12)
    assert gain_from_b1(b1, a2, T) == pytest.approx(0.0286, rel=1e-12)


def test_exact_two_b_coefficients_reproduce_the_sampled_plant():
    a1, a2, b1, b2 = zoh_coefficients(DEPTH["K"], DEPTH["tau_s"], T)
    assert b2 / b1 == pytest.approx(0.72, abs=0.01)            # the notes' figure: one b cannot fit
    u = np.random.default_rng(0).normal(0, 100, 60)
    y, _ = simulate_discrete(DEPTH["K"], DEPTH["tau_s"], T, 0, u)
    for k in range(2, 60):
        assert y[k] == pytest.approx(-a1 * y[k - 1] - a2 * y[k - 2] + b1 * u[k - 1] + b2 * u[k - 2], abs=1e-12)


# -- heading: delay scan ----------------------------------------------------------------------

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rate_arx_delay_scan_finds_the_3s_delay_at_realistic_noise(seed):
    rec = heading_record(400.0, y_noise=0.3, rate_noise=0.05, seed=seed)
    scan = scan_delays(fit_rate_arx, rec.rate, rec.u, sample_s=T)
    best = scan.best
    assert best.delay_steps == 6
    assert rel(best.tau_s, HEADING["tau_s"]) < 0.05 and rel(best.K, HEADING["K"]) < 0.05
    v = [f.residual_var for f in scan.fits]
    assert v[6] < 0.5 * min(v[5], v[7])                        # a clear minimum, not a tie


def test_output_error_scan_recovers_heading_model_at_compass_noise():
    rec = heading_record(400.0, y_noise=0.3, rate_noise=0.05, seed=3)
    best = scan_delays(fit_output_error, rec.y, rec.u, sample_s=T).best
    assert best.delay_steps == 6
    assert rel(best.tau_s, HEADING["tau_s"]) < 0.02 and rel(best.K, HEADING["K"]) < 0.02


def test_papers_angle_arx_is_biased_at_compass_noise():
    # the identification study, docs/REFERENCES.md: at 0.3 deg the heading-angle ARX picks the edge of the scan
    rec = heading_record(400.0, y_noise=0.3, rate_noise=0.05, seed=0)
    best = scan_delays(fit_angle_arx, rec.y, rec.u, sample_s=T).best
    assert best.delay_steps == 9 and best.tau_s < 0.5 * HEADING["tau_s"]
    # and noise-free it finds d = 6 with tau 12-15 % high (the one-b form is not the hold equivalent)
    clean = heading_record(400.0, y_noise=0.0, rate_noise=0.0, seed=0)
    b0 = scan_delays(fit_angle_arx, clean.y, clean.u, sample_s=T).best
    assert b0.delay_steps == 6 and 1.05 < b0.tau_s / HEADING["tau_s"] < 1.2


# -- depth: two-b and output error ------------------------------------------------------------

def test_depth_two_b_recovers_tau_and_K():
    rec = depth_record(200.0, y_noise=0.001, seed=1)
    best = scan_delays(fit_angle_arx2b, rec.y, rec.u, sample_s=T).best
    assert best.delay_steps == 0
    assert rel(best.tau_s, 0.4965) < 0.05 and rel(best.K, 0.0042) < 0.05
    one_b = scan_delays(fit_angle_arx, rec.y, rec.u, sample_s=T).best
    assert one_b.tau_s > 1.5 * 0.4965                           # the paper's one-b form cannot (notes: +77 %)


def test_depth_output_error_recovers_tau_and_K_at_2cm_noise():
    rec = depth_record(200.0, y_noise=0.02, seed=2)
    best = scan_delays(fit_output_error, rec.y, rec.u, sample_s=T).best
    assert best.delay_steps == 0
    assert rel(best.tau_s, 0.4965) < 0.05 and rel(best.K, 0.0042) < 0.05


def test_output_error_estimates_an_input_bias():
    rng = np.random.default_rng(5)
    u = rng.choice([-150.0, 150.0], size=300)
    y, _ = simulate_discrete(DEPTH["K"], DEPTH["tau_s"], T, 0, u - 55.0, y0=2.0)
    fit = fit_output_error(y + rng.normal(0, 0.01, len(y)), u, 0, T, input_bias=True)
    assert fit.coeffs["bias"] == pytest.approx(-55.0, abs=3.0)
    assert rel(fit.tau_s, 0.4965) < 0.05 and rel(fit.K, 0.0042) < 0.05


# -- online identifier ------------------------------------------------------------------------

def run_online(ident, rec, start=1):
    out = []
    for k in range(start, len(rec.t)):
        out.append(ident.update(rec.t[k], rec.y[k], rec.rate[k], rec.u[k - 1]))
    return out


def test_online_rate_identifier_converges_and_becomes_valid():
    rec = heading_record(500.0, seed=4)
    ident = OnlineIdentifier("rate", IdentConfig())
    ests = run_online(ident, rec)
    assert not any(e.valid for e in ests[:40])                  # needs a full window first
    last = ests[-1]
    assert last.valid and last.delay_steps == 6 and last.delay_s == 3.0
    assert rel(last.K, 0.0286) < 0.05 and rel(last.tau_s, 3.35) < 0.05
    assert np.mean([e.valid for e in ests[200:]]) > 0.9


def test_online_angle_model_is_judged_invalid_at_compass_noise():
    rec = heading_record(500.0, seed=4)
    ident = OnlineIdentifier("angle", IdentConfig(residual_max=1.0))
    ests = run_online(ident, rec)
    assert ests[-1].delay_steps == 9 and not ests[-1].bounded
    assert np.mean([e.valid for e in ests[200:]]) < 0.05


def test_online_validity_needs_bounds_and_residuals():
    rec = heading_record(300.0, seed=5)
    tight = OnlineIdentifier("rate", IdentConfig(k_bounds=(0.04, 0.1)))
    assert not any(e.valid for e in run_online(tight, rec))
    noisy = OnlineIdentifier("rate", IdentConfig(residual_max=1e-4))
    ests = run_online(noisy, rec)
    assert not any(e.valid for e in ests) and ests[-1].bounded and not ests[-1].residual_ok


def test_online_learning_stops_without_excitation_and_validity_holds():
    # steps for 240 s, then a 200 s hold on the set-point: with the gate the estimate must not drift
    def ref(t):
        return (20.0 if (t // 40) % 2 == 0 else -20.0) if t < 240 else 20.0
    from loop_plants import pd_control
    rec = simulate_loop(pd_control(10.0, 20.0), ref, 440.0, y_noise=0.3, rate_noise=0.05, seed=6, **HEADING)
    ident = OnlineIdentifier("rate", IdentConfig())
    ests = run_online(ident, rec)
    k_hold = int(300 / T)
    assert ests[k_hold].valid and not ests[k_hold].excited
    assert ests[-1].valid and ests[-1].K == ests[k_hold].K and ests[-1].tau_s == ests[k_hold].tau_s


def test_online_saturated_samples_are_neither_learned_nor_judged():
    # converge, then 30 s of a law at its limit on a plant with half the gain (the regime of a
    # long saturated turn): gated, the estimate and its validity stand; ungated, K is dragged
    rec = heading_record(400.0, seed=4)
    runs = {}
    for usat in (990.0, 0.0):
        ident = OnlineIdentifier("rate", IdentConfig(u_saturation=usat))
        before = run_online(ident, rec)[-1]
        r = 0.0
        for k in range(60):
            u = 1000.0
            r = 0.86 * r + 0.5 * 0.0286 * 0.14 * u          # rate model a = e^(-0.5/3.35), K halved
            est = ident.update(rec.t[-1] + 0.5 * (k + 1), 0.0, r, u)
        runs[usat] = (before, est)
    before, after = runs[990.0]
    assert before.valid and after.valid and after.K == before.K and after.tau_s == before.tau_s
    before, after = runs[0.0]
    assert rel(after.K, before.K) > 0.1


def test_online_identifier_sampling_rules():
    ident = OnlineIdentifier("rate", IdentConfig())
    assert ident.update(0.0, 0.0, 0.0, 1.0) is not None
    assert ident.update(0.1, 0.0, 0.0, 1.0) is None             # too soon: ignored
    assert ident.update(0.5, 0.0, 0.0, 1.0) is not None
    ident.update(5.0, 0.0, 0.0, 1.0)                            # a gap restarts the history
    assert ident.n_gaps == 1
    ident.observe_control(10.0, 0.25)
    ident.observe_control(30.0, 0.25)
    assert ident.update(5.5, 0.0, 0.0) is not None and ident._u_hist[-1] == pytest.approx(20.0)
    with pytest.raises(ValueError):
        ident.update(6.0, 0.0, 0.0)                             # no control given or observed
    with pytest.raises(ValueError):
        ident.update(6.5, math.nan, 0.0, 1.0)


def test_online_angular_unwrap_and_scale():
    # heading crossing +-pi in radians, scaled to degrees: the angle model must see a continuous signal
    ident = OnlineIdentifier("angle", IdentConfig(), scale=180.0 / math.pi, angular=True)
    ident.update(0.0, math.radians(179.0), 0.0, 0.0)
    ident.update(0.5, math.radians(-179.0), 0.0, 0.0)
    assert ident._last_y == pytest.approx(181.0)


def test_identifier_config_from_params_registry():
    reg = ParamRegistry(ID_PARAMS)
    reg.set("ID_LAMBDA", 0.99)
    reg.set("ID_D_TAU_MAX", 3.0)
    c = IdentConfig.from_params(reg, "depth")
    assert c.forgetting == 0.99 and c.tau_bounds_s == (0.2, 3.0) and c.k_bounds == (0.0015, 0.015)
    assert IdentConfig.model_from_params(reg, "heading") == "rate"
    assert all(len(p.name) <= 16 for p in ID_PARAMS)


# -- residual buoyancy (section 7.1.2) --------------------------------------------------------

def pid_depth(kp=60.0, kd=40.0, ki=6.0):
    acc = {"i": 0.0}

    def law(k, t, ref, y, rate):
        acc["i"] += ki * (ref - y) * 0.5
        return kp * (ref - y) - kd * rate + acc["i"]
    return law


def test_residual_buoyancy_is_the_mean_hold_control():
    # positive buoyancy worth 55.062 control units (the paper's U): the hold needs u = +55.062
    def ref(t):
        return 2.0 if t < 60 else 4.0
    rec = simulate_loop(pid_depth(), ref, 160.0, rate_noise=0.002, y_noise=0.005, seed=7,
                        disturbance=lambda t: -55.062, **DEPTH)
    est = residual_buoyancy(rec.t, rec.u, rec.y, rec.rate, rec.ref)
    assert est is not None and est.u_hold == pytest.approx(55.062, rel=0.02) and est.g == -est.u_hold
    online = ResidualBuoyancyEstimator(window_s=30.0)
    for k in range(len(rec.t)):
        e = online.update(rec.t[k], rec.u[k], rec.y[k], rec.rate[k], rec.ref[k])
    assert e is not None and e.u_hold == pytest.approx(55.062, rel=0.02)
    assert residual_buoyancy(rec.t[:20], rec.u[:20], rec.y[:20], rec.rate[:20], rec.ref[:20]) is None


def test_centralized_fusion_of_compass_and_ins_heading_moves_toward_the_truth_but_stays_biased():
    # seed 001 eq. 36 with a 0.3 deg compass and a 0.02 deg INS heading on the paper's angle model:
    # weighting the rows by 1/sigma pulls tau from the compass's 0.6 s towards 3.35 s, but the compass
    # rows keep the errors-in-variables bias (d = 8-9); the INS alone finds d = 6 (tau ~ +19 %,
    # the one-b form's own error). Measured, so the design does not lean on this route.
    from autopilot.adaptive.batch import fit_fused_arx
    rec = heading_record(500.0, y_noise=0.0, rate_noise=0.05, seed=0)
    rng = np.random.default_rng(50)
    compass = rec.y_true + rng.normal(0, 0.3, len(rec.t))
    ins = rec.y_true + rng.normal(0, 0.02, len(rec.t))

    def scan(ys, w=None):
        return scan_delays(lambda u, d, T_, k0: fit_fused_arx(ys, u, d, T_, weights=w, k0=k0), rec.u, sample_s=T).best
    alone, fused_w, ins_only = scan([compass]), scan([compass, ins], [1 / 0.3, 1 / 0.02]), scan([ins])
    assert alone.delay_steps == 9 and fused_w.delay_steps >= 8
    assert alone.tau_s < fused_w.tau_s < HEADING["tau_s"]
    assert ins_only.delay_steps == 6 and 1.05 < ins_only.tau_s / HEADING["tau_s"] < 1.3


def test_online_fused_angle_identifier_takes_both_sensors():
    rec = heading_record(200.0, y_noise=0.0, rate_noise=0.0, seed=1)
    single = OnlineIdentifier("angle", IdentConfig(forgetting=1.0, p0=1e4))
    fused = OnlineIdentifier("angle", IdentConfig(forgetting=1.0, p0=1e4), fuse_aux=True)
    for k in range(1, len(rec.t)):
        a = single.update(rec.t[k], rec.y[k], rec.rate[k], rec.u[k - 1])
        b = fused.update(rec.t[k], rec.y[k], rec.rate[k], rec.u[k - 1], y_aux=rec.y[k])
    # two identical noise-free sensors: the same estimate as one (eq. 36 with H1 = H2)
    assert b.delay_steps == a.delay_steps and b.tau_s == pytest.approx(a.tau_s, rel=1e-4)
    with pytest.raises(ValueError):
        fused.update(rec.t[-1] + 0.5, 0.0, 0.0, 0.0)             # the second sensor is missing
    with pytest.raises(ValueError):
        OnlineIdentifier("rate", fuse_aux=True)


def test_estimate_telemetry_names_fit_named_value_float():
    from autopilot.adaptive.telemetry import U_DEP, U_HDG, estimate_values
    rec = heading_record(100.0, seed=1)
    ident = OnlineIdentifier("rate")
    for k in range(1, len(rec.t)):
        est = ident.update(rec.t[k], rec.y[k], rec.rate[k], rec.u[k - 1])
    vals = estimate_values(est, "H")
    assert vals["IDH_K"] == est.K and vals["IDH_D"] == est.delay_steps
    assert all(len(n) <= 10 for n in list(vals) + [U_HDG, U_DEP])


def test_rate_model_reports_the_papers_equivalent_coefficients():
    rec = heading_record(300.0, seed=9)
    ident = OnlineIdentifier("rate")
    for k in range(1, len(rec.t)):
        est = ident.update(rec.t[k], rec.y[k], rec.rate[k], rec.u[k - 1])
    # seed 001 reports a1 = -1.8615, a2 = 0.8615, b1 = 0.0020 for this plant
    assert est.a2 == pytest.approx(0.8615, abs=0.005) and est.a1 == pytest.approx(-1.8615, abs=0.005)
    assert est.b1 == pytest.approx(0.0020, abs=0.0001)
    assert tau_from_a2(est.a2, T) == pytest.approx(est.tau_s)
    assert gain_from_b1(est.b1, est.a2, T) == pytest.approx(est.K)


def test_adaptive_layer_skips_the_sample_before_the_first_control():
    # The cycle that arms runs the adaptive task before the control loop has output anything:
    # that sample is skipped (it raised "no control given" and the autopilot reported a task failure).
    from types import SimpleNamespace

    from autopilot.adaptive.layer import PARAMS as LAYER_PARAMS
    from autopilot.adaptive.layer import AdaptiveLayer
    from autopilot.adaptive.thrust_delay import PARAMS as TD_PARAMS
    layer = AdaptiveLayer(ParamRegistry([*ID_PARAMS, *LAYER_PARAMS, *TD_PARAMS]))
    nav = SimpleNamespace(time_s=0.0, yaw_rad=0.1, body_rate_rad_s=(0.0, 0.0, 0.01), depth_m=5.0,
                          depth_rate_m_s=0.0)
    layer.update(0.0, nav, 0.0, 5.0)                    # nothing observed yet: no error, no sample
    assert layer.heading.n_samples == 0
    layer.observe(1.0, 0.0, 0.5)
    layer.update(0.5, nav, 0.0, 5.0)
    assert layer.heading.n_samples == 1


def test_online_residual_bound_follows_the_measured_noise_floor():
    # A gyro noisier than the fixed ID_H_RES_MAX allows (0.2 deg/s: its a-priori error alone is
    # ~0.07 (deg/s)^2 against 0.05): with the bound from the quiet holds' noise the right model is
    # judged valid; with the fixed bound alone (ratio 0) it almost never is. A 30 s pull the loop
    # holds against (200 units, as the pull rope) still makes it invalid.
    def ref(t):
        if t < 60.0:
            return 0.0
        if t < 300.0:
            return 20.0 if ((t - 60.0) // 40.0) % 2 == 0 else -20.0
        return 20.0
    from loop_plants import pd_control
    rec = simulate_loop(pd_control(10.0, 20.0), ref, 420.0, y_noise=0.3, rate_noise=0.2, seed=0,
                        disturbance=lambda t: 200.0 if 360.0 <= t < 390.0 else 0.0, **HEADING)
    t = rec.t[1:]
    valid = {}
    for ratio in (0.0, IdentConfig().residual_floor_ratio):
        ests = run_online(OnlineIdentifier("rate", IdentConfig(residual_floor_ratio=ratio)), rec)
        valid[ratio] = np.array([e.valid for e in ests])
        if ratio:
            before_pull = ests[int(355.0 / T)]
    fixed, floor = valid[0.0], valid[IdentConfig().residual_floor_ratio]
    hold = (t >= 100.0) & (t < 360.0)
    assert fixed[hold].mean() < 0.15 and floor[hold].mean() > 0.4
    assert before_pull.valid and before_pull.residual_var > 0.05 and before_pull.residual_bound > 0.08
    assert rel(before_pull.K, 0.0286) < 0.05 and before_pull.delay_steps == 6
    assert floor[(t >= 362.0) & (t < 390.0)].mean() < 0.15
