"""Residual buoyancy from the depth-hold control (seed 001 section 7.1.2).

The depth loop's model is D / (u_s + g) (seed 001 eq. 55): the thrusters'
control u_s plus the residual buoyancy g, both in control units. In a steady
hold the net force is zero, so the control's mean over the stationary
section is the command that balances buoyancy: the paper measured
U = 55.062 (0.32 kg of thrust against its 2.7 N of positive buoyancy), and
g = -U, so the identification input is u_f = u_s + g (zero in a hold).

Stationary: the depth rate within ``rate_max_m_s`` and the depth error within
``err_max_m``, continuously for at least ``settle_s`` (the samples of the
settling part are left out).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from autopilot.params import ParamDef

PARAMS = [
    ParamDef("ID_BU_RATE_MAX", 0.02, 0.0, 1.0, "m/s", "Stationary depth hold: |depth rate| below this"),
    ParamDef("ID_BU_ERR_MAX", 0.1, 0.0, 10.0, "m", "Stationary depth hold: |depth error| below this"),
    ParamDef("ID_BU_SETTLE", 5.0, 0.0, 600.0, "s", "Stationary for this long before samples count"),
    ParamDef("ID_BU_WINDOW", 60.0, 1.0, 3600.0, "s",
             "Online estimate averages the last this-many seconds of stationary control"),
    ParamDef("ID_BU_MIN_S", 10.0, 0.0, 3600.0, "s", "Stationary time needed before an estimate is given"),
]


@dataclass(frozen=True)
class BuoyancyEstimate:
    u_hold: float         # mean control in the stationary hold (control units; the paper's U)
    g: float              # residual buoyancy in control units, u_f = u_s + g (seed 001 eq. 55); g = -u_hold
    u_std: float          # spread of the control over the section
    duration_s: float     # stationary time averaged
    n: int


def _stationary(rate: float, err: float, rate_max: float, err_max: float) -> bool:
    return abs(rate) <= rate_max and abs(err) <= err_max


def residual_buoyancy(t, u, depth_m, depth_rate_m_s, depth_ref_m, *, rate_max_m_s: float = 0.02,
                      err_max_m: float = 0.1, settle_s: float = 5.0, min_s: float = 10.0) -> BuoyancyEstimate | None:
    """Batch estimate over a record (arrays of equal length); None when too little is stationary."""
    t, u, z, w, zr = (np.asarray(a, dtype=float) for a in (t, u, depth_m, depth_rate_m_s, depth_ref_m))
    if not (t.shape == u.shape == z.shape == w.shape == zr.shape) or t.ndim != 1:
        raise ValueError("t, u, depth, depth rate and reference must be 1-D arrays of equal length")
    est = ResidualBuoyancyEstimator(rate_max_m_s=rate_max_m_s, err_max_m=err_max_m, settle_s=settle_s,
                                    window_s=math.inf, min_s=min_s)
    for k in range(len(t)):
        est.update(t[k], u[k], z[k], w[k], zr[k])
    return est.estimate


class ResidualBuoyancyEstimator:
    """Online mean of the depth control over stationary holds (seed 001 section 7.1.2)."""

    def __init__(self, rate_max_m_s: float = 0.02, err_max_m: float = 0.1, settle_s: float = 5.0,
                 window_s: float = 60.0, min_s: float = 10.0):
        if rate_max_m_s < 0 or err_max_m < 0 or settle_s < 0 or min_s < 0 or not window_s > 0:
            raise ValueError("buoyancy estimator thresholds must be non-negative (window positive)")
        self.rate_max_m_s = rate_max_m_s
        self.err_max_m = err_max_m
        self.settle_s = settle_s
        self.window_s = window_s
        self.min_s = min_s
        self.reset()

    def reset(self) -> None:
        self._since: float | None = None          # start of the current stationary run
        self._last_t: float | None = None
        self._samples: deque[tuple[float, float, float]] = deque()   # (t, dt, u) of counted samples
        self.estimate: BuoyancyEstimate | None = None

    def update(self, time_s: float, u: float, depth_m: float, depth_rate_m_s: float,
               depth_ref_m: float) -> BuoyancyEstimate | None:
        """Add one sample of the depth loop; returns the current estimate (None until enough)."""
        vals = (time_s, u, depth_m, depth_rate_m_s, depth_ref_m)
        if not all(math.isfinite(v) for v in vals):
            return self.estimate                    # a bad sample neither counts nor breaks the run
        dt = 0.0 if self._last_t is None else time_s - self._last_t
        self._last_t = time_s
        if _stationary(depth_rate_m_s, depth_m - depth_ref_m, self.rate_max_m_s, self.err_max_m) and dt >= 0.0:
            if self._since is None:
                self._since = time_s
            elif time_s - self._since >= self.settle_s:
                self._samples.append((time_s, dt, u))
        else:
            self._since = None
        while self._samples and self._samples[0][0] < time_s - self.window_s:
            self._samples.popleft()
        total = sum(s[1] for s in self._samples)
        if total >= self.min_s and total > 0.0:
            w = np.array([s[1] for s in self._samples])
            us = np.array([s[2] for s in self._samples])
            mean = float(np.sum(w * us) / total)
            std = float(math.sqrt(max(np.sum(w * (us - mean) ** 2) / total, 0.0)))
            self.estimate = BuoyancyEstimate(u_hold=mean, g=-mean, u_std=std, duration_s=total, n=len(us))
        return self.estimate
