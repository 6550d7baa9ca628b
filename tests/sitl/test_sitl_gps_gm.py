"""sitl's GPS error correlated in time: first-order Gauss-Markov per axis plus white noise."""

import math

import numpy as np
import pytest

from sitl.environment import Environment
from sitl.sensors import Channel, SensorConfigError, SensorSuite


def _series(seed, n, white=0.5, gm=2.0, tau_s=60.0):
    ch = Channel("gps", 3, 5.0, [white] * 3, seed, gm_sigma=gm, gm_tau_s=tau_s)
    return np.array([ch.measure([0.0, 0.0, 0.0]) for _ in range(n)])


def test_the_error_has_the_documented_spread_and_correlation_time():
    x = np.concatenate([_series(s, 30_000) for s in range(3)], axis=1)       # 9 axes, 100 tau each
    assert x.std() == pytest.approx(math.hypot(0.5, 2.0), rel=0.12)
    lag = 300                                                                # one correlation time at 5 Hz
    rho = np.mean([np.corrcoef(c[:-lag], c[lag:])[0, 1] for c in x.T])
    assert rho == pytest.approx(math.exp(-1.0), abs=0.12)


def test_waiting_at_the_surface_does_not_average_it_away():
    """20 s of fixes (100) average white noise down tenfold; a correlated error stays."""
    means = np.array([_series(s, 100).mean(axis=0) for s in range(40)]).ravel()
    assert means.std() > 1.5                                                 # ~2 m, the correlated part
    white = np.array([_series(s, 100, gm=0.0).mean(axis=0) for s in range(40)]).ravel()
    assert white.std() < 0.1


def test_a_correlated_error_needs_a_correlation_time():
    with pytest.raises(SensorConfigError):
        Channel("gps", 3, 5.0, 0.5, 0, gm_sigma=1.0, gm_tau_s=0.0)


def test_a_vehicle_files_gps_section_sets_the_correlated_error():
    env = Environment()
    cfg = {"gps": {"rate_hz": 5, "noise_h_m": 0.7, "noise_v_m": 1.4, "gm_h_m": 2.0, "gm_v_m": 3.75,
                   "gm_tau_s": 300.0}}
    suite = SensorSuite(cfg, env, 0)
    assert suite.gps_h_std_m == pytest.approx(math.hypot(0.7, 2.0))     # eph reports the whole error
    assert suite.gps._gm_phi == pytest.approx(math.exp(-0.2 / 300.0))
    assert SensorSuite({"gps": {"noise_h_m": 2.1}}, env, 0).gps._gm is None   # white only by default
