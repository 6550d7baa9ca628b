"""The four-beam DVL: beams meet the seabed, lock per beam (range, steep slopes), velocity from >= 3 beams,
noise a fraction of speed plus a floor; the altitude follows the bottom."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.bathymetry import SlopedBottom
from sitl.dvl import JanusDvl
from sitl.dynamics import initial_state
from sitl.environment import Environment
from sitl.sensors import SensorSuite

LEVEL = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
FLAT = SlopedBottom(slope=0.0, ripple_m=0.0)


def env_with(bottom, mean_m=20.0):
    return Environment(seafloor_depth_m=mean_m, bottom=bottom)


def test_level_over_a_flat_bottom_every_beam_locks_at_the_altitude():
    dvl = JanusDvl(max_altitude_m=75.0)
    ping = dvl.ping(env_with(FLAT), (0.0, 0.0, 5.0), LEVEL)
    assert ping.locked == (True,) * 4
    assert ping.ranges_m == pytest.approx([15.0 / math.cos(math.radians(30))] * 4, abs=1e-3)
    assert ping.altitude_m == pytest.approx(15.0, abs=1e-3)
    far = dvl.ping(env_with(FLAT, 100.0), (0.0, 0.0, 5.0), LEVEL)          # 95 m > 75 m: out of range
    assert far.n_locked == 0 and math.isnan(far.altitude_m)


def test_beams_meet_the_rippled_bottom_where_it_is():
    env = env_with(SlopedBottom(slope=0.05, slope_dir_deg=20.0, ripple_m=1.5, wavelength_m=12.0))
    dvl = JanusDvl()
    ping = dvl.ping(env, (3.0, -2.0, 12.0), LEVEL)
    for d, s in zip(dvl.beams_body, ping.ranges_m):
        n, e, z = 3.0 + s * d[0], -2.0 + s * d[1], 12.0 + s * d[2]
        assert z == pytest.approx(env.bottom_depth_m(n, e), abs=1e-3)


def test_lock_is_lost_on_the_beams_looking_down_a_steep_slope():
    # 45 deg slope falling away to the north: the two forward beams graze (incidence ~69 deg > 60)
    ping = JanusDvl().ping(env_with(SlopedBottom(slope=1.0, slope_dir_deg=0.0, ripple_m=0.0)),
                           (0.0, 0.0, 15.0), LEVEL)
    assert ping.locked == (False, True, True, False)          # azimuths 45, 135, 225, 315
    assert JanusDvl().solve(ping, [0.5, 0.0, 0.0], [0.0] * 4) is None   # two beams: no velocity
    # a gentle slope keeps them all
    gentle = JanusDvl().ping(env_with(SlopedBottom(slope=0.2, slope_dir_deg=0.0, ripple_m=0.0)),
                             (0.0, 0.0, 15.0), LEVEL)
    assert gentle.n_locked == 4


def test_velocity_from_three_beams():
    # slope down toward north-east: only the north-east beam grazes
    env = env_with(SlopedBottom(slope=1.0, slope_dir_deg=45.0, ripple_m=0.0))
    dvl = JanusDvl(noise_m_s=0.01)
    ping = dvl.ping(env, (0.0, 0.0, 15.0), LEVEL)
    assert ping.locked == (False, True, True, True)
    truth = [0.5, -0.2, 0.05]
    v, var3 = dvl.solve(ping, truth, [0.0] * 4)
    assert v == pytest.approx(truth, abs=1e-12)                 # exact without noise
    _, var4 = dvl.solve(dvl.ping(env_with(FLAT), (0.0, 0.0, 15.0), LEVEL), truth, [0.0] * 4)
    assert var4 == pytest.approx(0.01 ** 2)                     # four beams: the YAML's noise_m_s
    assert var3 > var4                                          # three beams: a less certain fix


def test_noise_is_a_fraction_of_speed_plus_a_floor():
    dvl = JanusDvl(noise_m_s=0.005, noise_frac=0.01)
    ping = dvl.ping(env_with(FLAT), (0.0, 0.0, 5.0), LEVEL)
    rng = np.random.default_rng(1)
    for speed in (0.0, 2.0):
        truth = [speed, 0.0, 0.0]
        out = np.array([dvl.solve(ping, truth, rng.standard_normal(4).tolist())[0] for _ in range(4000)])
        sd = (0.005 + 0.01 * speed)
        assert out[:, 0].mean() == pytest.approx(speed, abs=4 * sd / math.sqrt(4000))
        assert out[:, 0].std() == pytest.approx(sd, rel=0.06)
        assert out[:, 1].std() == pytest.approx(sd, rel=0.06)


def run(suite, x, frames, t0=0.0):
    return [suite.sample(t0 + k * 0.02, x, lambda: [0.0] * 6) for k in range(frames)]


def test_the_sensor_frame_follows_the_bottom_and_loses_velocity_with_three_beams_gone():
    cfg = {"dvl": {"rate_hz": 5, "noise_m_s": 0.0, "min_altitude_m": 0.3, "max_altitude_m": 75.0}}
    env = env_with(SlopedBottom(slope=0.1, slope_dir_deg=0.0, ripple_m=0.0))
    suite = SensorSuite(cfg, env, seed=0)
    x = initial_state((0.0, 0.0, 10.0)).tolist()
    x[7] = 0.4
    frames = [f for f in run(suite, x, 50) if f.dvl_new]
    assert frames and all(f.dvl_bottom_lock and f.dvl_beams_locked == 4 for f in frames)
    assert frames[-1].dvl_velocity_m_s == pytest.approx([0.4, 0.0, 0.0], abs=1e-9)
    assert frames[-1].altitude_m == pytest.approx(10.0, abs=0.05)
    x[0] = 50.0                                                   # 5 m deeper bottom there
    f = [f for f in run(suite, x, 50, t0=1.0) if f.dvl_new][-1]
    assert f.altitude_m == pytest.approx(15.0, abs=0.05)
    env.bottom = SlopedBottom(slope=1.0, slope_dir_deg=0.0, ripple_m=0.0)   # steep: two beams graze
    f = [f for f in run(suite, x, 50, t0=2.0) if f.dvl_new][-1]
    assert not f.dvl_bottom_lock and f.dvl_beams_locked == 2 and math.isnan(f.dvl_velocity_m_s[0])
    assert math.isfinite(f.altitude_m)                            # the range stays: two beams see the bottom
    x[2] = env.bottom_depth_m(x[0], x[1]) - 0.1                  # 0.1 m off the bottom: too close
    env.bottom = FLAT
    env.seafloor_depth_m = x[2] + 0.1
    f = [f for f in run(suite, x, 50, t0=3.0) if f.dvl_new][-1]
    assert f.dvl_too_close and math.isnan(f.altitude_m)
