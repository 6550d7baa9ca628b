"""The loop models of seed 001 and their discretisations.

Both loops of the Arctic AUV are modelled (seed 001 eq. 20, 55) as

    rate / u = K / (tau s + 1) e^(-Td s),    output = integral of rate

with the heading in degrees (rate in deg/s, K in deg/s per control unit, as
the paper reports it, eq. 54) and the depth in centimetres (eq. 59: K = 0.0042
cm/s per unit; read in metres it would need a 6 kg vehicle, docs/EXPERIMENTS.md
and params/frames/arctic.yaml). The control quantity ``u`` is in the paper's
thruster-command units. Everything here is in those "model units"; the control
laws convert from SI with a scale (``HEADING_SCALE`` = degrees per radian,
``DEPTH_SCALE`` = centimetres per metre).

Three discrete forms are used, sampled with a zero-order hold at T:
- the paper's (eq. 43, 58): y_k = -a1 y_k-1 - a2 y_k-2 + b1 u_k-1-d, with
  tau = T / -ln(a2) (eq. 46) and K = (1/T) b1 / (1 - a2) (eq. 47). This is
  not the exact hold equivalent (the identification study, docs/REFERENCES.md);
- the exact one, with two b terms (``zoh_coefficients``);
- the rate model, exact for this plant: r_k = a r_k-1 + b u_k-1-d with
  a = exp(-T/tau), b = K (1 - a).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DEG_PER_RAD = 180.0 / math.pi
HEADING_SCALE = DEG_PER_RAD   # model units per SI unit: heading in degrees (paper's K)
DEPTH_SCALE = 100.0           # depth in centimetres (the paper's depth K, eq. 59)


@dataclass(frozen=True)
class LoopModel:
    """rate/u = K / (tau_s s + 1) e^(-delay_s s); output = integral of rate (model units)."""

    K: float
    tau_s: float
    delay_s: float = 0.0


# Offline identification results of seed 001 (eq. 54 and eq. 59, Tables 2-5).
NOMINAL_HEADING = LoopModel(K=0.0286, tau_s=3.3531, delay_s=3.0)
NOMINAL_DEPTH = LoopModel(K=0.0042, tau_s=0.4965, delay_s=0.0)


def tau_from_a2(a2: float, sample_s: float) -> float:
    """seed 001 eq. 46: tau = T / -ln(a2); NaN unless 0 < a2 < 1."""
    if not (0.0 < a2 < 1.0):
        return math.nan
    return sample_s / -math.log(a2)


def gain_from_b1(b1: float, a2: float, sample_s: float) -> float:
    """seed 001 eq. 47: K = (1/T) b1 / (1 - a2) (the form the paper's numbers satisfy)."""
    if not (a2 < 1.0):
        return math.nan
    return b1 / (sample_s * (1.0 - a2))


def paper_coefficients(K: float, tau_s: float, sample_s: float) -> tuple[float, float, float]:
    """(a1, a2, b1) of eq. 58 consistent with eqs. 46-47: a2 = e^(-T/tau), a1 = -(1 + a2), b1 = K T (1 - a2)."""
    a2 = math.exp(-sample_s / tau_s)
    return -(1.0 + a2), a2, K * sample_s * (1.0 - a2)


def zoh_coefficients(K: float, tau_s: float, sample_s: float) -> tuple[float, float, float, float]:
    """Exact zero-order-hold equivalent of K / (s (tau s + 1)): (a1, a2, b1, b2).

    y_k = -a1 y_k-1 - a2 y_k-2 + b1 u_k-1-d + b2 u_k-2-d, with the poles 1 and
    p = e^(-T/tau); b1 + b2 = K T (1 - p), so K = (b1 + b2) / (T (1 - a2)).
    """
    p = math.exp(-sample_s / tau_s)
    b1 = K * (sample_s - tau_s * (1.0 - p))
    b2 = K * (tau_s * (1.0 - p) - sample_s * p)
    return -(1.0 + p), p, b1, b2


def rate_coefficients(K: float, tau_s: float, sample_s: float) -> tuple[float, float]:
    """Exact (a, b) of the rate model r_k = a r_k-1 + b u_k-1-d."""
    a = math.exp(-sample_s / tau_s)
    return a, K * (1.0 - a)


def rate_model_params(a: float, b: float, sample_s: float) -> tuple[float, float]:
    """(K, tau) of r_k = a r_k-1 + b u_k-1-d: tau = -T/ln a, K = b / (1 - a)."""
    if not (0.0 < a < 1.0):
        return math.nan, math.nan
    return b / (1.0 - a), sample_s / -math.log(a)


def zoh_step(y: float, rate: float, u: float, h_s: float, K: float, tau_s: float) -> tuple[float, float]:
    """Exact propagation of y' = rate, tau rate' = -rate + K u over h_s with u held."""
    p = math.exp(-h_s / tau_s)
    one_p = 1.0 - p
    return (y + tau_s * one_p * rate + K * (h_s - tau_s * one_p) * u,
            p * rate + K * one_p * u)


def simulate_discrete(K: float, tau_s: float, sample_s: float, delay_steps: int, u: np.ndarray,
                      y0: float = 0.0, rate0: float = 0.0, u_before: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Sampled response (y_k, r_k), k = 0..N-1, of the delayed model to u_k held over [kT, (k+1)T).

    The plant sees u_(k-d) over [kT, (k+1)T); inputs before the record are ``u_before``.
    """
    u = np.asarray(u, dtype=float)
    n = len(u)
    p = math.exp(-sample_s / tau_s)
    one_p = 1.0 - p
    gy = K * (sample_s - tau_s * one_p)
    gr = K * one_p
    fy = tau_s * one_p
    ys = np.empty(n)
    rs = np.empty(n)
    y, r = float(y0), float(rate0)
    for k in range(n):
        ys[k] = y
        rs[k] = r
        uk = u[k - delay_steps] if k >= delay_steps else u_before
        y, r = y + fy * r + gy * uk, p * r + gr * uk
    return ys, rs
