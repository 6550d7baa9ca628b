"""Recursive least squares with forgetting, dead zone and covariance resetting.

seed 001 eqs. 30-32 (RLS with forgetting factor lambda), 24-29 (the extended
form that also estimates a moving-average noise model C(q^-1) from the
a-priori residuals), 44-45 (the dead zone Delta) and 33-36 (multi-sensor
centralized fusion: every sensor's regression rows update one estimate).

Covariance resetting (seed 001 section 7.1.3: "to avoid covariance matrix
overflow or singularity") sets P back to p0 I when any of three documented
triggers fires, checked after every update:
- trace(P) > trace_max: covariance wind-up (forgetting with poor excitation
  inflates P by 1/lambda per step, and the next informative sample then
  throws the estimate about);
- trace(P) < trace_min: covariance collapse (the gain has gone so small the
  estimate can no longer follow a change);
- every ``reset_period`` updates, if that is > 0 (periodic resetting).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np


class RecursiveLeastSquares:
    """theta_k = theta_k-1 + L_k (y_k - phi_k' theta_k-1)   (seed 001 eq. 30)
    L_k = P_k-1 phi_k / (phi_k' P_k-1 phi_k + lambda)        (eq. 31)
    P_k = (I - L_k phi_k') P_k-1 / lambda                    (eq. 32)

    With the dead zone (eqs. 44-45) a step whose a-priori error is within
    +/- ``dead_zone`` changes neither theta nor P: the residual is then no
    bigger than the noise, so it carries no information, and freezing P too
    keeps forgetting from winding the covariance up during quiet stretches.
    """

    def __init__(self, n_params: int, forgetting: float = 1.0, p0: float = 1e4, dead_zone: float = 0.0,
                 trace_max: float = math.inf, trace_min: float = 0.0, reset_period: int = 0,
                 theta0: Sequence[float] | None = None):
        if n_params < 1:
            raise ValueError(f"n_params must be >= 1, got {n_params}")
        if not (0.0 < forgetting <= 1.0):
            raise ValueError(f"forgetting factor must be in (0, 1], got {forgetting}")
        if not (p0 > 0.0 and math.isfinite(p0)):
            raise ValueError(f"p0 must be positive and finite, got {p0}")
        if dead_zone < 0.0:
            raise ValueError(f"dead zone must be >= 0, got {dead_zone}")
        if not (trace_min < p0 * n_params < trace_max):
            raise ValueError(f"reset value trace {p0 * n_params:g} must lie strictly inside "
                             f"(trace_min {trace_min:g}, trace_max {trace_max:g}) or every update would reset")
        self.n = n_params
        self.forgetting = float(forgetting)
        self.p0 = float(p0)
        self.dead_zone = float(dead_zone)
        self.trace_max = float(trace_max)
        self.trace_min = float(trace_min)
        self.reset_period = int(reset_period)
        self.theta = np.zeros(n_params) if theta0 is None else np.array(theta0, dtype=float)
        if self.theta.shape != (n_params,):
            raise ValueError(f"theta0 must have {n_params} elements, got shape {self.theta.shape}")
        self.P = self.p0 * np.eye(n_params)
        self.n_updates = 0      # steps that changed theta and P
        self.n_frozen = 0       # steps inside the dead zone
        self.n_resets = 0
        self.last_reset_reason = ""
        self.last_error = math.nan

    def predict(self, phi: Sequence[float]) -> float:
        """The output forecast phi' theta (eq. 21)."""
        return float(np.dot(phi, self.theta))

    def update(self, phi: Sequence[float], y: float, forget: bool = True) -> float:
        """One step of eqs. 30-32 (44-45); returns the a-priori error y - phi' theta_k-1 (eq. 22).

        ``forget=False`` applies lambda = 1 for this row: the fusion of several
        sensors' rows at one sample forgets once, on the last row.
        """
        phi = np.asarray(phi, dtype=float)
        if phi.shape != (self.n,):
            raise ValueError(f"regressor must have {self.n} elements, got shape {phi.shape}")
        if not (np.all(np.isfinite(phi)) and math.isfinite(y)):
            raise ValueError(f"non-finite regression row: phi={phi}, y={y}")
        err = float(y - phi @ self.theta)
        self.last_error = err
        if self.dead_zone > 0.0 and abs(err) <= self.dead_zone:      # eq. 45: alpha = 0
            self.n_frozen += 1
            return err
        lam = self.forgetting if forget else 1.0
        Pphi = self.P @ phi
        L = Pphi / (float(phi @ Pphi) + lam)                 # eq. 31
        self.theta = self.theta + L * err                    # eq. 30 / 44
        P = (self.P - np.outer(L, Pphi)) / lam               # eq. 32
        self.P = 0.5 * (P + P.T)   # keep it symmetric against rounding
        self.n_updates += 1
        self._check_reset()
        return err

    def trace(self) -> float:
        return float(np.trace(self.P))

    def reset_covariance(self, reason: str = "manual") -> None:
        """P = p0 I; theta is kept (it is the best estimate there is)."""
        self.P = self.p0 * np.eye(self.n)
        self.n_resets += 1
        self.last_reset_reason = reason

    def _check_reset(self) -> None:
        tr = self.trace()
        if tr > self.trace_max:
            self.reset_covariance("trace_max")
        elif tr < self.trace_min:
            self.reset_covariance("trace_min")
        elif self.reset_period > 0 and self.n_updates % self.reset_period == 0:
            self.reset_covariance("period")


class ArmaxEstimator:
    """Recursive (extended) least squares on A y = q^-d B u + C e (seed 001 eqs. 24-32).

    theta = [a1..a_na, b1..b_nb, c1..c_nc]                               (eq. 26)
    phi_k = [-y_k-1..-y_k-na, u_k-1-d..u_k-nb-d, e^_k-1..e^_k-nc]       (eq. 29)
    with e^_k = y_k - phi_k' theta (eq. 28; ``noise_residual`` picks theta_k-1 as
    printed or, by default, theta_k). nc = 0 is plain RLS-ARX; the
    paper's heading model (eq. 43) is na = 2, nb = 1, nc = 0.

    Several sensors of the same output (``n_sensors`` > 1, e.g. compass and
    INS heading) each keep their own history and residuals; all their rows
    update the one theta at each sample (eq. 36, centralized fusion), with
    the forgetting factor applied once per sample.
    """

    def __init__(self, na: int, nb: int, delay_steps: int, nc: int = 0, n_sensors: int = 1,
                 noise_residual: str = "posterior", **rls_kwargs):
        if na < 0 or nb < 1 or nc < 0 or delay_steps < 0 or n_sensors < 1:
            raise ValueError(f"bad structure na={na} nb={nb} nc={nc} d={delay_steps} sensors={n_sensors}")
        if noise_residual not in ("posterior", "prior"):
            raise ValueError(f"noise_residual must be 'posterior' or 'prior', got {noise_residual!r}")
        self.noise_residual = noise_residual
        self.na, self.nb, self.nc, self.d = na, nb, nc, delay_steps
        self.n_sensors = n_sensors
        self.rls = RecursiveLeastSquares(na + nb + nc, **rls_kwargs)
        self.restart()

    def restart(self) -> None:
        """Forget the signal history (after a gap) but keep theta and P."""
        self._y = [deque(maxlen=max(self.na, 1)) for _ in range(self.n_sensors)]
        self._e = [deque([0.0] * self.nc, maxlen=max(self.nc, 1)) for _ in range(self.n_sensors)]
        self._u: deque[float] = deque(maxlen=self.nb + self.d)

    @property
    def theta(self) -> np.ndarray:
        return self.rls.theta.copy()

    def ready(self) -> bool:
        """True once the history fills a regressor."""
        return len(self._u) == self.nb + self.d and all(len(h) == self.na for h in self._y)

    def regressor(self, sensor: int = 0) -> np.ndarray:
        """phi_k for the next output sample (eq. 29), from the stored history."""
        ys = list(self._y[sensor])[::-1][: self.na]          # newest first
        us = list(self._u)[::-1]                              # u_k-1, u_k-2, ...
        es = list(self._e[sensor])[::-1][: self.nc]
        return np.array([-v for v in ys] + us[self.d:self.d + self.nb] + es, dtype=float)

    def push(self, y: float | Sequence[float], u_prev: float, learn: bool = True) -> float | None:
        """Add output sample(s) y_k and the input u_k-1 that led to it.

        Returns the a-priori residual of the first sensor (None while the
        history is too short). ``learn=False`` computes residuals without
        changing theta (used when excitation is too low to learn from).
        """
        ys = [float(y)] if np.isscalar(y) else [float(v) for v in y]
        if len(ys) != self.n_sensors:
            raise ValueError(f"expected {self.n_sensors} output samples, got {len(ys)}")
        self._u.append(float(u_prev))
        first_err = None
        if self.ready():
            for i, yi in enumerate(ys):
                phi = self.regressor(i)
                if learn:
                    err = self.rls.update(phi, yi, forget=(i == self.n_sensors - 1))
                else:
                    err = yi - self.rls.predict(phi)
                if self.nc:
                    # eq. 28: the residual stands in for the unknown noise. "prior" is eq. 28 as
                    # printed (theta_k-1); "posterior" uses theta_k, which converges much faster
                    # (c1 0.81 vs 0.68 of 0.8 after 6000 samples in tests/autopilot/adaptive/test_adaptive_rls.py).
                    e_hat = err if self.noise_residual == "prior" or not learn else yi - self.rls.predict(phi)
                    self._e[i].append(e_hat)
                if first_err is None:
                    first_err = err
        for i, yi in enumerate(ys):
            if self.na:
                self._y[i].append(yi)
        return first_err


def fuse_regressions(rows: Sequence[tuple[np.ndarray, np.ndarray]],
                     weights: Sequence[float] | None = None) -> np.ndarray:
    """Centralized fusion (seed 001 eq. 36): theta = (H'H)^-1 H'Z over the stacked sensors.

    ``rows`` is a list of (H_i, Z_i), one per sensor (eq. 33-35). Optional
    ``weights`` (e.g. 1/sigma_i) scale each sensor's rows: eq. 36 is the
    unweighted case. Solved by lstsq rather than forming (H'H)^-1.
    """
    if not rows:
        raise ValueError("no sensor regressions to fuse")
    w = [1.0] * len(rows) if weights is None else list(weights)
    if len(w) != len(rows):
        raise ValueError(f"{len(w)} weights for {len(rows)} sensors")
    H = np.vstack([wi * np.asarray(h, dtype=float) for (h, _), wi in zip(rows, w)])
    Z = np.concatenate([wi * np.asarray(z, dtype=float) for (_, z), wi in zip(rows, w)])
    theta, *_ = np.linalg.lstsq(H, Z, rcond=None)
    return theta
