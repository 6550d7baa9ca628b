"""Batch identification of the loop models, with the delay scan of seed 001.

The delay d (in samples) is the one with the least residual variance over
d = 0..9 (seed 001 Tables 2 and 4). Every fit in a scan uses the same
samples, so the variances compare like with like.

Methods (docs/REFERENCES.md, the identification study, says which survive realistic noise):
- ``fit_angle_arx``: the paper's heading model (eq. 43) on the angle, tau and
  K from eqs. 46-47. Kept to compare: biased under compass noise.
- ``fit_angle_arx2b``: the same with a second b term, the exact hold
  equivalent (needed for the depth loop at T = 0.5 s).
- ``fit_rate_arx``: first order on the measured rate, r_k = a r_k-1 +
  b u_k-1-d: exact for the plant, robust to angle noise.
- ``fit_output_error``: simulation-error fit of (K, tau, initial state) with
  scipy.optimize.least_squares, optionally on angle and rate together and
  with a constant input bias (the residual buoyancy of the depth loop).
- ``fit_fused_arx``: the paper's model on several sensors of the same
  output at once (eq. 36).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter

from .models import gain_from_b1, rate_model_params, tau_from_a2
from .rls import fuse_regressions

DEFAULT_DELAYS = tuple(range(10))


@dataclass(frozen=True)
class ModelFit:
    """One identified model: rate/u = K/(tau s + 1) e^(-d T s), in model units."""

    method: str
    delay_steps: int
    sample_s: float
    K: float
    tau_s: float
    residual_var: float        # V(n): mean square one-step (ARX) or simulation (OE) error
    n: int                     # samples in the criterion
    coeffs: dict = field(default_factory=dict)

    @property
    def delay_s(self) -> float:
        return self.delay_steps * self.sample_s


@dataclass(frozen=True)
class DelayScan:
    """The fits of one method for each candidate delay (seed 001 Tables 2-5)."""

    method: str
    fits: tuple[ModelFit, ...]

    @property
    def best(self) -> ModelFit:
        """The fit of least residual variance (seed 001: the delay is its d)."""
        finite = [f for f in self.fits if math.isfinite(f.residual_var)]
        if not finite:
            raise ValueError(f"{self.method}: no delay gave a finite residual variance")
        return min(finite, key=lambda f: f.residual_var)


def arx_regression(y: np.ndarray, u: np.ndarray, na: int, nb: int, delay_steps: int,
                   k0: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(H, Z) for y_k = -sum a_i y_k-i + sum b_j u_k-j-d over k = k0..N-1 (eq. 34 layout)."""
    y = np.asarray(y, dtype=float)
    u = np.asarray(u, dtype=float)
    if y.shape != u.shape or y.ndim != 1:
        raise ValueError(f"y and u must be 1-D of equal length, got {y.shape} and {u.shape}")
    kmin = max(na, nb + delay_steps)
    k0 = kmin if k0 is None else k0
    if k0 < kmin:
        raise ValueError(f"k0={k0} too small for na={na}, nb={nb}, d={delay_steps} (need >= {kmin})")
    n = len(y)
    if n - k0 < na + nb + 1:
        raise ValueError(f"{n} samples are too few for this model (start {k0})")
    k = np.arange(k0, n)
    cols = [-y[k - i] for i in range(1, na + 1)] + [u[k - j - delay_steps] for j in range(1, nb + 1)]
    return np.column_stack(cols), y[k]


def _lstsq(H: np.ndarray, Z: np.ndarray) -> tuple[np.ndarray, float]:
    theta, *_ = np.linalg.lstsq(H, Z, rcond=None)
    res = Z - H @ theta
    return theta, float(np.mean(res ** 2))


