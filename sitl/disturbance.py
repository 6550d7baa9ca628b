"""The seed papers' time-varying environmental disturbances, as body-frame wrenches.

Seed 003 section 5's:

    d_wu = F_u (1 + 0.35 sin(0.2 t) + 0.15 cos(0.5 t))
    d_wv = F_v (1 + 0.2 sin(0.1 t) + 0.3 cos(0.4 t))
    d_wr = N_r (1 + 0.1 sin(0.5 t) + 0.3 cos(0.3 t))

The time factors are the paper's; its amplitudes were lost in the text
extraction (they read "11 12", "26 17.79", "950 636": numerators over the
ship's m_u, m_v, m_r). The amplitudes used are F_u = 1.1e4 N, F_v = 2.6e4 N,
N_r = 9.5e4 N m (the numerators in kN, kN and 100 N m); docs/EXPERIMENTS.md
gives the reasoning.

Seed 002 section 5.1's f = [f1, 0, 0, f2, f3] on [surge, sway, heave, pitch, yaw], on the left of
M v' + C v + D v + G + f = tau, so the wrench on the vehicle is -f:

    f1 = exp(-7/5 t) + exp(-6/7 t) + 3 (N), f2 = exp(-3/2 t) + 5 (N m), f3 = exp(-t) + 4 (N m)

The extraction printed "exp(7/5 t)", "exp(6 7 t)", "exp(3/2 t)", "exp(t)": the exponents are read as
negative (decaying to a steady 3 N, 5 N m, 4 N m; growing ones would reach 1e30 N within the run).
"""

from __future__ import annotations

import math

SEED003_AMPLITUDES = (1.1e4, 2.6e4, 9.5e4)      # F_u (N), F_v (N), N_r (N m)


def seed003_wrench(t_s: float, amplitudes=SEED003_AMPLITUDES, scale: float = 1.0) -> tuple[float, ...]:
    """Body wrench [X, Y, Z, K, M, N] of the disturbance at time t_s."""
    fu, fv, nr = (scale * a for a in amplitudes)
    return (fu * (1.0 + 0.35 * math.sin(0.2 * t_s) + 0.15 * math.cos(0.5 * t_s)),
            fv * (1.0 + 0.2 * math.sin(0.1 * t_s) + 0.3 * math.cos(0.4 * t_s)),
            0.0, 0.0, 0.0,
            nr * (1.0 + 0.1 * math.sin(0.5 * t_s) + 0.3 * math.cos(0.3 * t_s)))


def seed002_disturbance(t_s: float, scale: float = 1.0) -> tuple[float, float, float]:
    """Seed 002's f_a = [f1, f2, f3] (surge N, pitch N m, yaw N m) at t_s after its start; 0 before."""
    if t_s < 0.0:
        return (0.0, 0.0, 0.0)
    return (scale * (math.exp(-1.4 * t_s) + math.exp(-6.0 / 7.0 * t_s) + 3.0),
            scale * (math.exp(-1.5 * t_s) + 5.0), scale * (math.exp(-t_s) + 4.0))


def seed002_wrench(t_s: float, scale: float = 1.0) -> tuple[float, ...]:
    """Body wrench [X, Y, Z, K, M, N] = -f of seed 002's disturbance at t_s after its start."""
    f1, f2, f3 = seed002_disturbance(t_s, scale)
    return (-f1, 0.0, 0.0, 0.0, -f2, -f3)
