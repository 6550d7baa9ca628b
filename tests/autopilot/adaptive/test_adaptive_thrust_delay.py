"""The thrust-delay scan (autopilot/adaptive/thrust_delay.py) against sitl's plant with its dead time altered."""

import dataclasses
import math

import numpy as np
import pytest

from autopilot.adaptive.thrust_delay import ThrustDelayEstimator
from autopilot.control.allocation import Allocator, load_frame
from autopilot.coordination.faults import sent_wrench
from tools.harness import REPO

VEHICLE = REPO / "params" / "vehicles" / "arctic.yaml"
DT = 0.02
SAMPLE_S = 0.5


def scan(dead_time_s: float, moments_nm, duration_s: float = 240.0, seed: int = 0,
         estimator: ThrustDelayEstimator | None = None):
    """sitl's Arctic plant at hover with its horizontal dead time set to ``dead_time_s``, yawed by
    ``moments_nm(t)`` through the allocator; the estimator sees the moment sent and a noisy gyro rate."""
    from sitl.dynamics import Plant, initial_state
    from sitl.environment import Environment
    from sitl.thrusters import ThrusterBank
    from sitl.vehicle import load_vehicle

    env = Environment()
    vehicle = load_vehicle(VEHICLE, env)
    vehicle = dataclasses.replace(vehicle, thrusters=tuple(
        dataclasses.replace(t, delay_s=dead_time_s) if t.delay_s > 0 else t for t in vehicle.thrusters))
    plant, bank = Plant(vehicle, env), ThrusterBank(vehicle)
    alloc = Allocator(load_frame(VEHICLE))
    est = estimator or ThrustDelayEstimator()
    rng = np.random.default_rng(seed)
    x = list(map(float, initial_state((0.0, 0.0, 10.0))))
    out = None
    every = round(SAMPLE_S / DT)
    for frame in range(int(round(duration_s / DT))):
        t = frame * DT
        if frame % every == 0:
            rate = x[12] + float(rng.normal(0.0, math.radians(0.14)))      # the ADIS16448's gyro, per sample
            out = est.update(t, rate) or out
        commands = alloc.allocate((0.0, 0.0, 0.0, 0.0, 0.0, moments_nm(t)))[0]
        est.observe(t, sent_wrench(alloc, commands)[5], DT)
        for _ in range(2):                                                  # physics at 100 Hz
            x = plant.step(x, bank.step(commands), 0.01)
    return out


def steps(seed=1, hold_s=(2.0, 8.0), level_nm=8.0):
    """A random sequence of yaw-moment steps (a turn now and then, as a survey's)."""
    rng = np.random.default_rng(seed)
    times, levels, t = [], [], 0.0
    while t < 1000.0:
        times.append(t)
        levels.append(float(rng.uniform(-level_nm, level_nm)))
        t += float(rng.uniform(*hold_s))
    return lambda t: levels[int(np.searchsorted(times, t, side="right")) - 1]


@pytest.mark.parametrize("dead_time_s", [2.5, 3.0, 3.5])
def test_the_scan_finds_the_plants_dead_time_plus_the_rotor_lag(dead_time_s):
    est = scan(dead_time_s, steps())
    assert est is not None and est.confident
    assert est.delay_s == pytest.approx(dead_time_s + 0.1, abs=0.12)      # sitl's 0.1 s rotor lag


def test_no_confidence_without_excitation():
    """A steady moment says nothing of the delay: the estimate is not trusted."""
    est = scan(3.0, lambda t: 5.0, duration_s=120.0)
    assert est is not None and not est.confident


def test_a_gap_in_the_record_is_not_regressed():
    est = ThrustDelayEstimator()
    est.observe(0.0, 1.0, 0.02)
    assert est.update(0.5, 0.0) is None
    assert est.update(1.0, 0.0) is None              # no history over the scan's reach yet
    assert est.n_samples == 0


def test_bad_settings_are_refused():
    with pytest.raises(ValueError):
        ThrustDelayEstimator(delay_min_s=3.0, delay_max_s=2.0)