def fit_angle_arx(y, u, delay_steps: int, sample_s: float, k0: int | None = None) -> ModelFit:
    """The paper's model (eq. 43) by least squares; tau, K by eqs. 46-47."""
    H, Z = arx_regression(y, u, 2, 1, delay_steps, k0)
    (a1, a2, b1), v = _lstsq(H, Z)
    return ModelFit("angle_arx", delay_steps, sample_s, gain_from_b1(b1, a2, sample_s), tau_from_a2(a2, sample_s),
                    v, len(Z), {"a1": a1, "a2": a2, "b1": b1})


def fit_angle_arx2b(y, u, delay_steps: int, sample_s: float, k0: int | None = None) -> ModelFit:
    """Two-b model y_k = -a1 y_k-1 - a2 y_k-2 + b1 u_k-1-d + b2 u_k-2-d (exact hold form).

    tau from a2 (eq. 46, a2 is the product of the poles 1 and e^(-T/tau));
    K = (b1 + b2) / (T (1 - a2)), eq. 47 with the whole numerator.
    """
    H, Z = arx_regression(y, u, 2, 2, delay_steps, k0)
    (a1, a2, b1, b2), v = _lstsq(H, Z)
    return ModelFit("angle_arx2b", delay_steps, sample_s, gain_from_b1(b1 + b2, a2, sample_s),
                    tau_from_a2(a2, sample_s), v, len(Z), {"a1": a1, "a2": a2, "b1": b1, "b2": b2})


def fit_rate_arx(rate, u, delay_steps: int, sample_s: float, k0: int | None = None) -> ModelFit:
    """First-order ARX on the measured rate (exact for the plant)."""
    H, Z = arx_regression(rate, u, 1, 1, delay_steps, k0)
    (a1, b), v = _lstsq(H, Z)
    K, tau = rate_model_params(-a1, b, sample_s)
    return ModelFit("rate_arx", delay_steps, sample_s, K, tau, v, len(Z), {"a": -a1, "b": b})


def fit_fused_arx(ys: Sequence[np.ndarray], u, delay_steps: int, sample_s: float,
                  weights: Sequence[float] | None = None, k0: int | None = None) -> ModelFit:
    """The paper's model on several measurements of the same angle (eq. 33-36, centralized fusion)."""
    rows = [arx_regression(y, u, 2, 1, delay_steps, k0) for y in ys]
    a1, a2, b1 = fuse_regressions(rows, weights)
    H, Z = rows[0]
    v = float(np.mean((Z - H @ np.array([a1, a2, b1])) ** 2))
    return ModelFit("fused_arx", delay_steps, sample_s, gain_from_b1(b1, a2, sample_s), tau_from_a2(a2, sample_s),
                    v, len(Z), {"a1": a1, "a2": a2, "b1": b1})


