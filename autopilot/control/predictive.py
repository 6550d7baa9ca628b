"""Predictive PID of seed 001 Fig. 8: a Smith-predictor-style law on the identified model.

The heading loop has a 3 s transport delay (six steps at 0.5 s, seed 001
section 7.2). The plant over [t, t + Td] is driven by the inputs already sent
over [t - Td, t], so the state at t + Td follows exactly from the measured
state now (angle and gyro rate) and those inputs, through the identified
model rate/u = K / (tau s + 1), output = integral of rate (exact hold
propagation, any control period). The PID of eqs. 48-53 (control/pid.py's core)
then acts on that predicted angle and rate, so it sees the delay-free plant.

This is the predictor form of the Smith scheme: for this integrating plant
the classic Smith structure (model output minus its delayed copy added to
the measurement) cannot reject a constant input disturbance, whereas
predicting from the measured state can, and it uses the gyro, which the
identification study shows is the well-measured signal.

Prediction validity (the supervisor's "predictor valid", seed 001 Fig. 8):
the model is run from the state measured ``check_s`` ago, with the inputs
sent since (delayed by the model's delay), and compared with the
measurement now; the predictor is valid when the RMS of these errors over
the last ``valid_window_s`` is within ``err_max`` (model units: deg for the
heading). The horizon is fixed rather than the model's delay, so that a
model delay that is too short still shows. ``track`` keeps the predictor running on the applied
output while another law is active, so validity is known before the switch.

Everything the law is built from is one ``PredictiveConfig`` (the PP_* parameters: ``from_params``).

Two modes (``two_mode``, PP_MODES 2): at 1 knot the yaw channel has a slow
sway-yaw mode beside the fast one, and the first-order model predicts only
one (docs/EXPERIMENTS.md, predictive-heading). The two-mode rate model
r_k = -a1 r_k-1 - a2 r_k-2 + b1 u_k-1-d + b2 u_k-2-d is then identified by the
adaptive layer's ``TwoModeLearner`` (autopilot/adaptive/twomode.py: RLS at
``sample_s`` on the measured rate and the inputs this law sent, which it hands
over from its records, the delay d taken from the first-order model) and, once that
model is usable and predicts the angle change over the delay no worse than
the first-order one, propagates it over the delay instead: from the rate now
and one sample ago, with the inputs in flight, the angle by the trapezoid of
the predicted rates. The validity check runs on the model in use. The paper's
K, tau and d stay the identification the layer reports and the design's.

Gains: fixed ``gains`` if given (e.g. the paper's Kp 10, Kd 20 for the
comparison of Figs. 19-20), otherwise eqs. 41, 42, 50 on the model with the
design (wn, zeta): with the delay removed the design can be faster than the
plain self-tuning law's.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass
from operator import itemgetter

import numpy as np

from autopilot.adaptive.models import LoopModel, zoh_step
from autopilot.adaptive.twomode import NB, TwoModeLearner, arx2_run
from autopilot.control.base import LoopState
from autopilot.control.pid import PidGains
from autopilot.control.selftuning import design_gains, loop_error, separated_pid
from autopilot.mathutil import wrap_pi
from autopilot.params import ParamDef

PARAMS = [
    ParamDef("PP_WN", 0.5, 0.01, 5.0, "rad/s",
             "Predictive PID design natural frequency (eqs. 41-42 on the delay-free model)"),
    ParamDef("PP_ZETA", 0.9, 0.1, 3.0, "", "Predictive PID design damping ratio"),
    ParamDef("PP_ETA", 2.0, 0.0, 1000.0, "deg or m", "Integral separation band of the predictive PID (eq. 49)"),
    ParamDef("PP_EPS", 0.0, 0.0, 2.0, "", "Robust term scale of the predictive PID (eq. 53)"),
    ParamDef("PP_HERR_MAX", 2.0, 0.0, 180.0, "deg", "Heading predictor valid while its RMS error is within this"),
    ParamDef("PP_DERR_MAX", 0.1, 0.0, 100.0, "m", "Depth predictor valid while its RMS error is within this"),
    ParamDef("PP_VALID_S", 10.0, 0.5, 600.0, "s", "Window of the prediction-error RMS"),
    ParamDef("PP_CHECK_S", 3.0, 0.1, 30.0, "s", "Horizon of the model check behind the predictor's validity"),
    ParamDef("PP_MODES", 1, 1, 2, "", "Predictor model: 1 the identified first-order K, tau (hover); 2 also a "
             "two-mode rate model (1 knot: sway-yaw coupling), used once usable and not clearly worse, with "
             "its companions (rate offset, Smith-corrected integral and P error)", is_int=True),
    ParamDef("PP_LAMBDA", 0.998, 0.9, 1.0, "", "Forgetting factor of the two-mode model's RLS (0.998 ~ 250 s)"),
    ParamDef("PP_MIN_N", 80, 4, 10000, "samples", "Two-mode model used after this many learned samples", is_int=True),
]

def _block_end(block: tuple[float, float, float]) -> float:
    return block[0] + block[1]


# What PP_MODES 2 turns on beside the two-mode model: the rate-offset estimate (20 s), the integral
# on the Smith-corrected predicted error, and the classic Smith correction of P's error.
TWO_MODE_COMPANIONS = {"bias_tc_s": 20.0, "smith_integral": True, "correction": 1.0}

_MERGE_S = 0.1          # s, the input record's block length (see _advance)
_HISTORY_MAX_S = 30.0   # longest delay the predictor can bridge


@dataclass(frozen=True)
class PredictiveConfig:
    """Everything the predictive PID is built from (the PP_* parameters, ``from_params``)."""

    gains: PidGains | None = None      # fixed kp, ki, kd (e.g. the paper's Kp 10, Kd 20); None: eqs. 41, 42, 50
    wn: float = 0.5                    # design natural frequency, rad/s
    zeta: float = 0.9                  # design damping ratio
    eta: float = 2.0                   # integral separation band, model units (eq. 49)
    epsilon: float = 0.0               # robust term scale (eq. 53)
    i_limit: float = 300.0             # |integral term|, control units
    output_limit: float = 1000.0       # |output|, control units
    bump_tc_s: float = 2.0             # fade of the bumpless-transfer offset
    scale: float = 1.0                 # model units per SI unit
    angular: bool = False              # the value is an angle (errors wrapped the short way)
    err_max: float = 2.0               # predictor valid while its RMS error is within this (model units)
    valid_window_s: float = 10.0       # window of that RMS
    check_s: float = 3.0               # horizon of the model check behind it
    name: str = "predictive"
    # the two-mode model (PP_MODES 2) and its companions (docs/ADAPTIVE.md), which PP_MODES 2 turns on
    # together (the TWO_MODE_* values; measured together, docs/EXPERIMENTS.md issue 15)
    two_mode: bool = False
    sample_s: float = 0.5              # the two-mode model's sample period
    forgetting: float = 0.998
    min_samples: int = 80
    excitation_min: float = 10.0       # learning gates, as the first-order identifier's
    u_saturation: float | None = None  # None: just inside the output limit (as ID_H_USAT)
    bias_tc_s: float = 0.0             # rate-offset estimate's time constant; 0 = off
    smith_integral: bool = False       # integral on the predicted error corrected by the prediction's error now
    correction: float = 0.0            # weight of the prediction's error now in P's error (classic Smith)

    def __post_init__(self):
        if self.err_max < 0 or self.valid_window_s <= 0 or self.check_s <= 0:
            raise ValueError("err_max must be >= 0, valid_window_s and check_s > 0")
        if self.bias_tc_s < 0:
            raise ValueError("bias_tc_s must be >= 0")
        if self.two_mode and not self.sample_s > 0:
            raise ValueError("sample_s must be > 0")

    @classmethod
    def from_params(cls, params, *, loop: str = "heading", scale: float = 1.0, angular: bool = False,
                    gains: PidGains | None = None, i_limit: float = 300.0, output_limit: float = 1000.0,
                    name: str = "predictive") -> PredictiveConfig:
        """From the PP_* parameters; ``loop`` picks PP_HERR_MAX or PP_DERR_MAX and the ID_* gates."""
        heading = loop == "heading"

        def get(key, default):
            return params[key] if key in params else default
        usat = get("ID_H_USAT" if heading else "ID_D_USAT", 0.0)
        return cls(gains=gains, wn=params["PP_WN"], zeta=params["PP_ZETA"], eta=params["PP_ETA"],
                   epsilon=params["PP_EPS"], i_limit=i_limit, output_limit=output_limit, scale=scale,
                   angular=angular, err_max=params["PP_HERR_MAX"] if heading else params["PP_DERR_MAX"],
                   valid_window_s=params["PP_VALID_S"], check_s=params["PP_CHECK_S"], name=name,
                   two_mode=int(params["PP_MODES"]) == 2, sample_s=get("ID_SAMPLE_S", 0.5),
                   forgetting=params["PP_LAMBDA"], min_samples=int(params["PP_MIN_N"]),
                   excitation_min=get("ID_EXC_MIN" if heading else "ID_D_EXC_MIN", 10.0),
                   u_saturation=usat if usat > 0 else None,
                   **(TWO_MODE_COMPANIONS if int(params["PP_MODES"]) == 2 else {}))


class PredictivePid:
    """Controller: PID on the state predicted one delay ahead by the identified model."""

    def __init__(self, model: LoopModel, config: PredictiveConfig = PredictiveConfig()):
        if not (0.0 <= model.delay_s <= _HISTORY_MAX_S):
            raise ValueError(f"delay {model.delay_s} s outside 0..{_HISTORY_MAX_S} s")
        c = self.config = config
        self.name = c.name
        self.scale = c.scale
        self.angular = c.angular
        self.wn, self.zeta = c.wn, c.zeta
        self.model = model
        self.core = separated_pid(c.gains or design_gains(model.K, model.tau_s, c.wn, c.zeta), eta=c.eta,
                                  epsilon=c.epsilon, i_limit=c.i_limit, output_limit=c.output_limit,
                                  bump_tc_s=c.bump_tc_s)
        self._period = 2.0 * math.pi * c.scale if c.angular else None
        self.n_nonfinite = 0
        self.sample_s = float(c.sample_s)
        usat = 0.99 * c.output_limit if c.u_saturation is None else c.u_saturation
        self.learner = (TwoModeLearner(c.sample_s, c.forgetting, c.excitation_min, usat, c.min_samples)
                        if c.two_mode else None)
        self._clear_history()

    @classmethod
    def from_params(cls, params, model: LoopModel, **kw) -> PredictivePid:
        """Build from the PP_* parameters (``PredictiveConfig.from_params``'s keywords)."""
        return cls(model, PredictiveConfig.from_params(params, **kw))

    def _clear_history(self) -> None:
        self._inputs: deque[tuple[float, float, float]] = deque()  # (start time_s, duration_s, u), oldest first
        self._rebuild_sums(0.0)
        self._pending: tuple[float, float] | None = None            # (time_s, u) sent, duration not yet known
        self._snapshots: deque = deque()   # (time_s, y, rate, the two mean rates or None) to check
        self._errors: deque[tuple[float, float]] = deque()           # (time_s, error^2)
        self._first_check: float | None = None
        self.last_prediction = (math.nan, math.nan)
        self._rates: deque[tuple[float, float]] = deque()           # (time_s, rate) measured, last 2 samples
        self._cum: tuple[np.ndarray, np.ndarray] | None = None       # the input record's integral (per cycle)
        self._rate_cum: tuple[np.ndarray, np.ndarray] | None = None  # the rate record's integral (per cycle)
        self._bias = 0.0                                              # the rate's offset (model units)
        self._predictions: deque[tuple[float, float]] = deque()      # (for time_s, predicted y) in flight
        self._bias_last: tuple[float, float, float] | None = None     # (time_s, y, raw rate) last seen

    # -- model --------------------------------------------------------------------------------

    def set_model(self, K: float, tau_s: float, delay_s: float) -> None:
        """Take a newly identified model (and retune, unless the gains are fixed); bumpless."""
        if not (K > 0 and tau_s > 0 and 0.0 <= delay_s <= _HISTORY_MAX_S):
            raise ValueError(f"bad model K={K} tau={tau_s} delay={delay_s}")
        self.model = LoopModel(K, tau_s, delay_s)
        if self.config.gains is None:
            self.core.retune(design_gains(K, tau_s, self.wn, self.zeta))

    def set_design(self, wn: float, zeta: float) -> None:
        """A new design (wn, zeta) on the current model (bumpless); fixed gains stay fixed."""
        self.wn, self.zeta = wn, zeta
        if self.config.gains is None:
            self.core.retune(design_gains(self.model.K, self.model.tau_s, wn, zeta))

    def _propagate(self, y: float, rate: float, t_from: float, t_to: float) -> tuple[float, float]:
        """Model state at plant time t_to from (y, rate) at t_from; the plant sees u(s - delay).

        Inputs not in the record (before it started) are taken as 0. The hold propagation of
        ``_propagate_reference`` in closed form: over the input interval [a, b] that drives
        [t_from, t_to], tau r' = -r + K u gives
            r(b) = e^(-(b - a)/tau) r + K sum_blocks u (e^(-(b - hi)/tau) - e^(-(b - lo)/tau))
            y(b) = y + tau (r - r(b)) + K integral(u)      (y' = r: integrate tau r' = -r + K u)
        and the sum and the integral are differences of running sums kept as the record grows
        (``_sums``), cut at a and b inside the two end blocks: a few exps instead of a
        zero-order-hold step per block.
        """
        m = self.model
        tau = m.tau_s
        if tau != self._sum_tau:
            self._rebuild_sums(self._sum_ref)
        a, b = t_from - m.delay_s, t_to - m.delay_s
        record = self._inputs
        hi_k = bisect.bisect_left(record, b, key=itemgetter(0)) - 1      # the newest block starting before b
        lo_k = bisect.bisect_right(record, a, key=_block_end)            # the oldest block ending after a
        acc = integral = 0.0
        if lo_k <= hi_k:
            ref = self._sum_ref
            ws, cs = self._w_sum, self._c_sum
            acc = ws[hi_k] - (ws[lo_k - 1] if lo_k else self._w_base)
            integral = cs[hi_k] - (cs[lo_k - 1] if lo_k else self._c_base)
            ts, dur, u = record[hi_k]
            if ts + dur > b:                                              # cut the newest block at b
                acc -= u * (math.exp((ts + dur - ref) / tau) - math.exp((b - ref) / tau))
                integral -= u * (ts + dur - b)
            ts, dur, u = record[lo_k]
            if ts < a:                                                    # and the oldest at a
                acc -= u * (math.exp((a - ref) / tau) - math.exp((ts - ref) / tau))
                integral -= u * (a - ts)
            acc *= math.exp((ref - b) / tau)
        r_end = math.exp((a - b) / tau) * rate + m.K * acc
        return y + tau * (rate - r_end) + m.K * integral, r_end

    # the running sums behind _propagate: per block, to its end, of u (e^((end - ref)/tau) -
    # e^((start - ref)/tau)) and of u dt; the reference time moves forward (a rebuild) before the
    # exponentials grow large, and a new tau rebuilds them
    def _rebuild_sums(self, time_s: float) -> None:
        self._sum_ref, self._sum_tau = time_s, self.model.tau_s
        self._w_base = self._c_base = 0.0
        self._w_sum, self._c_sum = deque(), deque()
        for block in self._inputs:
            self._push_sum(block)

    def _push_sum(self, block: tuple[float, float, float]) -> None:
        ts, dur, u = block
        tau, ref = self._sum_tau, self._sum_ref
        self._w_sum.append((self._w_sum[-1] if self._w_sum else self._w_base)
                           + u * (math.exp((ts + dur - ref) / tau) - math.exp((ts - ref) / tau)))
        self._c_sum.append((self._c_sum[-1] if self._c_sum else self._c_base) + u * dur)

    def _book_input(self, block: tuple[float, float, float], merge: bool) -> None:
        """Append a block to the input record (or replace the last one by its merge)."""
        if merge:
            self._inputs[-1] = block
            self._w_sum.pop()
            self._c_sum.pop()
        else:
            self._inputs.append(block)
        self._push_sum(block)

    def _drop_oldest_input(self) -> None:
        self._inputs.popleft()
        self._w_base, self._c_base = self._w_sum.popleft(), self._c_sum.popleft()

    def _propagate_reference(self, y: float, rate: float, t_from: float, t_to: float) -> tuple[float, float]:
        """Model state at plant time t_to from (y, rate) at t_from; the plant sees u(s - delay).

        Inputs not in the record (before it started) are taken as 0. The reference of
        ``_propagate`` (one exact hold step per block; tests/autopilot/control/ holds them equal).
        """
        m = self.model
        a, b = t_from - m.delay_s, t_to - m.delay_s        # the input interval that drives [t_from, t_to]
        segs = []
        cursor = b
        for ts, dur, u in reversed(self._inputs):          # newest first
            te = ts + dur
            if te <= a:
                break
            if ts >= cursor:
                continue
            hi = min(te, cursor)
            lo = max(ts, a)
            if cursor > hi:
                segs.append((0.0, cursor - hi))             # a hole in the record
            if hi > lo:
                segs.append((u, hi - lo))
            cursor = lo
        if cursor > a + 1e-12:
            segs.append((0.0, cursor - a))
        for u, h in reversed(segs):                          # oldest first
            y, rate = zoh_step(y, rate, u, h, m.K, m.tau_s)
        return y, rate

    def predict(self, y: float, rate: float, time_s: float) -> tuple[float, float]:
        """(y, rate) one delay ahead of ``time_s``, in model units, from the measured ones and the inputs in flight."""
        if self._arx is not None:
            means = self._recent_means(time_s)
            d = self._arx_delay()
            if means is not None and d is not None:
                return self._propagate_arx(y, means[0], means[1], time_s, d)
        return self._propagate(y, rate, time_s, time_s + self.model.delay_s)

    # -- the two-mode model ---------------------------------------------------------------------

    def _arx_delay(self) -> int | None:
        """The model's delay in whole samples, or None when it is not one (then no two-mode model)."""
        d = round(self.model.delay_s / self.sample_s)
        return d if abs(d * self.sample_s - self.model.delay_s) < 1e-6 else None

    @property
    def _arx(self) -> np.ndarray | None:
        """The two-mode model in use, or None (the first-order one)."""
        return self.learner.model if self.learner is not None else None

    @property
    def using_two_mode(self) -> bool:
        return self._arx is not None

    def _input_integral(self) -> tuple[np.ndarray, np.ndarray]:
        """Breakpoints (time_s, integral of u dt) of the input record; 0 outside it (as _propagate)."""
        if self._cum is None:
            ts, cs = [], []
            c = 0.0
            for t0, dur, u in self._inputs:
                ts += [t0, t0 + dur]
                cs += [c, c + u * dur]
                c += u * dur
            self._cum = (np.array(ts or [0.0]), np.array(cs or [0.0]))
        return self._cum

    def _input_means(self, starts: np.ndarray) -> np.ndarray:
        """Mean of the input over [s, s + sample_s) for each start s."""
        tb, cb = self._input_integral()
        return (np.interp(starts + self.sample_s, tb, cb) - np.interp(starts, tb, cb)) / self.sample_s

    def _recent_means(self, time_s: float) -> tuple[float, float] | None:
        """Mean measured rate over [t - T, t] and [t - 2T, t - T] (trapezoid of the record), or None
        while the record is shorter."""
        T = self.sample_s
        if self._rate_cum is None:
            if len(self._rates) < 2:
                return None
            tr = np.fromiter((x[0] for x in self._rates), float, len(self._rates))
            rr = np.fromiter((x[1] for x in self._rates), float, len(self._rates))
            cum = np.concatenate(([0.0], np.cumsum(0.5 * (rr[1:] + rr[:-1]) * np.diff(tr))))
            self._rate_cum = (tr, cum)
        tr, cum = self._rate_cum
        if tr[0] > time_s - 2.0 * T + 1e-9 or tr[-1] < time_s - 1e-9:
            return None
        c = np.interp([time_s - 2.0 * T, time_s - T, time_s], tr, cum)
        return float((c[2] - c[1]) / T), float((c[1] - c[0]) / T)

    def _propagate_arx(self, y: float, r0: float, r_prev: float, t_from: float, n: int) -> tuple[float, float]:
        """(y, rate) n samples after t_from by the two-mode model on a grid anchored at t_from.

        r0, r_prev: the mean rates over the two samples before t_from. The mean rates over the n
        samples after follow from twomode's relation with U_i the mean input over
        [t_from + i T, t_from + (i + 1) T); the angle is T times their sum (exact), the rate at the
        end the last mean brought forward half a sample on the trend of the last two.
        """
        if n <= 0:
            return y, r0
        T = self.sample_s
        d = self._arx_delay() or 0
        nb = NB
        u_past = self._input_means(t_from + (np.arange(n + nb - 1) - nb + 1 - d) * T)
        rates = arx2_run(self._arx, r0, r_prev, u_past, n)
        before = rates[-2] if n >= 2 else r0
        return y + T * sum(rates), 1.5 * rates[-1] - 0.5 * before

    def _prediction_for(self, time_s: float) -> float | None:
        """The value predicted (one delay ago) for ``time_s``: the nearest in flight, if within 0.1 s."""
        best = None
        for tp, yp in self._predictions:
            if abs(tp - time_s) <= 0.1 and (best is None or abs(tp - time_s) < abs(best[0] - time_s)):
                best = (tp, yp)
            if tp > time_s + 0.1:
                break
        return None if best is None else best[1]

    def _rate_bias(self, t: float, y: float, r: float) -> float:
        """Low-passed (rate - d value / dt): the measured rate's offset from the measured value's motion.

        The navigation's yaw rate is the gyro less the EKF's bias estimate, and that estimate
        wanders while its heading is held by the compass. The predictor integrates the rate over
        the delay, so an offset puts the predicted heading off the heading that comes, on the same
        side after every turn, and the heading goes past the target by that (docs/EXPERIMENTS.md,
        predictive-heading). The value's own motion is the reference here (it is what the law
        controls); over ``bias_tc_s`` the value's noise averages out.
        """
        last = self._bias_last
        self._bias_last = (t, y, r)
        if last is None or not t > last[0]:
            return self._bias
        h = t - last[0]
        dy = y - last[1]
        if self._period is not None:
            dy = wrap_pi(dy, self._period)
        if h > 2.0:                                       # a gap: no comparison across it
            return self._bias
        offset = (0.5 * (r + last[2]) * h - dy) / h
        self._bias += (offset - self._bias) * min(1.0, h / self.config.bias_tc_s)
        return self._bias

    def _sample_two_mode(self, t: float, dt_s: float) -> None:
        """Every sample_s: one sample to the two-mode identification (adaptive/twomode.py)."""
        lr = self.learner
        if lr is None or not lr.due(t, dt_s):
            return
        T = self.sample_s
        u = float(self._input_means(np.array([t - T]))[0])
        peak = max((abs(x[2]) for x in self._inputs if x[0] + x[1] > t - T + 1e-9), default=0.0)
        lr.sample(t, self._recent_means(t), u, peak, self._arx_delay(), (self.model.K, self.model.tau_s))

    @property
    def predictor_valid(self) -> bool:
        if not self._errors or self._first_check is None:
            return False
        if self._errors[-1][0] - self._first_check < self.config.valid_window_s:
            return False                            # not yet a full window of checked predictions
        return self.prediction_rms() <= self.config.err_max

    def prediction_rms(self) -> float:
        if not self._errors:
            return math.nan
        return math.sqrt(sum(e for _, e in self._errors) / len(self._errors))

    # -- stepping ------------------------------------------------------------------------------

    def _advance(self, state: LoopState, dt_s: float) -> tuple[float, float]:
        """Book the last input's duration, check old predictions, and predict from now."""
        t = state.time_s
        if self._pending is not None and t > self._pending[0]:
            t0, u0 = self._pending
            dur = t - t0
            last = self._inputs[-1] if self._inputs else None
            if last is not None and abs(last[0] + last[1] - t0) < 1e-9 and last[1] + dur <= _MERGE_S + 1e-9:
                # Inputs are booked in blocks of up to _MERGE_S (their mean held over the block):
                # the model's tau is seconds, so this costs nothing in accuracy and keeps each
                # prediction to a few dozen exact steps instead of one per control cycle.
                total = last[1] + dur
                self._book_input((last[0], total, (last[2] * last[1] + u0 * dur) / total), merge=True)
            else:
                self._book_input((t0, dur, u0), merge=False)
        self._pending = None
        self._cum = None
        keep = self.model.delay_s + self.config.check_s + 2.0 * max(dt_s, 0.0) + 1.0 + self.sample_s
        while self._inputs and self._inputs[0][0] + self._inputs[0][1] < t - min(keep, _HISTORY_MAX_S):
            self._drop_oldest_input()
        if t - self._sum_ref > 20.0 * self._sum_tau:
            self._rebuild_sums(t)
        y = self.scale * state.value
        r = self.scale * state.rate
        if self.config.bias_tc_s > 0.0:
            r -= self._rate_bias(t, y, r)
        means = None
        if self.learner is not None:
            self._rates.append((t, r))
            self._rate_cum = None
            while len(self._rates) > 2 and self._rates[1][0] < t - 2.0 * self.sample_s - 1e-9:
                self._rates.popleft()
            self._sample_two_mode(t, dt_s)
            means = self._recent_means(t)
        # the check: from the state measured check_s ago, with the inputs since, to the measurement now
        # (a fixed horizon, so a wrong delay shows even when the model's delay is short)
        tol = 0.5 * dt_s if dt_s > 0 else 1e-9
        n_chk = max(1, round(self.config.check_s / self.sample_s))
        horizon = n_chk * self.sample_s if self._arx is not None else self.config.check_s
        while self._snapshots and self._snapshots[0][0] <= t - horizon + tol:
            ts, ys, rs, ms = self._snapshots.popleft()
            if self._arx is not None and ms is not None:
                # on the sample grid from the snapshot; the measurement now brought back to its end
                y_chk, _ = self._propagate_arx(ys, ms[0], ms[1], ts, n_chk)
                y_chk += r * (t - ts - n_chk * self.sample_s)
            else:
                y_chk, _ = self._propagate(ys, rs, ts, t)
            err = y - y_chk
            if self._period is not None:
                err = wrap_pi(err, self._period)
            if self._first_check is None:
                self._first_check = t
            self._errors.append((t, err * err))
        while self._errors and self._errors[0][0] < t - self.config.valid_window_s:
            self._errors.popleft()
        self._snapshots.append((t, y, r, means))
        y_p, r_p = self.predict(y, r, t)
        self.last_prediction = (y_p, r_p)
        if self.config.smith_integral or self.config.correction > 0.0:      # the only readers (update's miss)
            self._predictions.append((t + self.model.delay_s, y_p))
            while len(self._predictions) > 1 and self._predictions[0][0] < t - 2.0 * max(dt_s, 0.0) - 1e-9:
                self._predictions.popleft()
        return y_p, r_p

    def _error(self, reference: float, y_p: float, r_p: float) -> tuple[float, float]:
        pred_state = LoopState(value=y_p / self.scale, rate=r_p / self.scale, time_s=0.0)
        return loop_error(reference, pred_state, self.scale, self.angular)

    def update(self, reference: float, state: LoopState, dt_s: float, limited: bool = False) -> float:
        if not all(math.isfinite(v) for v in (reference, state.value, state.rate, dt_s)):
            self.n_nonfinite += 1
            return 0.0
        if dt_s < 0.0:
            raise ValueError(f"dt_s must be >= 0, got {dt_s}")
        y_p, r_p = self._advance(state, dt_s)
        e, r = self._error(reference, y_p, r_p)
        # P and D act on the predicted state, the integral on the measured error: a steady input
        # that a disturbance cancels (a current's yaw moment) makes the model predict motion that
        # never comes, and an integral of the predicted error would hold the vehicle off the target
        # by that phantom motion. On the measured error the integral ends at zero actual error, as
        # in the classic Smith predictor, whose model terms cancel at rest.
        #
        # With ``smith_integral`` the integral's error is the predicted one corrected by the
        # prediction's own error now (the measurement less what was predicted for now one delay
        # ago): at rest the two model terms cancel as above (the phantom motion is in both), and
        # in a turn it is the delay-free error, so the integral does not wind up over the last
        # degrees of the approach, where the measured error still lags the predicted one by the
        # delay.
        e_meas, _ = loop_error(reference, state, self.scale, self.angular)
        e_int = e_meas
        miss = None
        if self.config.smith_integral or self.config.correction > 0.0:
            then = self._prediction_for(state.time_s)
            if then is not None:
                miss = self.scale * state.value - then
                if self._period is not None:
                    miss = wrap_pi(miss, self._period)
                if self.config.smith_integral:
                    e_int = e - miss
        if miss is not None and self.config.correction > 0.0:
            # the classic Smith correction: the prediction's error now, added to the prediction
            # (a mismatch that lasts, e.g. the navigation's heading settling after a turn, is then
            # seen one delay late rather than never). Not low-passed: that did not help (docs/EXPERIMENTS.md)
            e = e - self.config.correction * miss
        u = self.core.step(e, r, dt_s, limited, i_error=e_int)
        self._pending = (state.time_s, u)
        return u

    def track(self, output: float, reference: float, state: LoopState, dt_s: float) -> None:
        """While another law drives the loop: keep the predictor on the applied ``output``."""
        if not all(math.isfinite(v) for v in (output, state.value, state.rate, dt_s)) or dt_s < 0.0:
            return
        self._advance(state, dt_s)
        self._pending = (state.time_s, float(output))

    def reset(self, output: float = 0.0) -> None:
        """Bumpless restart of the PID; the predictor's input history is kept (it is the plant's)."""
        self.core.reset(output)

    def report(self) -> dict[str, float]:
        g = self.core.gains
        return {"kp": g.kp, "kd": g.kd, "ki": g.ki, "K": self.model.K, "tau": self.model.tau_s,
                "delay": self.model.delay_s, "y_pred": self.last_prediction[0], "r_pred": self.last_prediction[1],
                "pred_rms": self.prediction_rms(), "pred_ok": 1.0 if self.predictor_valid else 0.0,
                "two_mode": 1.0 if self._arx is not None else 0.0, "r_bias": self._bias,
                "out": self.core.last_output, **self.core.terms}
