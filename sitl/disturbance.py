"""Seed 003 section 5's time-varying environmental disturbance, a body-frame wrench.

    d_wu = F_u (1 + 0.35 sin(0.2 t) + 0.15 cos(0.5 t))
    d_wv = F_v (1 + 0.2 sin(0.1 t) + 0.3 cos(0.4 t))
    d_wr = N_r (1 + 0.1 sin(0.5 t) + 0.3 cos(0.3 t))

The time factors are the paper's; its amplitudes were lost in the text
extraction (they read "11 12", "26 17.79", "950 636": numerators over the
ship's m_u, m_v, m_r). The amplitudes used are F_u = 1.1e4 N, F_v = 2.6e4 N,
N_r = 9.5e4 N m (the numerators in kN, kN and 100 N m); docs/EXPERIMENTS.md
gives the reasoning.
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