def _oe_basis(u: np.ndarray, delay_steps: int, sample_s: float, tau_s: float, k0: int) -> tuple[np.ndarray, np.ndarray]:
    """Columns of the simulated (y, r) from k0 on, for unknowns [y0, r0, K, K*bias].

    Exact hold equivalent: r_k+1 = p r_k + K (1-p) u'_k,
    y_k+1 = y_k + tau (1-p) r_k + K (T - tau (1-p)) u'_k, with u'_k = u_k-d + bias.
    """
    n = len(u) - k0
    p = math.exp(-sample_s / tau_s)
    one_p = 1.0 - p
    fy = tau_s * one_p
    gy = sample_s - fy
    ud = u[k0 - delay_steps: k0 - delay_steps + n]

    def response(inp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = lfilter([0.0, one_p], [1.0, -p], inp)            # K = 1, r_0 = 0
        y = np.concatenate(([0.0], np.cumsum(fy * r[:-1] + gy * inp[:-1])))
        return y, r

    pk = p ** np.arange(n)
    y_r0 = fy * (1.0 - pk) / one_p
    y_u, r_u = response(ud)
    y_b, r_b = response(np.ones(n))
    Y = np.column_stack([np.ones(n), y_r0, y_u, y_b])
    R = np.column_stack([np.zeros(n), pk, r_u, r_b])
    return Y, R


def fit_output_error(y, u, delay_steps: int, sample_s: float, rate=None, y_sigma: float = 1.0,
                     rate_sigma: float = 1.0, input_bias: bool = False, k0: int | None = None,
                     tau_bounds_s: tuple[float, float] = (0.05, 60.0)) -> ModelFit:
    """Output-error fit of (K, tau, y0, r0[, bias]) by scipy.optimize.least_squares.

    The criterion is the simulation error of the angle (and, when ``rate`` is
    given, of the rate, each divided by its noise sigma: fusing compass and
    gyro). For a given tau the simulated output is linear in the other
    unknowns, so a coarse grid over tau (solved by linear least squares)
    gives the start; least_squares then refines all of them together.
    ``residual_var`` is the mean square angle error, comparable across d.
    """
    y = np.asarray(y, dtype=float)
    u = np.asarray(u, dtype=float)
    k0 = delay_steps if k0 is None else k0
    if k0 < delay_steps:
        raise ValueError(f"k0={k0} must be >= delay {delay_steps}")
    if len(y) - k0 < 8:
        raise ValueError(f"{len(y)} samples are too few for an output-error fit from {k0}")
    yk = y[k0:]
    rk = None if rate is None else np.asarray(rate, dtype=float)[k0:]
    ncol = 4 if input_bias else 3

    def design(tau: float) -> tuple[np.ndarray, np.ndarray]:
        Y, R = _oe_basis(u, delay_steps, sample_s, tau, k0)
        A = Y[:, :ncol] / y_sigma
        b = yk / y_sigma
        if rk is not None:
            A = np.vstack([A, R[:, :ncol] / rate_sigma])
            b = np.concatenate([b, rk / rate_sigma])
        return A, b

    best = None
    for tau in np.geomspace(*tau_bounds_s, 48):
        A, b = design(tau)
        x, *_ = np.linalg.lstsq(A, b, rcond=None)
        cost = float(np.sum((A @ x - b) ** 2))
        if best is None or cost < best[0]:
            best = (cost, tau, x)
    _, tau0, x0 = best

    def resid(z: np.ndarray) -> np.ndarray:
        A, b = design(math.exp(z[0]))
        return A @ z[1:] - b

    lo, hi = math.log(tau_bounds_s[0]), math.log(tau_bounds_s[1])
    z0 = np.concatenate(([min(max(math.log(tau0), lo + 1e-9), hi - 1e-9)], x0))
    sol = least_squares(resid, z0, bounds=([lo] + [-np.inf] * ncol, [hi] + [np.inf] * ncol), x_scale="jac")
    tau = math.exp(sol.x[0])
    y0, r0, K = sol.x[1:4]
    bias = sol.x[4] / K if input_bias and K != 0 else 0.0
    Y, _ = _oe_basis(u, delay_steps, sample_s, tau, k0)
    v = float(np.mean((Y[:, :ncol] @ sol.x[1:] - yk) ** 2))
    coeffs = {"y0": y0, "r0": r0}
    if input_bias:
        coeffs["bias"] = bias
    return ModelFit("output_error", delay_steps, sample_s, float(K), tau, v, len(yk), coeffs)


def scan_delays(fit: Callable[..., ModelFit], *signals, sample_s: float,
                delays: Sequence[int] = DEFAULT_DELAYS, **kwargs) -> DelayScan:
    """Run ``fit(*signals, d, sample_s, k0=common, **kwargs)`` for each d on the same samples."""
    delays = list(delays)
    if not delays or min(delays) < 0:
        raise ValueError(f"delays must be non-negative integers, got {delays}")
    k0 = max(delays) + 2 + (1 if fit is fit_angle_arx2b else 0)
    fits = tuple(fit(*signals, d, sample_s, k0=k0, **kwargs) for d in delays)
    return DelayScan(fits[0].method, fits)
