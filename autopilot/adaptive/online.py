"""Online identification of a loop at the adaptive sampling period (seed 001 section 7.1.3).

One ``OnlineIdentifier`` per loop (heading, depth). Every ID_SAMPLE_S the
adaptive-layer task calls ``update(time_s, y, rate, u)``; it runs a bank of
recursive estimators, one per candidate delay d = 0..ID_DELAY_MAX, picks the
d of least recent residual variance (the online form of seed 001 Tables 2
and 4), converts the chosen model to K and tau, and judges validity (seed
001 Fig. 16(b)): the judgement the supervisory switch acts on.

Model choice (``model``), per the identification study, docs/REFERENCES.md:
- "rate" (default): r_k = a r_k-1 + b u_k-1-d on the measured rate (gyro yaw
  rate, depth rate); exact for the plant and unbiased by compass noise.
- "angle": the paper's eq. 43 on the angle, eqs. 46-47 for tau and K. Kept
  for comparison: at 0.3 deg of compass noise it is biased towards the edge
  of the delay scan.
- "angle2b": eq. 43 with a second b term, the exact hold equivalent.

Validity (all must hold): the parameters have converged over the last
ID_WINDOW samples (same d, relative spread of K and tau within ID_CONV_TOL);
K and tau lie inside their bounds and d is not the edge of the scan; the
recent residual variance is below its bound; and the input is exciting (std of u over the window at least
ID_EXC_MIN). Without excitation the estimators stop learning (ID_EXC_GATE:
the notes measured tau drifting 30 % in a long undithered hold) and the
judgement made while excitation lasted is held, so long as bounds and
residuals stay good.

Units: ``y`` and ``rate`` are SI (rad, rad/s or m, m/s); ``scale`` turns them
into model units (``HEADING_SCALE`` for degrees, ``DEPTH_SCALE`` for
centimetres, so K is in deg/s or cm/s per control unit as the paper's). ``u`` is in control units. With
``angular=True`` the heading is unwrapped before the angle models see it.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from autopilot.mathutil import wrap_pi
from autopilot.params import ParamDef

from .models import gain_from_b1, rate_model_params, tau_from_a2
from .rls import ArmaxEstimator

MODELS = ("rate", "angle", "angle2b")
_STRUCTURE = {"rate": (1, 1), "angle": (2, 1), "angle2b": (2, 2)}   # (na, nb)

PARAMS = [
    ParamDef("ID_SAMPLE_S", 0.5, 0.05, 5.0, "s", "Adaptive-layer sampling period (seed 001: 0.5 s)"),
    ParamDef("ID_LAMBDA", 0.995, 0.9, 1.0, "", "RLS forgetting factor (seed 001 eq. 31-32); 0.995 ~ 100 s memory"),
    ParamDef("ID_DEADZONE", 0.0, 0.0, 100.0, "model units",
             "Dead zone Delta on the a-priori error (seed 001 eq. 45); 0 = off"),
    ParamDef("ID_P0", 1000.0, 1e-3, 1e8, "", "Covariance after start and after a reset: P = ID_P0 * I"),
    ParamDef("ID_TRACE_MAX", 1e6, 1.0, 1e12, "", "Covariance reset when trace(P) exceeds this (wind-up)"),
    ParamDef("ID_TRACE_MIN", 0.0, 0.0, 1e6, "", "Covariance reset when trace(P) falls below this (collapse); 0 = off"),
    ParamDef("ID_RESET_N", 0, 0, 100000, "samples", "Periodic covariance reset every N updates; 0 = off", is_int=True),
    ParamDef("ID_NC", 0, 0, 3, "",
             "Order of the noise model C (extended LS, seed 001 eq. 24-29); 0 = plain RLS", is_int=True),
    ParamDef("ID_DELAY_MAX", 9, 0, 20, "samples",
             "Largest delay d in the scan (seed 001 Tables 2, 4: 0..9)", is_int=True),
    ParamDef("ID_WINDOW", 40, 4, 1000, "samples", "Window for convergence and excitation judgement", is_int=True),
    ParamDef("ID_RES_WINDOW", 60, 4, 1000, "samples", "Window of the residual variance that selects d", is_int=True),
    ParamDef("ID_DELAY_HYST", 0.9, 0.1, 1.0, "",
             "A new delay d is taken when its residual variance is below this x the current d's"),
    ParamDef("ID_CONV_TOL", 0.15, 0.001, 10.0, "",
             "Converged when (max-min)/|mean| of K and tau over the window is below this"),
    ParamDef("ID_EXC_MIN", 10.0, 0.0, 1e4, "control units",
             "Heading: exciting when std of u over the window is at least this"),
    # Depth: the loop's gains are ten times the heading's per model unit, so the control's noise in
    # a quiet hold (depth noise x Kp) is far above the heading's; at the heading's threshold the
    # hold counted as excitation and the delay scan drifted on noise alone (docs/EXPERIMENTS.md).
    ParamDef("ID_D_EXC_MIN", 100.0, 0.0, 1e5, "control units",
             "Depth: exciting when std of u over the window is at least this"),
    ParamDef("ID_EXC_GATE", 1, 0, 1, "", "1: stop learning while not exciting (holds drift otherwise)", is_int=True),
    # Validity bounds: about x0.5 .. x3 of the offline models (seed 001 eqs. 54, 59). The biased
    # angle ARX finds a far too short tau at compass noise; the lower bound is what rejects it.
    ParamDef("ID_H_MODEL", 0, 0, 2, "",
             "Heading model: 0 rate ARX, 1 paper's angle ARX (eq. 43), 2 two-b", is_int=True),
    ParamDef("ID_H_K_MIN", 0.01, 0.0, 10.0, "deg/s/unit", "Heading K lower bound for validity"),
    ParamDef("ID_H_K_MAX", 0.1, 0.0, 10.0, "deg/s/unit", "Heading K upper bound for validity"),
    ParamDef("ID_H_TAU_MIN", 1.5, 0.0, 100.0, "s", "Heading tau lower bound for validity"),
    ParamDef("ID_H_TAU_MAX", 15.0, 0.0, 1000.0, "s", "Heading tau upper bound for validity"),
    ParamDef("ID_H_RES_MAX", 0.05, 0.0, 1e6, "(deg/s)^2", "Heading residual variance bound (rate model units)"),
    # The residual is mostly the rate sensor's noise: the fixed bounds were set on a lighter gyro
    # than the vehicle's, whose quiet-hold residual alone is 0.03-0.045 (deg/s)^2 against the 0.05
    # bound, so validity flickered on noise and a turn's settling left it invalid for the whole
    # hold after (docs/EXPERIMENTS.md, selftune-heading). The bound is therefore also this many
    # times the variance of the a-priori errors in quiet holds (the noise floor the model cannot beat).
    ParamDef("ID_RES_FLOOR_K", 2.0, 0.0, 100.0, "",
             "Residual bound is at least this x the quiet-hold error variance (the noise floor); 0 = off"),
    # Saturation: a law at its output limit turns at the rate where the quadratic drag matters
    # (docs/EXPERIMENTS.md, predictive-heading) and its input carries no
    # information beyond the limit; such samples (and the delay scan's reach after them) are neither
    # learned nor judged, so a long turn neither drags the linear model nor invalidates it.
    ParamDef("ID_H_USAT", 990.0, 0.0, 1e6, "control units", "Heading: |u| at or above this is saturated (0 = off)"),
    ParamDef("ID_D_USAT", 2400.0, 0.0, 1e6, "control units", "Depth: |u| at or above this is saturated (0 = off)"),
    ParamDef("ID_D_MODEL", 0, 0, 2, "", "Depth model: 0 rate ARX, 1 paper's angle ARX, 2 two-b", is_int=True),
    ParamDef("ID_D_K_MIN", 0.0015, 0.0, 10.0, "cm/s/unit", "Depth K lower bound for validity (paper 0.0042)"),
    ParamDef("ID_D_K_MAX", 0.015, 0.0, 10.0, "cm/s/unit", "Depth K upper bound for validity"),
    ParamDef("ID_D_TAU_MIN", 0.2, 0.0, 100.0, "s", "Depth tau lower bound for validity"),
    ParamDef("ID_D_TAU_MAX", 2.0, 0.0, 1000.0, "s", "Depth tau upper bound for validity"),
    ParamDef("ID_D_RES_MAX", 1.0, 0.0, 1e6, "(cm/s)^2", "Depth residual variance bound (rate model units)"),
]


@dataclass(frozen=True)
class IdentConfig:
    """Settings of one online identifier (defaults = PARAMS defaults for the heading loop)."""

    sample_s: float = 0.5
    forgetting: float = 0.995
    dead_zone: float = 0.0
    p0: float = 1000.0
    trace_max: float = 1e6
    trace_min: float = 0.0
    reset_period: int = 0
    nc: int = 0
    delay_max: int = 9
    window: int = 40
    res_window: int = 60
    conv_tol: float = 0.15
    excitation_min: float = 10.0
    gate_learning: bool = True
    k_bounds: tuple[float, float] = (0.01, 0.1)
    tau_bounds_s: tuple[float, float] = (1.5, 15.0)
    residual_max: float = 0.05
    residual_floor_ratio: float = 2.0  # the bound is at least this x the quiet-hold residual; 0 = off
    u_saturation: float = 0.0          # |u| at or above this is saturated; 0 = off
    delay_hysteresis: float = 0.9

    @classmethod
    def from_params(cls, params: Mapping[str, float], loop: str) -> IdentConfig:
        """Read the ID_* parameters (a ParamRegistry or a dict) for ``loop`` 'heading' or 'depth'."""
        if loop not in ("heading", "depth"):
            raise ValueError(f"loop must be 'heading' or 'depth', got {loop!r}")
        p = "ID_H_" if loop == "heading" else "ID_D_"
        return cls(sample_s=params["ID_SAMPLE_S"], forgetting=params["ID_LAMBDA"], dead_zone=params["ID_DEADZONE"],
                   p0=params["ID_P0"], trace_max=params["ID_TRACE_MAX"], trace_min=params["ID_TRACE_MIN"],
                   reset_period=int(params["ID_RESET_N"]), nc=int(params["ID_NC"]),
                   delay_max=int(params["ID_DELAY_MAX"]), window=int(params["ID_WINDOW"]),
                   res_window=int(params["ID_RES_WINDOW"]), conv_tol=params["ID_CONV_TOL"],
                   excitation_min=params["ID_EXC_MIN" if loop == "heading" else "ID_D_EXC_MIN"],
                   gate_learning=bool(params["ID_EXC_GATE"]),
                   k_bounds=(params[p + "K_MIN"], params[p + "K_MAX"]),
                   tau_bounds_s=(params[p + "TAU_MIN"], params[p + "TAU_MAX"]),
                   residual_max=params[p + "RES_MAX"], residual_floor_ratio=params["ID_RES_FLOOR_K"],
                   u_saturation=params[p + "USAT"],
                   delay_hysteresis=params["ID_DELAY_HYST"])

    @staticmethod
    def model_from_params(params: Mapping[str, float], loop: str) -> str:
        return MODELS[int(params["ID_H_MODEL" if loop == "heading" else "ID_D_MODEL"])]


@dataclass(frozen=True)
class IdentEstimate:
    """The identifier's output at one sample: model, K, tau, delay and the validity judgement."""

    time_s: float
    model: str
    a1: float                 # eq. 43 coefficients (for the rate model, the equivalent ones:
    a2: float                 #   a2 = a, a1 = -(1 + a), b1 = T b; see params_from_theta)
    b1: float
    b2: float                 # 0 except for the two-b model
    K: float                  # model units (deg/s or cm/s per control unit)
    tau_s: float
    delay_steps: int
    delay_s: float
    residual_var: float       # recent mean square a-priori error of the chosen d (model units^2)
    residual_bound: float     # the bound it is judged on: residual_max, or more from the noise floor
    valid: bool
    converged: bool
    bounded: bool
    residual_ok: bool
    excited: bool
    n_samples: int
    n_resets: int


