"""`auv bench nav` flies sitl's own sensors, and its dead-reckoning baseline runs on the same samples."""

import math

import numpy as np
import pytest

from sitl.vehicle import load_vehicle
from tools.bench import nav as B

SEED, DISTANCE_M = 3, 60.0      # a 130 s survey: enough samples for the statistics, short for CI


@pytest.fixture(scope="module")
def bench():
    return B.run(seed=SEED, distance_m=DISTANCE_M)


def test_the_bench_gyro_is_sitls_adis16448(bench):
    imu = load_vehicle("arctic").sensors["imu"]
    per_sample = imu["gyro_noise_density"] * math.sqrt(imu["rate_hz"])     # 0.137 deg/s
    # the bench's own synthetic noise (0.05 deg/s) would be 2.7x below this
    assert bench["gyro_noise_sd_rad_s"] == pytest.approx(per_sample, rel=0.03)


def test_the_bench_sensors_carry_sitls_biases_rates_and_quantisation():
    truth = B.sitl_sensor_truth(SEED, 20.0)
    imu = load_vehicle("arctic").sensors["imu"]
    g = truth.gyro
    assert np.allclose(g / imu["gyro_quant_rad_s"], np.round(g / imu["gyro_quant_rad_s"]), atol=1e-6)
    assert np.all(np.abs(truth.bg[0]) > 0) and np.all(np.abs(truth.ba) > 0)        # turn-on biases drawn
    assert np.std(np.diff(truth.bg, axis=0)) > 0                                      # and the random walk
    n = len(truth.t)
    assert truth.mag_mask.sum() == pytest.approx(n * 30 / 50, abs=2)                 # TCM 30 Hz
    assert truth.pressure_mask.sum() == pytest.approx(n * 20 / 50, abs=2)            # MS5837 20 Hz
    assert truth.dvl_mask.sum() == pytest.approx(n * 4 / 50, abs=2)                  # DVL 4 Hz
    # another sensor seed, other draws
    assert not np.allclose(B.sitl_sensor_truth(SEED + 1, 20.0).gyro, g)


def test_dead_reckoning_baseline_runs_on_the_same_samples(bench):
    truth = B.sitl_sensor_truth(SEED, DISTANCE_M)
    dr = B.dead_reckon(truth)
    assert bench["dr_drift_m"] == pytest.approx(float(np.linalg.norm(dr[-1] - truth.p[-1, :2])), rel=1e-9)
    other = B.sitl_sensor_truth(SEED + 1, DISTANCE_M)
    assert float(np.linalg.norm(B.dead_reckon(other)[-1] - other.p[-1, :2])) != pytest.approx(bench["dr_drift_m"])
    # the baseline follows the path: within a few metres of the 60 m survey, not lost
    assert np.max(np.linalg.norm(dr - truth.p[:, :2], axis=1)) < 3.0


def test_dead_reckoning_is_exact_on_perfect_sensors():
    prof = B.lawnmower_profile(0.02, B.KNOT_M_S, leg_m=200.0, spacing_m=20.0, distance_m=30.0, depth_m=5.0)
    truth = B.make_truth(*prof, B.SensorNoise.perfect(), np.random.default_rng(0), dvl_every=1)
    dr = B.dead_reckon(truth)
    # zero-order hold of the exact velocity over 20 ms steps: the trapezoid-vs-rectangle error only
    assert np.max(np.linalg.norm(dr - truth.p[:, :2], axis=1)) < 0.02
