"""Turbulence in the sea model: per-axis first-order Gauss-Markov statistics,
its own seeded stream (off: the drift and every other stream unchanged),
SIM_CUR_TB_* plumbing and refusal of bad values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.cli import main as sitl_main
from sitl.dynamics import Plant, initial_state
from sitl.environment import Environment
from sitl.noise import NormalStream
from sitl.params import SimParamError
from sitl.sea import CurrentSettings, Sea
from sitl.server import SimServer
from sitl.vehicle import load_vehicle

DT_S = 0.01


def turbulence_samples(settings: CurrentSettings, steps: int, seed=7) -> np.ndarray:
    sea = Sea(settings, seed=seed)
    return np.array([sea.update((k + 1) * DT_S, DT_S) for k in range(steps)])


def correlation_time_s(x: np.ndarray, lag_steps: int) -> float:
    """T from the autocorrelation at one lag: rho = exp(-lag dt / T)."""
    x = x - x.mean()
    rho = float(np.dot(x[:-lag_steps], x[lag_steps:]) / np.dot(x, x))
    return -lag_steps * DT_S / math.log(rho)


def test_turbulence_has_the_configured_std_and_correlation_time_per_axis():
    s = CurrentSettings(base_ned_m_s=(0.2, 0.1, 0.0), turb_h_sigma_m_s=0.05, turb_v_sigma_m_s=0.02,
                        turb_time_constant_s=2.0)
    v = turbulence_samples(s, 200_000)                 # 2000 s at 100 Hz: 1000 correlation times
    # About 500 independent samples per axis (T_total / 2T): the std's sampling error is
    # 1/sqrt(2 * 500) = 3.2 %, so 12 % is ~4 standard errors; the mean's error is sigma / sqrt(500).
    for axis, base, sigma in ((0, 0.2, 0.05), (1, 0.1, 0.05), (2, 0.0, 0.02)):
        assert v[:, axis].mean() == pytest.approx(base, abs=4 * sigma / math.sqrt(500))
        assert v[:, axis].std() == pytest.approx(sigma, rel=0.12)
        # rho at one correlation time = exp(-1); its sampling std here (Bartlett) is ~0.024,
        # ~7 % on T: 25 % is more than 3 standard errors. A white or a 10x slower process fails.
        assert correlation_time_s(v[:, axis], 200) == pytest.approx(2.0, rel=0.25)
    # Independent axes: cross-correlation within ~4 standard errors of 0 (1/sqrt(500) = 0.045).
    assert abs(np.corrcoef(v[:, 0], v[:, 1])[0, 1]) < 0.18
    assert abs(np.corrcoef(v[:, 0], v[:, 2])[0, 1]) < 0.18


def test_turbulence_statistics_do_not_depend_on_the_step():
    s = CurrentSettings(turb_h_sigma_m_s=0.05, turb_v_sigma_m_s=0.05, turb_time_constant_s=2.0)
    sea = Sea(s, seed=1)
    coarse = np.array([sea.update((k + 1) * 0.1, 0.1) for k in range(20_000)])   # 2000 s at 10 Hz
    assert coarse[:, 2].std() == pytest.approx(0.05, rel=0.12)
    x = coarse[:, 2] - coarse[:, 2].mean()
    rho = float(np.dot(x[:-20], x[20:]) / np.dot(x, x))                            # lag 2 s
    assert rho == pytest.approx(math.exp(-1), abs=0.1)


def test_off_the_drift_is_unchanged_and_the_turbulence_stream_untouched():
    """Turbulence off reproduces the drift-only model draw for draw (its definition, written out
    here from the sea's own stream); on, the drift's sequence is the same, the turbulence added."""
    drift = dict(base_ned_m_s=(0.3, -0.1, 0.05), gm_speed_sigma_m_s=0.1,
                 gm_direction_sigma_rad=math.radians(20), gm_time_constant_s=3.0)
    seed = np.random.SeedSequence(11)
    off = Sea(CurrentSettings(**drift), seed)
    on = Sea(CurrentSettings(**drift, turb_h_sigma_m_s=0.05, turb_v_sigma_m_s=0.03), seed)
    reference = NormalStream(np.random.SeedSequence(11))
    a = math.exp(-DT_S / 3.0)
    k = math.sqrt(1 - a * a)
    dv = dbeta = 0.0
    for step in range(2000):
        dv = a * dv + 0.1 * k * reference.next()
        dbeta = a * dbeta + math.radians(20) * k * reference.next()
        speed, beta = math.hypot(0.3, -0.1) + dv, math.atan2(-0.1, 0.3) + dbeta
        t = (step + 1) * DT_S
        assert off.update(t, DT_S) == (speed * math.cos(beta), speed * math.sin(beta), 0.05)
        n, e, d = on.update(t, DT_S)
        tn, te, td = on.turbulence_ned_m_s
        assert (n - tn, e - te, d - td) == pytest.approx(off.current, abs=1e-15)
    assert off.turbulence_ned_m_s == (0.0, 0.0, 0.0)
    assert off._turb_noise._i == 0 and not off._turb_noise._buf       # never drawn from
    assert on.turbulence_ned_m_s != (0.0, 0.0, 0.0)


def test_switched_off_it_decays_with_its_correlation_time():
    s = CurrentSettings(turb_h_sigma_m_s=0.1, turb_v_sigma_m_s=0.1, turb_time_constant_s=1.0)
    sea = Sea(s, seed=2)
    for k in range(500):
        sea.update((k + 1) * DT_S, DT_S)
    start = sea.turbulence_ned_m_s
    s.turb_h_sigma_m_s = s.turb_v_sigma_m_s = 0.0
    for k in range(100):                                              # 1 s = one correlation time
        sea.update(5.0 + (k + 1) * DT_S, DT_S)
    assert sea.turbulence_ned_m_s == pytest.approx([c * math.exp(-1.0) for c in start], rel=1e-9)


def server(seed: int, **current) -> SimServer:
    env = Environment()
    plant = Plant(load_vehicle("arctic", env), env)
    return SimServer(plant, initial_state((0, 0, 5.0)), ("127.0.0.1", 0), seed=seed,
                     current=CurrentSettings(**current), settle_s=0.0)


def truth_after(s: SimServer, frames: int) -> list:
    for _ in range(frames):
        s.advance()
    return list(s.x)


def test_turbulence_repeats_from_the_seed_and_moves_the_vehicle():
    turb = dict(turb_h_sigma_m_s=0.2, turb_v_sigma_m_s=0.1, turb_time_constant_s=2.0)
    a, b, c, calm = server(3, **turb), server(3, **turb), server(4, **turb), server(3)
    xa = truth_after(a, 250)                                          # 5 s
    assert xa == truth_after(b, 250)                                  # same seed: bit for bit
    assert xa != truth_after(c, 250)                                  # another seed: another sea
    assert abs(xa[2] - truth_after(calm, 250)[2]) > 1e-4              # the vertical part moves it


def test_sim_cur_tb_params_reach_the_sea_and_bad_values_are_refused():
    s = server(0)
    assert (s.params.get("SIM_CUR_TB_H"), s.params.get("SIM_CUR_TB_V"), s.params.get("SIM_CUR_TB_TAU")) == (0, 0, 5)
    s.params.set("SIM_CUR_TB_H", 0.05, "test")
    s.params.set("SIM_CUR_TB_V", 0.025, "test")
    s.params.set("SIM_CUR_TB_TAU", 8.0, "test")
    st = s.sea.settings
    assert (st.turb_h_sigma_m_s, st.turb_v_sigma_m_s, st.turb_time_constant_s) == (0.05, 0.025, 8.0)
    for name, bad in (("SIM_CUR_TB_H", -0.1), ("SIM_CUR_TB_H", math.nan), ("SIM_CUR_TB_V", 5.0),
                      ("SIM_CUR_TB_TAU", 0.0), ("SIM_CUR_TB_TAU", math.inf)):
        with pytest.raises(SimParamError):
            s.params.set(name, bad, "test")
    assert (st.turb_h_sigma_m_s, st.turb_v_sigma_m_s, st.turb_time_constant_s) == (0.05, 0.025, 8.0)


@pytest.mark.parametrize("text", ["-0.1,0,5", "0.05,0.02,0", "0.05,nan,5", "0.05,0.02"])
def test_sitl_refuses_a_bad_current_turb_option(text, capsys):
    if text.count(",") < 2:
        with pytest.raises(SystemExit):
            sitl_main([f"--current-turb={text}"])
        return
    assert sitl_main(["--sim", "127.0.0.1:0", f"--current-turb={text}"]) == 2
    assert "SIM_CUR_TB_" in capsys.readouterr().err