def params_from_theta(model: str, theta: np.ndarray,
                      sample_s: float) -> tuple[float, float, float, float, float, float]:
    """(a1, a2, b1, b2, K, tau) of an estimator's theta for ``model``, in the paper's eq. 43 form.

    For the rate model r_k = a r_k-1 + b u_k-1-d the equivalent angle-model
    coefficients are given (eq. 58 with eq. 47): a2 = a, a1 = -(1 + a), b1 = T b.
    """
    if model == "rate":
        a, b = -theta[0], theta[1]
        K, tau = rate_model_params(a, b, sample_s)
        return -(1.0 + a), a, sample_s * b, 0.0, K, tau
    a1, a2, b1 = theta[0], theta[1], theta[2]
    b2 = theta[3] if model == "angle2b" else 0.0
    return a1, a2, b1, b2, gain_from_b1(b1 + b2, a2, sample_s), tau_from_a2(a2, sample_s)


class OnlineIdentifier:
    """Recursive identification of one loop with a delay scan and a validity judgement."""

    def __init__(self, model: str = "rate", config: IdentConfig = IdentConfig(), *, scale: float = 1.0,
                 angular: bool = False, fuse_aux: bool = False):
        if model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {model!r}")
        if fuse_aux and model == "rate":
            raise ValueError("fuse_aux fuses a second angle sensor; it needs an angle model")
        if not (config.k_bounds[0] < config.k_bounds[1] and config.tau_bounds_s[0] < config.tau_bounds_s[1]):
            raise ValueError(f"empty bounds: K {config.k_bounds}, tau {config.tau_bounds_s}")
        self.model = model
        self.config = config
        self.scale = float(scale)
        self.angular = angular
        self.fuse_aux = fuse_aux
        self._period = 2.0 * math.pi * self.scale if angular else None
        self.reset()

    def reset(self) -> None:
        """Start again from nothing (parameters, covariances and history)."""
        c = self.config
        na, nb = _STRUCTURE[self.model]
        self.delays = list(range(c.delay_max + 1))
        self._bank = {d: ArmaxEstimator(na, nb, d, nc=c.nc, n_sensors=2 if self.fuse_aux else 1,
                                        forgetting=c.forgetting, p0=c.p0, dead_zone=c.dead_zone,
                                        trace_max=c.trace_max, trace_min=c.trace_min, reset_period=c.reset_period)
                      for d in self.delays}
        self._res = {d: deque(maxlen=c.res_window) for d in self.delays}
        self._quiet: deque[float] = deque(maxlen=c.res_window)     # a-priori errors of quiet-hold samples
        self._u_hist: deque[float] = deque(maxlen=c.window + c.delay_max + 1)
        self._sat_hist: deque[bool] = deque(maxlen=c.delay_max + 2)   # u_k-1-d for every d, and u_k
        self._hist: deque[tuple[int, float, float]] = deque(maxlen=c.window)
        self._delay = 0
        self._last_t: float | None = None
        self._last_y: float | None = None
        self._last_y_aux: float | None = None
        self._u_sum = 0.0
        self._u_time = 0.0
        self._latched = False
        self.n_samples = 0
        self.n_gaps = 0
        self.estimate: IdentEstimate | None = None

    # -- inputs ---------------------------------------------------------------------------------

    @property
    def control_observed(self) -> bool:
        """Some control was observed since the last sample (update may then omit ``u``)."""
        return self._u_time > 0.0

    def observe_control(self, u: float, dt_s: float) -> None:
        """Accumulate the control applied for dt_s (called by the control loop at its own rate)."""
        if math.isfinite(u) and dt_s > 0.0:
            self._u_sum += u * dt_s
            self._u_time += dt_s

    def _unwrap(self, y: float, last: float | None) -> float:
        if self._period is None or last is None:
            return y
        return last + wrap_pi(y - last, self._period)

    def update(self, time_s: float, y: float, rate: float, u: float | None = None,
               y_aux: float | None = None) -> IdentEstimate | None:
        """One identification sample.

        ``y``, ``rate`` are measured at ``time_s`` (SI units); ``u`` is the
        control held (its mean) over the sample period that ends at
        ``time_s``; if None, the mean of what ``observe_control`` saw since
        the last sample is used. ``y_aux`` is the second angle sensor when
        ``fuse_aux``. Returns the new estimate, or None when the sample came
        sooner than 0.75 ID_SAMPLE_S after the last one (ignored).
        A gap over 1.5 periods restarts the signal history (not the estimates).
        """
        T = self.config.sample_s
        if not all(math.isfinite(v) for v in (time_s, y, rate)):
            raise ValueError(f"non-finite identification sample t={time_s} y={y} rate={rate}")
        if u is None:
            if self._u_time <= 0.0:
                raise ValueError("no control given and none observed since the last sample")
            u = self._u_sum / self._u_time
        if not math.isfinite(u):
            raise ValueError(f"non-finite control {u}")
        if self._last_t is not None:
            dt = time_s - self._last_t
            if 0.0 <= dt < 0.75 * T:
                return None
            if dt < 0.0 or dt > 1.5 * T:
                self.n_gaps += 1
                for est in self._bank.values():
                    est.restart()
                self._last_y = self._last_y_aux = None
        self._u_sum = self._u_time = 0.0
        self._last_t = time_s
        self.n_samples += 1

        ys = self.scale * y
        ys = self._unwrap(ys, self._last_y)
        self._last_y = ys
        out: float | list[float]
        if self.model == "rate":
            out = self.scale * rate
        elif self.fuse_aux:
            if y_aux is None or not math.isfinite(y_aux):
                raise ValueError("fuse_aux identifier needs a finite y_aux")
            ya = self._unwrap(self.scale * y_aux, self._last_y_aux if self._last_y_aux is not None else ys)
            self._last_y_aux = ya
            out = [ys, ya]
        else:
            out = ys

        self._u_hist.append(float(u))
        excited = (len(self._u_hist) >= 2 and float(np.std(self._u_hist)) >= self.config.excitation_min)
        usat = self.config.u_saturation
        self._sat_hist.append(usat > 0.0 and abs(u) >= usat)
        saturated = any(self._sat_hist)
        learn = (excited or not self.config.gate_learning) and not saturated
        for d, est in self._bank.items():
            err = est.push(out, u, learn=learn)
            if err is not None and not saturated:
                self._res[d].append(err * err)
                if d == self._delay and not excited:
                    self._quiet.append(err)
        if saturated:
            # neither learned nor judged: the last judgement stands (as in a quiet hold)
            return self._judge(time_s, False)
        self._choose_delay(excited)
        return self._judge(time_s, excited)

    # -- judgement ------------------------------------------------------------------------------

    def residual_variances(self) -> dict[int, float]:
        """Recent mean square a-priori error for each candidate delay (online Table 2 / 4)."""
        return {d: (float(np.mean(r)) if r else math.nan) for d, r in self._res.items()}

    def delay_table(self) -> list[tuple[int, float, float, float]]:
        """(d, residual variance, K, tau) for every candidate delay (online Tables 2-5)."""
        v = self.residual_variances()
        rows = []
        for d, est in self._bank.items():
            *_, K, tau = params_from_theta(self.model, est.theta, self.config.sample_s)
            rows.append((d, v[d], K, tau))
        return rows

    def residual_bound(self) -> float:
        """The residual variance bound: ``residual_max``, or ``residual_floor_ratio`` x the noise floor,
        the variance of the a-priori errors of the last ``res_window`` quiet-hold samples (once
        ``window`` of them exist)."""
        c = self.config
        if c.residual_floor_ratio > 0.0 and len(self._quiet) >= min(c.window, c.res_window):
            # the variance, not the mean square: a steady input that a disturbance cancels (a pull
            # rope's moment) makes the model predict motion that never comes, a steady error that
            # is model error, not noise
            return max(c.residual_max, c.residual_floor_ratio * float(np.var(self._quiet)))
        return c.residual_max

    def _choose_delay(self, excited: bool) -> None:
        # Only while excited: in a quiet hold every d fits the noise equally well.
        if not excited:
            return
        v = self.residual_variances()
        full = {d: x for d, x in v.items() if len(self._res[d]) == self._res[d].maxlen and math.isfinite(x)}
        if not full:
            return
        best = min(full, key=full.get)
        cur = full.get(self._delay, math.inf)
        if full[best] < self.config.delay_hysteresis * cur:   # no flicker between near-equal delays
            self._delay = best

    def _judge(self, time_s: float, excited: bool) -> IdentEstimate:
        c = self.config
        d = self._delay
        est = self._bank[d]
        a1, a2, b1, b2, K, tau = params_from_theta(self.model, est.theta, c.sample_s)
        self._hist.append((d, K, tau))
        res = self._res[d]
        resid = float(np.mean(res)) if res else math.nan
        # A least-variance delay at the edge of the scan means the scan did not bracket the
        # minimum (the biased angle ARX's signature in the notes), so it is not a bounded estimate.
        bounded = ((c.k_bounds[0] <= K <= c.k_bounds[1]) and (c.tau_bounds_s[0] <= tau <= c.tau_bounds_s[1])
                   and (d < c.delay_max or c.delay_max == 0))
        bound = self.residual_bound()
        residual_ok = math.isfinite(resid) and resid <= bound and len(res) >= min(c.window, c.res_window)
        converged = False
        if len(self._hist) == self._hist.maxlen and len({h[0] for h in self._hist}) == 1:
            Ks = np.array([h[1] for h in self._hist])
            taus = np.array([h[2] for h in self._hist])
            if np.all(np.isfinite(Ks)) and np.all(np.isfinite(taus)):
                converged = bool(np.ptp(Ks) <= c.conv_tol * abs(np.mean(Ks))
                                 and np.ptp(taus) <= c.conv_tol * abs(np.mean(taus)))
        good = bounded and residual_ok and converged
        if excited:
            self._latched = good
        valid = good and (excited or self._latched)
        self.estimate = IdentEstimate(
            time_s=time_s, model=self.model, a1=float(a1), a2=float(a2), b1=float(b1), b2=float(b2),
            K=float(K), tau_s=float(tau), delay_steps=d, delay_s=d * c.sample_s, residual_var=resid,
            residual_bound=bound, valid=valid, converged=converged, bounded=bounded, residual_ok=residual_ok,
            excited=excited, n_samples=self.n_samples, n_resets=sum(e.rls.n_resets for e in self._bank.values()))
        return self.estimate
