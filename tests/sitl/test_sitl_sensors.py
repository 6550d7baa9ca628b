"""Sensors and sea: noise statistics match the YAML, per-sensor rates and
latency, seeds, faults, DVL bottom lock, GPS only at the surface, currents."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.dynamics import initial_state
from sitl.environment import Environment
from sitl.sea import CurrentSettings, Sea
from sitl.sensors import SensorSuite
from sitl.vehicle import load_vehicle

FRAME_S = 0.02
N = 10_000


def at_rest(depth=10.0):
    return initial_state((0, 0, depth)).tolist()


def run(suite, x, frames, t0=0.0):
    out = []
    for k in range(frames):
        out.append(suite.sample(t0 + k * FRAME_S, x, lambda: [0.0] * 6))
    return out


def test_noise_statistics_match_the_yaml():
    """1e4 samples at rest, quantisation off: mean = truth + bias, std = the YAML's (sampling error bounds)."""
    cfg = {"imu": {"rate_hz": 50, "gyro_noise_density": 3.3936e-4, "accel_noise_density": 0.004,
                   "gyro_bias_rad_s": [0.001, -0.002, 0.003]},
           "compass": {"rate_hz": 50, "noise_gauss": 0.00105},
           "pressure": {"rate_hz": 50, "noise_hpa": 0.2, "bias_hpa": 0.5}}
    env = Environment()
    suite = SensorSuite(cfg, env, seed=3)
    frames = run(suite, at_rest(), N)
    gyro = np.array([f.gyro_rad_s for f in frames])
    accel = np.array([f.accel_m_s2 for f in frames])
    mag = np.array([f.mag_gauss for f in frames])
    baro = np.array([f.abs_pressure_hpa for f in frames])
    checks = [
        (gyro, [0.001, -0.002, 0.003], 3.3936e-4 * math.sqrt(50)),
        (accel, [0.0, 0.0, -env.gravity_m_s2], 0.004 * math.sqrt(50)),
        (mag, list(env.magnetic_field_ned_gauss), 0.00105),
        (baro[:, None], [env.pressure_pa(10.0) / 100 + 0.5], 0.2),
    ]
    for data, mean, std in checks:
        assert len(data) == N
        se_mean = std / math.sqrt(N)
        assert np.all(np.abs(data.mean(axis=0) - mean) < 4.5 * se_mean), (data.mean(axis=0), mean)
        assert np.all(np.abs(data.std(axis=0, ddof=1) / std - 1) < 4.5 / math.sqrt(2 * N)), data.std(axis=0)


def test_quantisation_and_random_walk():
    cfg = {"pressure": {"rate_hz": 50, "noise_hpa": 0.2, "quant_hpa": 0.25},
           "imu": {"rate_hz": 50, "gyro_bias_random_walk": 0.01}}
    suite = SensorSuite(cfg, Environment(), seed=1)
    frames = run(suite, at_rest(), 5000)
    p = np.array([f.abs_pressure_hpa for f in frames])
    assert np.allclose(p / 0.25, np.round(p / 0.25), atol=1e-9)
    # the gyro (no white noise) is the bias random walk: increments of std rw sqrt(dt)
    g = np.array([f.gyro_rad_s for f in frames])
    inc = np.diff(g, axis=0)
    assert inc.std() == pytest.approx(0.01 * math.sqrt(FRAME_S), rel=0.05)


def test_each_sensor_at_its_own_rate_with_its_latency():
    v = load_vehicle("arctic")
    suite = SensorSuite(v.sensors, Environment(), seed=0)
    frames = run(suite, at_rest(), 500)                          # 10 s
    def count(attr):
        return sum(getattr(f, attr) is not None for f in frames)
    assert count("gyro_rad_s") == 500                            # 50 Hz
    assert count("mag_gauss") == pytest.approx(300, abs=1)       # 30 Hz TCM
    assert count("abs_pressure_hpa") == pytest.approx(200, abs=1)  # 20 Hz
    assert sum(f.dvl_new for f in frames) == pytest.approx(40, abs=1)  # 4 Hz
    # pressure: sampled at 0.0 s, delivered after its 20 ms latency (the next frame)
    assert frames[0].abs_pressure_hpa is None and frames[1].abs_pressure_hpa is not None


