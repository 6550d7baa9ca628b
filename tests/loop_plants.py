"""The notes' continuous loop plants, simulated exactly, for the adaptive tests.

the identification study, docs/REFERENCES.md: heading psi/u = K / (s (tau s + 1)) e^(-3 s)
with K = 0.0286 deg/s per unit, tau = 3.35 s; depth w/u = K / (tau s + 1)
with K = 0.0042, tau = 0.4965 s. The plant is propagated exactly (zero-order
hold) at a fine step; the controller runs at its own period with the input
held between updates and delayed by a whole number of fine steps, so the
sampled record is exact. Its own exactness is tested in
tests/autopilot/adaptive/test_loop_plants.py.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from autopilot.adaptive.models import zoh_step

HEADING = dict(K=0.0286, tau_s=3.35, delay_s=3.0)
DEPTH = dict(K=0.0042, tau_s=0.4965, delay_s=0.0)


@dataclass
class Record:
    t: np.ndarray        # sample times, s
    y: np.ndarray        # measured output (deg or m), noisy
    rate: np.ndarray     # measured rate, noisy
    u: np.ndarray        # control computed at t[k], held over [t[k], t[k+1])
    y_true: np.ndarray
    rate_true: np.ndarray
    ref: np.ndarray


def simulate_loop(control: Callable[[int, float, float, float, float], float], reference: Callable[[float], float],
                  duration_s: float, K: float, tau_s: float, delay_s: float, control_dt_s: float = 0.5,
                  fine_dt_s: float = 0.01, y_noise: float = 0.0, rate_noise: float = 0.0,
                  u_limit: float = math.inf, seed: int = 0, y0: float = 0.0,
                  disturbance: Callable[[float], float] | None = None) -> Record:
    """Closed loop: ``control(k, t, ref, y_meas, rate_meas) -> u``; u clipped to +/- u_limit.

    ``disturbance(t)`` adds to the plant input (in control units), undelayed.
    """
    rng = np.random.default_rng(seed)
    sub = int(round(control_dt_s / fine_dt_s))
    nd = int(round(delay_s / fine_dt_s))
    n = int(round(duration_s / control_dt_s))
    buf = [0.0] * nd                        # inputs in flight through the transport delay
    y, r = y0, 0.0
    out = {k: np.empty(n) for k in ("t", "y", "rate", "u", "y_true", "rate_true", "ref")}
    head = 0
    for k in range(n):
        t = k * control_dt_s
        ym = y + rng.normal(0.0, y_noise) if y_noise else y
        rm = r + rng.normal(0.0, rate_noise) if rate_noise else r
        ref = reference(t)
        u = float(np.clip(control(k, t, ref, ym, rm), -u_limit, u_limit))
        for key, v in (("t", t), ("y", ym), ("rate", rm), ("u", u), ("y_true", y), ("rate_true", r), ("ref", ref)):
            out[key][k] = v
        for j in range(sub):
            if nd:
                u_plant = buf[head]
                buf[head] = u
                head = (head + 1) % nd
            else:
                u_plant = u
            if disturbance is not None:
                u_plant += disturbance(t + j * fine_dt_s)
            y, r = zoh_step(y, r, u_plant, fine_dt_s, K, tau_s)
    return Record(**out)


def pd_control(kp: float, kd: float, dither: float = 0.0, seed: int = 1):
    """The paper's PD with rate feedback (eq. 37), plus an optional PRBS dither on u."""
    rng = np.random.default_rng(seed)
    state = {"d": dither}

    def law(k, t, ref, y, rate):
        if dither and k % 4 == 0:
            state["d"] = dither * (1 if rng.random() < 0.5 else -1)
        return kp * (ref - y) - kd * rate + (state["d"] if dither else 0.0)
    return law


def square_reference(amplitude: float, period_s: float, offset: float = 0.0):
    return lambda t: offset + (amplitude if (t // (period_s / 2)) % 2 == 0 else -amplitude)


def heading_record(duration_s: float = 400.0, y_noise: float = 0.3, rate_noise: float = 0.05, seed: int = 0,
                   dither: float = 0.0) -> Record:
    """Closed-loop heading data under the paper's PD (Kp 10, Kd 20), set-point steps of +/- 20 deg."""
    return simulate_loop(pd_control(10.0, 20.0, dither, seed + 100), square_reference(20.0, 80.0), duration_s,
                         y_noise=y_noise, rate_noise=rate_noise, seed=seed, u_limit=1000.0, **HEADING)


def depth_record(duration_s: float = 200.0, y_noise: float = 0.0, rate_noise: float = 0.0, seed: int = 0,
                 dither: float = 100.0) -> Record:
    """Closed-loop depth data under the paper's depth PD (Kp 60, Kd 40), steps of +/- 1 m, PRBS dither."""
    return simulate_loop(pd_control(60.0, 40.0, dither, seed + 100), square_reference(1.0, 40.0, 3.0), duration_s,
                         y_noise=y_noise, rate_noise=rate_noise, seed=seed, y0=3.0, **DEPTH)
