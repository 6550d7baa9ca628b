"""Preprocessing: spikes, stuck values, impossible jumps and range faults are rejected and counted."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.navigation import GeoOrigin, NavConfig, geodetic_to_ned, ned_to_geodetic
from autopilot.navigation.preprocess import Channel, ChannelSpec
from tools.bench import nav as B


def _noisy(n, sd=0.01, seed=0):
    return np.random.default_rng(seed).normal(0.0, sd, n)


def test_spikes_counted_and_rejected_signal_passes():
    ch = Channel(ChannelSpec("x", jump_abs=0.2, jump_rate=0.0, relock_n=5))
    x = _noisy(500)
    spikes = {50, 51, 120, 300, 301, 302, 450}
    out = []
    for k, v in enumerate(x):
        s = (v + 5.0,) if k in spikes else (v,)
        out.append(ch.process(0.02 * k, s))
    assert ch.counts["spike"] == len(spikes)
    assert ch.counts["step"] == 0
    assert ch.accepted == 500 - len(spikes)
    assert all(out[k] is None for k in spikes)
    assert all(out[k] == (x[k],) for k in range(500) if k not in spikes)


def test_persistent_jump_is_relocked_as_a_step():
    ch = Channel(ChannelSpec("x", jump_abs=0.2, relock_n=5))
    x = _noisy(200)
    x[100:] += 3.0  # a real level change (e.g. a bias jump) lasting
    res = [ch.process(0.02 * k, (v,)) for k, v in enumerate(x)]
    assert ch.counts["spike"] == 4 and ch.counts["step"] == 1
    assert res[103] is None and res[104] == (x[104],) and res[150] == (x[150],)


def test_jump_limit_grows_with_time_since_last_sample():
    ch = Channel(ChannelSpec("depth", jump_abs=0.1, jump_rate=1.0))
    assert ch.process(0.0, (0.0,)) == (0.0,)
    assert ch.process(0.1, (0.5,)) is None          # 0.5 m in 0.1 s: impossible
    assert ch.process(1.0, (0.9,)) == (0.9,)        # 0.9 m in 1 s: allowed (limit 1.1)


def test_frozen_value_flagged_after_frozen_s_and_released_when_it_moves():
    ch = Channel(ChannelSpec("mag", frozen_s=0.5))
    x = _noisy(100)
    for k in range(50):
        assert ch.process(0.02 * k, (x[k],)) is not None
    stuck = (x[49],)
    results = [ch.process(0.02 * k, stuck) for k in range(50, 90)]
    first_reject = next(i for i, r in enumerate(results) if r is None)
    assert 0.02 * (first_reject + 1) == pytest.approx(0.5, abs=0.021)   # ~0.5 s of identical samples
    assert ch.frozen and ch.counts["frozen"] == len(results) - first_reject
    assert ch.process(0.02 * 90, (x[90],)) is not None and not ch.frozen


def test_range_and_non_finite_rejected():
    ch = Channel(ChannelSpec("mag", norm_min=0.05, norm_max=2.0))
    assert ch.process(0.0, (0.2, 0.0, 0.45)) is not None
    assert ch.process(0.02, (float("nan"), 0.0, 0.45)) is None
    assert ch.process(0.04, (0.0, 0.0, 0.0)) is None
    assert ch.process(0.06, (5.0, 0.0, 0.0)) is None
    assert ch.counts["range"] == 3


def test_low_pass_first_order_step_response():
    ch = Channel(ChannelSpec("p", lpf_hz=1.0))
    ch.process(0.0, (0.0,))
    # step of 1 after the first sample; relock disabled by the infinite jump limit
    ys = [ch.process(0.001 * k, (1.0,))[0] for k in range(1, 1001)]
    tau = 1.0 / (2 * math.pi)
    assert ys[int(tau * 1000) - 1] == pytest.approx(1.0 - math.exp(-1.0), abs=2e-3)


def test_navigator_counts_injected_spikes_and_estimate_is_unharmed():
    rng = np.random.default_rng(3)
    prof = B.lawnmower_profile(0.02, B.KNOT_M_S, 30.0, 8.0, 25.0, 3.0)
    truth = B.make_truth(*prof, B.SensorNoise(), rng)
    n = len(truth.t)
    ks_gyro = rng.choice(np.arange(200, n - 10), 7, replace=False)
    ks_mag = rng.choice(np.arange(200, n - 10), 5, replace=False)
    ks_prs = rng.choice(np.arange(200, n - 10), 6, replace=False)
    truth.gyro[ks_gyro, 2] += 3.0                          # 170 deg/s for one sample
    truth.mag[ks_mag, 0] += 0.4                            # 0.4 gauss
    truth.pressure_pa[ks_prs] += 1025 * 9.80665 * 10.0     # a 10 m depth spike
    res = B.run_navigator(truth)
    pre = res.navigator.health.preprocess
    assert pre["gyro"]["spike"] == 7
    assert pre["mag"]["spike"] == 5
    assert pre["pressure"]["spike"] == 6
    assert pre["accel"]["spike"] == pre["dvl"]["spike"] == 0
    assert res.navigator.health.pressure.pre_rejected == 6
    assert res.navigator.imu_substituted == 7
    k0 = 100
    assert np.abs(res.p[k0:, 2] - truth.p[k0:, 2]).max() < 0.05
    yaw_err = np.degrees(np.abs((res.yaw[k0:] - truth.yaw[k0:] + np.pi) % (2 * np.pi) - np.pi))
    assert yaw_err.max() < 1.0


def test_geodesy_round_trip_and_scale():
    o = GeoOrigin(59.9, 10.7)
    n, e, d = geodetic_to_ned(o, 59.9 + 0.01, 10.7 + 0.02, 5.0)
    assert n == pytest.approx(1112.0, rel=2e-3)                       # ~111.2 km per deg latitude at 60 N
    assert e == pytest.approx(0.02 * 111.3e3 * math.cos(math.radians(59.9)), rel=3e-3)
    assert d == 5.0
    lat, lon, _ = ned_to_geodetic(o, n, e, d)
    assert lat == pytest.approx(59.91, abs=1e-12) and lon == pytest.approx(10.72, abs=1e-12)
    # across the antimeridian
    o2 = GeoOrigin(-10.0, 179.999)
    _, e2, _ = geodetic_to_ned(o2, -10.0, -179.999)
    assert e2 == pytest.approx(0.002 * 111.3e3 * math.cos(math.radians(10.0)), rel=3e-3)
    with pytest.raises(ValueError):
        GeoOrigin(95.0, 0.0)


def test_params_are_declared_with_limits_and_build_config():
    from autopilot.navigation import PARAMS
    from autopilot.params import ParamRegistry
    reg = ParamRegistry(PARAMS)
    names = reg.names()
    assert all(n.startswith("NAV_") and len(n) <= 16 for n in names)
    for must, default in [("NAV_RHO_KG_M3", 1025.0), ("NAV_P0_PA", 101325.0), ("NAV_MAG_DEC_DEG", 0.0),
                          ("NAV_FS_THRESH", 0.8)]:
        assert reg[must] == default
    reg.set("NAV_MAG_DEC_DEG", -7.5)
    reg.set("NAV_INIT_N", 20)
    cfg = NavConfig.from_params(reg)
    assert cfg.mag_declination_deg == -7.5 and cfg.init_samples == 20 and isinstance(cfg.init_samples, int)
    assert NavConfig.from_params({}) == NavConfig()


def _sitl_pressure_pa(seed: int, depth_m: float, seconds: float) -> tuple[list, float]:
    """sitl's Arctic AUV pressure sensor (noise, quantisation, its seeded stream) at a held depth, one
    sample per period, as the autopilot receives it (HIL_SENSOR's float32 hPa, times 100)."""
    from sitl.environment import Environment
    from sitl.sensors import SensorSuite
    from sitl.vehicle import load_vehicle

    env = Environment()
    suite = SensorSuite(load_vehicle("arctic", env).sensors, env, seed)
    truth = [env.pressure_pa(depth_m) / 100.0]
    n = int(round(seconds * suite.pressure.rate_hz))
    return [float(np.float32(suite.pressure.measure(truth)[0])) * 100.0 for _ in range(n)], suite.pressure.period_s


@pytest.mark.parametrize("frozen_s, frozen_at_s", [(NavConfig().frozen_baro_s, None), (0.75, 1088.35)])
def test_live_pressure_at_a_held_depth_is_not_called_stuck(frozen_s, frozen_at_s):
    # The under-ice run, sensor seed 1, came back at 16.4 m and was called "depth sensor" stuck at
    # 2154 s: that depth sits mid-step, where the quantised reading repeats most. Replayed here through
    # the navigator's stuck check: the default window never fires over the run; the old 0.75 s one
    # fires at the very samples the run saw (1088 s, and 2154 s where it cut thrust).
    samples, period_s = _sitl_pressure_pa(1, 16.4, 2200.0)
    ch = Channel(ChannelSpec("pressure", frozen_s=frozen_s))
    first = None
    for k, pa in enumerate(samples):
        ch.process(period_s * k, (pa,))
        if ch.frozen and first is None:
            first = period_s * k
    assert first == (pytest.approx(frozen_at_s, abs=0.06) if frozen_at_s else None)
    if frozen_at_s:
        assert ch.counts["frozen"] >= 2            # and again later (2154 s)


def test_stuck_pressure_is_still_called_stuck_within_the_window():
    samples, period_s = _sitl_pressure_pa(1, 16.4, 20.0)
    frozen_s = NavConfig().frozen_baro_s
    ch = Channel(ChannelSpec("pressure", frozen_s=frozen_s))
    for k, pa in enumerate(samples):
        assert ch.process(period_s * k, (pa,)) is not None
    t0 = period_s * len(samples)
    held = [ch.process(t0 + period_s * k, (samples[-1],)) for k in range(60)]
    first_reject = next(k for k, r in enumerate(held) if r is None)
    assert period_s * (first_reject + 1) <= frozen_s + 2 * period_s and ch.frozen
