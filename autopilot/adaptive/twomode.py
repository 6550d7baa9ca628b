"""Two-mode rate model of a loop, for the predictive PID (docs/EXPERIMENTS.md, predictive-heading).

At 1 knot the yaw channel is not first order: sway-yaw coupling (the Munk
moment) adds a slow mode (19 s) to the fast one (1.8 s), with equal residues
(linearised at u = 0.514 m/s: r/N = 0.00728 (s + 0.306) / ((s + 0.552)(s + 0.052))).
The paper's first-order model (K, tau, d; online.py) cannot predict both, so
the heading predicted over the 3 s delay misses the slow mode's tail and the
heading runs past the target.

The signal is the sample mean of the gyro rate, rbar_k over [(k-1)T, kT]
(the angle change over the sample / T): averaging 25 gyro samples takes the
noise that biases an equation-error fit on instantaneous rates (a spurious
pole, and the slow mode lost: docs/EXPERIMENTS.md) down five-fold, and the angle
over the delay is then the plain sum of the predicted means. For a two-pole
rate model with the input held over each sample (u_k-1 its mean over the
sample before k) and a delay of d samples the relation is exact:

    rbar_k = -a1 rbar_k-1 - a2 rbar_k-2 + b1 u_k-1-d + b2 u_k-2-d + b3 u_k-3-d

(one b more than the point-sampled form: the mean sees the input within its
own sample), plus a constant c: a steady input disturbance (a current's yaw
moment) that the held input cancels would otherwise drag the fit towards a
zero gain or a pole at 1 (docs/EXPERIMENTS.md), and with c the model predicts the rest that comes, not
the phantom motion of the held input. It is identified by RLS with forgetting
(rls.RecursiveLeastSquares, seed 001 eqs. 30-32), one estimator per delay asked
for (the delay itself comes from the first-order identification's scan, which
stays the reference). theta = (a1, a2, b1, b2, b3, c).

Learning follows the first-order identifier's gates (online.py): only while
the input is exciting, and never on samples whose regressors hold a
saturated input (a turn at the output limit runs into the quadratic drag).

The model is offered to the predictor (``model(d)``) only when it is usable:
enough samples learned, both poles inside the unit circle, a positive DC
gain, and a recent open-loop prediction error over the delay (the angle
change over d samples, integrated from the predicted rates, against the
integral of the measured ones) not clearly worse (``worse_ratio`` in mean
square, unless within ``floor_rms``) than the first-order model's on the same samples: a guard against a
wrong fit, not a contest (on noisy flight data the two are close on this
measure while the two-mode model still takes the overshoot of the steps down:
docs/EXPERIMENTS.md).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .rls import RecursiveLeastSquares

NB = 3       # b terms of the sample-mean form


class _Arx2:
    """RLS on rbar_k = -a1 rbar_k-1 - a2 rbar_k-2 + b1 u_k-1-d + ... + bNB u_k-NB-d + c."""

    def __init__(self, d: int, forgetting: float, p0: float):
        self.d = d
        self.rls = RecursiveLeastSquares(2 + NB + 1, forgetting=forgetting, p0=p0)
        self.restart()

    def restart(self) -> None:
        self._r: deque[float] = deque(maxlen=2)
        self._u: deque[float] = deque(maxlen=self.d + NB)

    @property
    def theta(self) -> np.ndarray:
        return self.rls.theta.copy()

    def ready(self) -> bool:
        return len(self._r) == 2 and len(self._u) == self.d + NB

    def push(self, r: float, u_prev: float, learn: bool = True) -> None:
        self._u.append(u_prev)
        if self.ready():
            us = list(self._u)[::-1]                  # u_k-1, u_k-2, ...
            phi = [-self._r[-1], -self._r[-2]] + us[self.d:self.d + NB] + [1.0]
            if learn:
                self.rls.update(phi, r)
        self._r.append(r)


def arx2_from_first_order(K: float, tau_s: float, sample_s: float) -> tuple[float, ...]:
    """(a1, a2, b1, b2, b3, c = 0) of the first-order model rate/u = K / (tau s + 1) in sample-mean form.

    With a = e^(-T/tau), alpha = tau (1 - a) / T and beta = K (1 - alpha) (the hold's
    mean response, models.zoh_step): rbar_k = a rbar_k-1 + beta u_k-1-d + (alpha K (1 - a) - a beta) u_k-2-d.
    """
    a = math.exp(-sample_s / tau_s)
    alpha = tau_s * (1.0 - a) / sample_s
    beta = K * (1.0 - alpha)
    return -a, 0.0, beta, alpha * K * (1.0 - a) - a * beta, 0.0, 0.0


def arx2_usable(theta, min_dc: float = 0.0) -> bool:
    """Both poles strictly inside the unit circle and a DC gain above ``min_dc``."""
    th = [float(v) for v in theta]
    if not all(math.isfinite(v) for v in th):
        return False
    a1, a2 = th[0], th[1]
    # z^2 + a1 z + a2 stable (Jury): |a2| < 1 and |a1| < 1 + a2
    if not (abs(a2) < 1.0 and abs(a1) < 1.0 + a2):
        return False
    return sum(th[2:2 + NB]) / (1.0 + a1 + a2) > min_dc


def arx2_run(theta, r0: float, r_prev: float, u_past, n: int) -> list[float]:
    """Sample means rbar_1..rbar_n from rbar_0, rbar_-1 and the inputs: ``u_past[j]`` is
    u_(j-NB-d+1) for j = 0..n+NB-2 (so rbar_j+1 takes b1 u_past[j+NB-1] ... bNB u_past[j])."""
    a1, a2 = theta[0], theta[1]
    b = theta[2:2 + NB]
    c = theta[2 + NB] if len(theta) > 2 + NB else 0.0
    nb = len(b)
    out = []
    rm, r = r_prev, r0
    for j in range(n):
        nxt = -a1 * r - a2 * rm + c
        for i in range(nb):
            nxt += b[i] * u_past[j + nb - 1 - i]
        out.append(nxt)
        rm, r = r, nxt
    return out


class TwoModeRateIdentifier:
    """RLS on rbar_k = -a1 rbar_k-1 - a2 rbar_k-2 + b1 u_k-1-d + b2 u_k-2-d + b3 u_k-3-d, one per delay d."""

    def __init__(self, sample_s: float = 0.5, forgetting: float = 0.998, p0: float = 1000.0,
                 window: int = 40, excitation_min: float = 10.0, u_saturation: float = 0.0,
                 min_samples: int = 80, check_window: int = 120, history: int = 600, worse_ratio: float = 2.0,
                 floor_rms: float = 0.2):
        if not (sample_s > 0 and 0.0 < forgetting <= 1.0 and window >= 2 and min_samples >= 0
                and check_window >= 4 and history >= 10):
            raise ValueError("bad two-mode identifier settings")
        self.sample_s = float(sample_s)
        self.forgetting = float(forgetting)
        self.p0 = float(p0)
        self.excitation_min = float(excitation_min)
        self.u_saturation = float(u_saturation)
        self.min_samples = int(min_samples)
        self.check_window = int(check_window)
        self.worse_ratio = float(worse_ratio)
        self.floor_rms = float(floor_rms)
        self._u_window: deque[float] = deque(maxlen=window)
        # the samples (r_k, u_k-1 mean, saturated?, learnable?) kept to start an estimator for a
        # newly asked delay and for the prediction check
        self._samples: deque[tuple[float, float, bool, bool]] = deque(maxlen=history)
        self._bank: dict[int, _Arx2] = {}
        self._learned: dict[int, int] = {}
        self._verdict: dict[int, bool] = {}     # the last comparison's outcome per d
        self.n_samples = 0
        self.last_mse = (math.nan, math.nan)   # (two-mode, first-order) of the last check

    def restart(self) -> None:
        """A gap in the samples: forget the signal history (the estimates are kept)."""
        self._samples.clear()
        self._u_window.clear()
        for est in self._bank.values():
            est.restart()

    def _new(self, d: int) -> _Arx2:
        est = _Arx2(d, self.forgetting, self.p0)
        n = 0
        sat_hist: deque[bool] = deque(maxlen=d + NB + 1)
        for r, u, sat, excited in self._samples:            # replay what is kept
            sat_hist.append(sat)
            learn = excited and not any(sat_hist)
            est.push(r, u, learn=learn)
            n += bool(learn and est.ready())
        self._bank[d] = est
        self._learned[d] = n
        return est

    def sample(self, rate: float, u_prev: float, u_peak: float | None = None) -> None:
        """One sample: the mean rate over the sample just ended (model units) and the mean of u
        over it (``u_peak`` its largest |u|, for the saturation gate; default |u_prev|)."""
        if not (math.isfinite(rate) and math.isfinite(u_prev)):
            return
        peak = abs(u_prev) if u_peak is None or not math.isfinite(u_peak) else abs(u_peak)
        sat = self.u_saturation > 0.0 and peak >= self.u_saturation
        self._u_window.append(float(u_prev))
        excited = len(self._u_window) >= 2 and float(np.std(self._u_window)) >= self.excitation_min
        self._samples.append((float(rate), float(u_prev), sat, excited))
        self.n_samples += 1
        recent_sat = [s[2] for s in self._samples]
        for d, est in self._bank.items():
            # r_k's regressors hold u_k-1-d .. u_k-NB-d; their rates follow from inputs before
            learn = excited and not any(recent_sat[-(d + NB + 1):])
            est.push(float(rate), float(u_prev), learn=learn)
            if learn and est.ready():
                self._learned[d] += 1

    def theta(self, d: int) -> np.ndarray:
        """The current (a1, a2, b1, b2) for delay d (an estimator is started, from the kept samples, if new)."""
        est = self._bank.get(d) or self._new(d)
        return est.theta

    def learned(self, d: int) -> int:
        if d not in self._bank:
            self._new(d)
        return self._learned[d]

    def horizon_errors(self, theta, d: int, n: int | None = None) -> np.ndarray:
        """Open-loop errors of the angle change over d samples (T x the sum of the mean rates), from
        every start in the last ``check_window`` samples without saturation: model against measurement."""
        n = d if n is None else n
        n = max(n, 1)
        T = self.sample_s
        s = list(self._samples)
        r = [x[0] for x in s]
        u = [x[1] for x in s]
        sat = [x[2] for x in s]
        errs = []
        nb = NB
        first = max(d + nb + 1, len(s) - n - self.check_window)
        for k in range(first, len(s) - n):
            if any(sat[k - d - nb:k + n + 1]):
                continue
            # start at sample k (rbar_k, rbar_k-1); rbar_k+j+1 takes u_k+j-d (b1) .. u_k+j-d-nb+1;
            # the sample tuple at index i carries u_i-1, so u_m sits at index m + 1
            u_past = [u[k + j - d - nb + 2] for j in range(n + nb - 1)]
            pred = arx2_run(theta, r[k], r[k - 1], u_past, n)
            errs.append(T * (sum(pred) - sum(r[k + 1:k + n + 1])))
        return np.array(errs)

    def model(self, d: int, first_order: tuple[float, float] | None = None) -> np.ndarray | None:
        """The two-mode theta for delay d if usable (see the module's doc), else None.

        ``first_order`` (K, tau_s): the model it must not predict clearly worse than over the delay.
        Without enough unsaturated samples to compare (after a long turn at the limit) the last
        comparison's verdict for this d stands, as the first-order identifier's judgement does.
        """
        th = self.theta(d)
        if self._learned.get(d, 0) < self.min_samples or not arx2_usable(th):
            return None
        if first_order is not None:
            e2 = self.horizon_errors(th, d)
            if len(e2) < self.check_window // 2:
                return th if self._verdict.get(d, False) else None
            e1 = self.horizon_errors(arx2_from_first_order(*first_order, self.sample_s), d)
            self.last_mse = (float(np.mean(e2 * e2)), float(np.mean(e1 * e1)))
            # below floor_rms (model units: the compass noise, deg) the comparison is of noise
            self._verdict[d] = (self.last_mse[0] <= self.worse_ratio * self.last_mse[1]
                                or self.last_mse[0] <= self.floor_rms ** 2)
            if not self._verdict[d]:
                return None
        return th


class TwoModeLearner:
    """The two-mode model's online identification as a predictor runs it: one sample of the mean
    rate and the mean input every ``sample_s`` on its own grid (a gap restarts the grid), and the
    model the predictor may use after each sample (``model``: theta, or None for the first-order one).

    The predictor that holds it keeps the records (the inputs it sent, the rates it measured),
    which its prediction needs anyway, and hands each sample over.
    """

    def __init__(self, sample_s: float, forgetting: float, excitation_min: float, u_saturation: float,
                 min_samples: int):
        # the same excitation and saturation gates as the first-order identifier (ID_EXC_MIN, ID_H_USAT)
        self.identifier = TwoModeRateIdentifier(sample_s, forgetting, window=40, excitation_min=excitation_min,
                                                u_saturation=u_saturation, min_samples=min_samples)
        self.sample_s = float(sample_s)
        self.model: np.ndarray | None = None
        self._next_sample: float | None = None

    def due(self, time_s: float, dt_s: float) -> bool:
        tol = 0.5 * dt_s if dt_s > 0 else 1e-9
        return self._next_sample is None or time_s >= self._next_sample - tol

    def sample(self, time_s: float, rate_means: tuple[float, float] | None, u_mean: float, u_peak: float,
               delay_steps: int | None, first_order: tuple[float, float]) -> None:
        """One sample (call when ``due``): the mean rates over the last two samples, the mean and
        peak |input| over the last one, the first-order model's delay in samples (None: not whole)."""
        ident, nxt = self.identifier, self._next_sample
        if nxt is not None and time_s > nxt + 0.5 * self.sample_s:
            ident.restart()                                # a gap: the grid starts again
        elif nxt is not None:
            if rate_means is None:
                ident.restart()
            else:
                ident.sample(rate_means[0], u_mean, u_peak)
            self.model = None if delay_steps is None else ident.model(delay_steps, first_order)
        self._next_sample = time_s + self.sample_s
