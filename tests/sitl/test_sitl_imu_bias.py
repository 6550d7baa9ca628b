"""sitl's IMU bias: bounded first-order Gauss-Markov about the turn-on bias when a correlation time is
given (the ADIS16448 model of rotors_simulator's gazebo_imu_plugin), the unbounded random walk without."""

import math

import numpy as np
import pytest

from sitl.environment import Environment
from sitl.sensors import Channel, SensorConfigError, SensorSuite
from sitl.vehicle import load_vehicle

RATE_HZ, RW, TAU_S = 50.0, 0.006, 300.0


def _bias_paths(tau_s: float, seconds: float, channels: int = 40, turn_on: float = 0.0, rate_hz: float = 1.0):
    """The bias of ``channels`` noiseless 3-axis accelerometers at rest, one row per sample (the
    discrete process is exact at any rate: 1 Hz keeps the test short)."""
    chans = [Channel("accel", 3, rate_hz, 0.0, seed, bias_rw=RW, bias_tau_s=tau_s, turn_on_bias_sigma=turn_on)
             for seed in range(channels)]
    base = np.concatenate([c.bias for c in chans])
    n = int(seconds * rate_hz)
    return base, np.array([np.concatenate([c.measure([0.0] * 3) for c in chans]) for _ in range(n)])


def test_a_correlation_time_bounds_the_bias_at_the_documented_spread():
    """From 0, the spread is steady sqrt(1 - exp(-2 t / tau)) with steady = RW sqrt(tau / 2) (0.073 m/s^2)."""
    _, b = _bias_paths(TAU_S, 4 * TAU_S)
    steady = RW * math.sqrt(TAU_S / 2.0)
    for t_s in (TAU_S / 2, 2 * TAU_S, 4 * TAU_S):
        assert b[int(t_s) - 1].std() == pytest.approx(steady * math.sqrt(1 - math.exp(-2 * t_s / TAU_S)), rel=0.2)
    # the random walk with the same density keeps growing, RW sqrt(t): 2.8x the bound at 4 tau
    _, walk = _bias_paths(0.0, 4 * TAU_S)
    assert walk[-1].std() == pytest.approx(RW * math.sqrt(4 * TAU_S), rel=0.2)
    assert walk[-1].std() > 2.0 * b[-1].std()


def test_the_bias_starts_at_the_turn_on_bias():
    base, b = _bias_paths(TAU_S, 0.02, turn_on=0.02, rate_hz=RATE_HZ)    # one 50 Hz sample
    assert np.abs(base).max() > 0.02                                        # a turn-on bias was drawn
    step = RW * math.sqrt(TAU_S / 2.0 * (1.0 - math.exp(-2.0 / (RATE_HZ * TAU_S))))   # 8.5e-4
    assert np.abs(b[0] - base).max() < 5 * step                             # the walk starts from 0
    ch = Channel("accel", 1, RATE_HZ, 0.0, 0, bias_rw=0.0, bias_tau_s=TAU_S, bias=0.05)
    assert ch.measure([0.0]) == [pytest.approx(0.05)]                       # no walk: a fixed bias stays


def test_a_negative_correlation_time_is_refused():
    with pytest.raises(SensorConfigError):
        Channel("accel", 3, RATE_HZ, 0.0, 0, bias_rw=RW, bias_tau_s=-1.0)


def test_the_arctic_imu_follows_its_cited_model():
    imu = load_vehicle("arctic").sensors["imu"]
    assert imu["accel_bias_correlation_time_s"] == 300 and imu["gyro_bias_correlation_time_s"] == 1000
    suite = SensorSuite(load_vehicle("arctic").sensors, Environment(), 0)
    assert suite.accel._bias_phi == pytest.approx(math.exp(-1.0 / (RATE_HZ * 300.0)))
    assert suite.gyro._bias_phi == pytest.approx(math.exp(-1.0 / (RATE_HZ * 1000.0)))
