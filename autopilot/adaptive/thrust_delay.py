"""Online estimate of the horizontal thrusters' dead time, for guidance's manoeuvring predictor.

AUTO's path following closes its heading loop on the state one thrust delay
ahead (guidance/predictor.py, a Smith predictor). Its delay comes from the
vehicle description (seed 001 section 7.1.1: d = 6 at 0.5 s, 3 s); on a
vehicle whose thrust arrives 0.4 s earlier or later the stiff loop on the
prediction rings through every lane (docs/EXPERIMENTS.md, issue 12). The
identifier of online.py gives d only in whole 0.5 s samples and only where
the yaw moment is within the hover law's range (ID_H_USAT); in a survey the
path PD asks for more most of the time.

This is the delay scan of seed 001 (Tables 2 and 4: the delay of least
residual variance) on a finer grid, on what the thrusters were told after
allocation (so a saturated demand is seen as the moment actually asked).
The yaw moment sent is kept in blocks of ``block_s``. Every sample, for each
candidate dead time D on a grid of ``block_s``, the rate model of online.py
(r_k = a r_k-1 + b u, exact for a first-order yaw plant) is fitted with u
the mean moment sent over [t_k-1 - D, t_k - D]: two-parameter least squares
with exponential forgetting, one per candidate. The estimate is the
candidate of least residual, refined by a parabola through its neighbours.
It includes the rotor lag (it is the delay the predictor needs).

Confident when, over the memory: enough samples, the yaw moment varied
(``excitation_nm``), the fit is physical (0 < a < 1, b > 0), the minimum is
not the grid's edge, and it is distinct: its residual at most ``sharpness``
of the least residual half a second or more away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.params import ParamDef

PARAMS = [
    ParamDef("ID_TD_ENABLE", 1, 0, 1, "",
             "1: AUTO's predictor flies the horizontal thrust delay identified in flight, once confident",
             is_int=True),
    ParamDef("ID_TD_MIN_S", 1.0, 0.1, 10.0, "s", "Shortest thrust delay the scan considers"),
    ParamDef("ID_TD_MAX_S", 5.0, 0.2, 20.0, "s", "Longest thrust delay the scan considers"),
    ParamDef("ID_TD_EXC_NM", 2.0, 0.0, 1e4, "N m",
             "Thrust delay: the yaw moment sent must vary by at least this (std over the memory)"),
    ParamDef("ID_TD_SHARP", 0.7, 0.01, 1.0, "",
             "Thrust delay confident when its residual is below this x the best 0.5 s or more away"),
]

BLOCK_S = 0.1          # the input's time resolution and the grid's step
_AWAY_S = 0.5          # "elsewhere" for the sharpness test: one identification sample away


@dataclass(frozen=True)
class DelayEstimate:
    delay_s: float            # the dead time of least residual (rotor lag included)
    confident: bool
    residual_ratio: float     # least residual / best residual 0.5 s or more away (smaller: sharper)
    n_samples: int


class ThrustDelayEstimator:
    """``observe(time_s, yaw_moment_nm)`` every control cycle; ``update(time_s, yaw_rate_rad_s)`` every sample."""

    def __init__(self, delay_min_s: float = 1.0, delay_max_s: float = 5.0, sample_s: float = 0.5,
                 forgetting: float = 0.995, min_samples: int = 40, excitation_nm: float = 2.0,
                 sharpness: float = 0.7):
        if not 0.0 < delay_min_s < delay_max_s or sample_s < BLOCK_S or not 0.0 < forgetting <= 1.0:
            raise ValueError("need 0 < delay_min_s < delay_max_s, sample_s >= 0.1 s and 0 < forgetting <= 1")
        self.lags = np.arange(round(delay_min_s / BLOCK_S), round(delay_max_s / BLOCK_S) + 1)   # in blocks
        self.window = max(1, round(sample_s / BLOCK_S))                                      # blocks per sample
        self.forgetting, self.min_samples = forgetting, min_samples
        self.excitation_nm, self.sharpness = excitation_nm, sharpness
        self._size = int(self.lags[-1]) + self.window + 4
        self._sum = np.zeros(self._size)              # moment x time in each block (ring, by absolute index)
        self._index = np.full(self._size, -1, dtype=np.int64)
        self._prev: tuple[int, float] | None = None   # (block index, yaw rate) at the last sample
        n = len(self.lags)
        # Forgotten sums of the regression y = a r + b x: r r, r x, x x, r y, x y (x per candidate), y y
        self._rr = self._ry = self._yy = 0.0
        self._rx, self._xx, self._xy = np.zeros(n), np.zeros(n), np.zeros(n)
        self._x1 = np.zeros(n)                        # forgotten sum of x (the excitation)
        self._w = 0.0                                 # forgotten sample count
        self.n_samples = 0

    @classmethod
    def from_params(cls, params) -> ThrustDelayEstimator:
        return cls(params["ID_TD_MIN_S"], params["ID_TD_MAX_S"], params["ID_SAMPLE_S"], params["ID_LAMBDA"],
                   int(params["ID_WINDOW"]), params["ID_TD_EXC_NM"], params["ID_TD_SHARP"])

    def observe(self, time_s: float, yaw_moment_nm: float, dt_s: float) -> None:
        """The yaw moment the thrusters were told for the ``dt_s`` from ``time_s``."""
        i = math.floor(time_s / BLOCK_S + 1e-9)
        k = i % self._size
        if self._index[k] != i:
            self._index[k], self._sum[k] = i, 0.0
        self._sum[k] += yaw_moment_nm * dt_s

    def _window_means(self, end_block: int) -> np.ndarray | None:
        """Mean moment over the sample's window ending ``lag`` blocks before ``end_block``, per candidate."""
        first = end_block - int(self.lags[-1]) - self.window
        idx = np.arange(first, end_block)
        ring = idx % self._size
        if np.any(self._index[ring] != idx):
            return None                                # a gap in the record (not armed, a reset)
        c = np.concatenate(([0.0], np.cumsum(self._sum[ring])))
        stop = len(idx) - self.lags                    # window [stop - window, stop) in idx positions
        return (c[stop] - c[stop - self.window]) / (self.window * BLOCK_S)

    def update(self, time_s: float, yaw_rate_rad_s: float) -> DelayEstimate | None:
        end = math.floor(time_s / BLOCK_S + 1e-9)
        prev, self._prev = self._prev, (end, yaw_rate_rad_s)
        if prev is None or end - prev[0] != self.window:
            return self.estimate()                     # the first sample, or one missed: no regression
        x = self._window_means(end)
        if x is None:
            return self.estimate()
        r, y, lam = prev[1], yaw_rate_rad_s, self.forgetting
        self._rr = lam * self._rr + r * r
        self._ry = lam * self._ry + r * y
        self._yy = lam * self._yy + y * y
        self._rx = lam * self._rx + r * x
        self._xx = lam * self._xx + x * x
        self._xy = lam * self._xy + x * y
        self._x1 = lam * self._x1 + x
        self._w = lam * self._w + 1.0
        self.n_samples += 1
        return self.estimate()

    def estimate(self) -> DelayEstimate | None:
        if self.n_samples < 3:
            return None
        det = self._rr * self._xx - self._rx ** 2
        ok = det > 1e-12 * max(self._rr * self._xx.max(), 1e-30)
        det = np.where(ok, det, np.inf)
        a = (self._xx * self._ry - self._rx * self._xy) / det
        b = (self._rr * self._xy - self._rx * self._ry) / det
        # (clipped at 0: the difference of forgotten sums can round below it on a perfect fit)
        residual = np.where(ok, np.maximum(self._yy - a * self._ry - b * self._xy, 0.0), np.inf) / self._w
        j = int(np.argmin(residual))
        lag = float(self.lags[j])
        if 0 < j < len(residual) - 1 and np.all(np.isfinite(residual[j - 1:j + 2])):
            lo, mid, hi = residual[j - 1], residual[j], residual[j + 1]
            curv = lo - 2.0 * mid + hi
            if curv > 0.0:
                lag += 0.5 * (lo - hi) / curv         # the parabola's vertex, within half a step
        away = np.abs(self.lags - self.lags[j]) * BLOCK_S >= _AWAY_S - 1e-9
        best_away = float(np.min(residual[away])) if np.any(away) else math.inf
        ratio = float(residual[j]) / best_away if best_away > 0.0 else math.inf
        mean_x = self._x1[j] / self._w
        spread = math.sqrt(max(self._xx[j] / self._w - mean_x * mean_x, 0.0))
        confident = bool(self.n_samples >= self.min_samples and spread >= self.excitation_nm
                         and 0.0 < a[j] < 1.0 and b[j] > 0.0 and 0 < j < len(residual) - 1
                         and ratio <= self.sharpness)
        return DelayEstimate(float(lag * BLOCK_S), confident, ratio, self.n_samples)