def test_fixed_seed_repeats_and_another_seed_changes_only_the_noise():
    v = load_vehicle("arctic")
    a = run(SensorSuite(v.sensors, Environment(), seed=5), at_rest(), 200)
    b = run(SensorSuite(v.sensors, Environment(), seed=5), at_rest(), 200)
    c = run(SensorSuite(v.sensors, Environment(), seed=6), at_rest(), 200)
    assert [f.gyro_rad_s for f in a] == [f.gyro_rad_s for f in b]
    assert [f.mag_gauss for f in a] != [f.mag_gauss for f in c]
    # same truth, same statistics: the means agree within the noise
    def mean_x(frames):
        return np.mean([f.mag_gauss[0] for f in frames if f.mag_gauss is not None])
    assert mean_x(a) == pytest.approx(mean_x(c), abs=5e-4)
    # streams are independent: another compass rate does not change the gyro's noise
    cfg = dict(v.sensors, compass=dict(v.sensors["compass"], rate_hz=10))
    d = run(SensorSuite(cfg, Environment(), seed=5), at_rest(), 200)
    assert [f.gyro_rad_s for f in a] == [f.gyro_rad_s for f in d]


def test_faults_dropout_stuck_bias_and_noise_scale():
    cfg = {"pressure": {"rate_hz": 50, "noise_hpa": 0.2}}
    suite = SensorSuite(cfg, Environment(), seed=2)
    ch = suite.pressure
    ch.dropout = True
    assert all(f.abs_pressure_hpa is None for f in run(suite, at_rest(), 10))
    ch.dropout = False
    ch.stuck = True
    stuck = [f.abs_pressure_hpa for f in run(suite, at_rest(), 10, t0=0.2)]
    assert len(set(stuck)) == 1 and stuck[0] is not None
    ch.stuck = False
    ch.bias_step = [5.0]
    ch.noise_scale = 0.0
    f = run(suite, at_rest(), 1, t0=0.4)[0]
    assert f.abs_pressure_hpa == pytest.approx(Environment().pressure_pa(10.0) / 100 + 5.0)


def test_dvl_bottom_lock_range_and_gps_only_at_the_surface():
    v = load_vehicle("arctic")
    env = Environment(seafloor_depth_m=60.0)
    suite = SensorSuite(v.sensors, env, seed=0)
    deep = [f for f in run(suite, at_rest(10.0), 100) if f.dvl_new]
    assert deep and all(f.dvl_bottom_lock and math.isfinite(f.dvl_velocity_m_s[0]) for f in deep)
    env.seafloor_depth_m = 200.0                                     # 190 m > 75 m range
    far = [f for f in run(suite, at_rest(10.0), 100, t0=2.0) if f.dvl_new]
    assert far and not any(f.dvl_bottom_lock for f in far) and math.isnan(far[-1].dvl_velocity_m_s[0])
    gps_deep = [f for f in run(suite, at_rest(10.0), 50, t0=4.0) if f.gps_new]
    gps_top = [f for f in run(suite, at_rest(0.0), 50, t0=5.0) if f.gps_new]
    assert gps_deep and not any(f.gps_fix for f in gps_deep)
    assert gps_top and all(f.gps_fix for f in gps_top)


def test_current_steps_at_the_given_time():
    sea = Sea(CurrentSettings(step_time_s=20.0, step_ned_m_s=(4.0, 4.0, 0.5)))   # seed 000
    assert sea.update(19.99, 0.01) == (0.0, 0.0, 0.0)
    assert sea.update(20.0, 0.01) == (4.0, 4.0, 0.5)


def test_gauss_markov_current_has_the_configured_statistics():
    s = CurrentSettings(base_ned_m_s=(1.0, 0.0, 0.1), gm_speed_sigma_m_s=0.2,
                        gm_direction_sigma_rad=math.radians(10), gm_time_constant_s=5.0)
    sea = Sea(s, seed=4)
    speeds, dirs = [], []
    for k in range(200_000):                                       # 2000 s at 100 Hz, 400 time constants
        n, e, d = sea.update((k + 1) * 0.01, 0.01)
        speeds.append(math.hypot(n, e))
        dirs.append(math.atan2(e, n))
        assert d == 0.1
    speeds, dirs = np.array(speeds), np.array(dirs)
    # 400 independent-ish blocks: sampling error of the std ~ 1/sqrt(2*400) = 3.5 %
    assert speeds.mean() == pytest.approx(1.0, abs=0.05)
    assert speeds.std() == pytest.approx(0.2, rel=0.15)
    assert dirs.std() == pytest.approx(math.radians(10), rel=0.15)
    # correlation at one time constant = exp(-1)
    lag = 500
    rho = np.corrcoef(speeds[:-lag], speeds[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1), abs=0.1)
