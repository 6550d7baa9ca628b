"""Predictive PID of seed 001 Fig. 8: a Smith-predictor-style law on the identified model.

The heading loop has a 3 s transport delay (six steps at 0.5 s, seed 001
section 7.2). The plant over [t, t + Td] is driven by the inputs already sent
over [t - Td, t], so the state at t + Td follows exactly from the measured
state now (angle and gyro rate) and those inputs, through the identified
model rate/u = K / (tau s + 1), output = integral of rate (exact hold
propagation, any control period). The PID of eqs. 48-53 (``SeparatedPid``)
then acts on that predicted angle and rate, so it sees the delay-free plant.

This is the predictor form of the Smith scheme: for this integrating plant
the classic Smith structure (model output minus its delayed copy added to
the measurement) cannot reject a constant input disturbance, whereas
predicting from the measured state can, and it uses the gyro, which the
identification notes show is the well-measured signal.

Prediction validity (the supervisor's "predictor valid", seed 001 Fig. 8):
the model is run from the state measured ``check_s`` ago, with the inputs
sent since (delayed by the model's delay), and compared with the
measurement now; the predictor is valid when the RMS of these errors over
the last ``valid_window_s`` is within ``err_max`` (model units: deg for the
heading). The horizon is fixed rather than the model's delay, so that a
model delay that is too short still shows. ``track`` keeps the predictor running on the applied output while
another law is active, so validity is known before the switch.

Gains: fixed ``gains`` if given (e.g. the paper's Kp 10, Kd 20 for the
comparison of Figs. 19-20), otherwise eqs. 41, 42, 50 on the model with the
design (wn, zeta): with the delay removed the design can be faster than the
plain self-tuning law's.
"""

from __future__ import annotations

import math
from collections import deque

from autopilot.adaptive.models import LoopModel, zoh_step
from autopilot.control.base import LoopState
from autopilot.control.selftuning import PidGains, SeparatedPid, design_gains, loop_error
from autopilot.params import ParamDef

PARAMS = [
    ParamDef("PP_WN", 0.5, 0.01, 5.0, "rad/s", "Predictive PID design natural frequency (eqs. 41-42 on the delay-free model)"),
    ParamDef("PP_ZETA", 0.9, 0.1, 3.0, "", "Predictive PID design damping ratio"),
    ParamDef("PP_ETA", 2.0, 0.0, 1000.0, "deg or m", "Integral separation band of the predictive PID (eq. 49)"),
    ParamDef("PP_EPS", 0.0, 0.0, 2.0, "", "Robust term scale of the predictive PID (eq. 53)"),
    ParamDef("PP_HERR_MAX", 2.0, 0.0, 180.0, "deg", "Heading predictor valid while its RMS error is within this"),
    ParamDef("PP_DERR_MAX", 0.1, 0.0, 100.0, "m", "Depth predictor valid while its RMS error is within this"),
    ParamDef("PP_VALID_S", 10.0, 0.5, 600.0, "s", "Window of the prediction-error RMS"),
    ParamDef("PP_CHECK_S", 3.0, 0.1, 30.0, "s", "Horizon of the model check behind the predictor's validity"),
]

_MERGE_S = 0.1          # s, the input record's block length (see _advance)
_HISTORY_MAX_S = 30.0   # longest delay the predictor can bridge


class PredictivePid:
    """Controller: PID on the state predicted one delay ahead by the identified model."""

    def __init__(self, model: LoopModel, *, gains: PidGains | None = None, wn: float = 0.5, zeta: float = 0.9,
                 eta: float = 2.0, epsilon: float = 0.0, i_limit: float = 300.0, output_limit: float = 1000.0,
                 bump_tc_s: float = 2.0, scale: float = 1.0, angular: bool = False, err_max: float = 2.0,
                 valid_window_s: float = 10.0, check_s: float = 3.0, name: str = "predictive"):
        if not (0.0 <= model.delay_s <= _HISTORY_MAX_S):
            raise ValueError(f"delay {model.delay_s} s outside 0..{_HISTORY_MAX_S} s")
        if err_max < 0 or valid_window_s <= 0 or check_s <= 0:
            raise ValueError("err_max must be >= 0, valid_window_s and check_s > 0")
        self.check_s = check_s
        self.name = name
        self.scale = scale
        self.angular = angular
        self.wn, self.zeta = wn, zeta
        self.fixed_gains = gains
        self.model = model
        self.err_max = err_max
        self.valid_window_s = valid_window_s
        self.core = SeparatedPid(gains or design_gains(model.K, model.tau_s, wn, zeta), eta=eta, epsilon=epsilon,
                                 i_limit=i_limit, output_limit=output_limit, bump_tc_s=bump_tc_s)
        self._period = 2.0 * math.pi * scale if angular else None
        self.n_nonfinite = 0
        self._clear_history()

    @classmethod
    def from_params(cls, params, model: LoopModel, *, loop: str = "heading", scale: float = 1.0,
                    angular: bool = False, gains: PidGains | None = None, i_limit: float = 300.0,
                    output_limit: float = 1000.0, name: str = "predictive") -> "PredictivePid":
        """Build from the PP_* parameters; ``loop`` picks PP_HERR_MAX or PP_DERR_MAX."""
        err = params["PP_HERR_MAX"] if loop == "heading" else params["PP_DERR_MAX"]
        return cls(model, gains=gains, wn=params["PP_WN"], zeta=params["PP_ZETA"], eta=params["PP_ETA"],
                   epsilon=params["PP_EPS"], i_limit=i_limit, output_limit=output_limit, scale=scale,
                   angular=angular, err_max=err, valid_window_s=params["PP_VALID_S"],
                   check_s=params["PP_CHECK_S"], name=name)

    def _clear_history(self) -> None:
        self._inputs: deque[tuple[float, float, float]] = deque()  # (start time_s, duration_s, u), oldest first
        self._pending: tuple[float, float] | None = None            # (time_s, u) sent, duration not yet known
        self._snapshots: deque[tuple[float, float, float]] = deque()  # (time_s, y, rate) awaiting their check
        self._errors: deque[tuple[float, float]] = deque()           # (time_s, error^2)
        self._first_check: float | None = None
        self.last_prediction = (math.nan, math.nan)

    # -- model --------------------------------------------------------------------------------

    def set_model(self, K: float, tau_s: float, delay_s: float) -> None:
        """Take a newly identified model (and retune, unless the gains are fixed); bumpless."""
        if not (K > 0 and tau_s > 0 and 0.0 <= delay_s <= _HISTORY_MAX_S):
            raise ValueError(f"bad model K={K} tau={tau_s} delay={delay_s}")
        self.model = LoopModel(K, tau_s, delay_s)
        if self.fixed_gains is None:
            self.core.set_gains(design_gains(K, tau_s, self.wn, self.zeta))

    def set_design(self, wn: float, zeta: float) -> None:
        """A new design (wn, zeta) on the current model (bumpless); fixed gains stay fixed."""
        self.wn, self.zeta = wn, zeta
        if self.fixed_gains is None:
            self.core.set_gains(design_gains(self.model.K, self.model.tau_s, wn, zeta))

    def _propagate(self, y: float, rate: float, t_from: float, t_to: float) -> tuple[float, float]:
        """Model state at plant time t_to from (y, rate) at t_from; the plant sees u(s - delay).

        Inputs not in the record (before it started) are taken as 0.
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
        return self._propagate(y, rate, time_s, time_s + self.model.delay_s)

    @property
    def predictor_valid(self) -> bool:
        if not self._errors or self._first_check is None:
            return False
        if self._errors[-1][0] - self._first_check < self.valid_window_s:
            return False                            # not yet a full window of checked predictions
        return self.prediction_rms() <= self.err_max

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
                self._inputs[-1] = (last[0], total, (last[2] * last[1] + u0 * dur) / total)
            else:
                self._inputs.append((t0, dur, u0))
        self._pending = None
        keep = self.model.delay_s + self.check_s + 2.0 * max(dt_s, 0.0) + 1.0
        while self._inputs and self._inputs[0][0] + self._inputs[0][1] < t - min(keep, _HISTORY_MAX_S):
            self._inputs.popleft()
        y = self.scale * state.value
        r = self.scale * state.rate
        # the check: from the state measured check_s ago, with the inputs since, to the measurement now
        # (a fixed horizon, so a wrong delay shows even when the model's delay is short)
        tol = 0.5 * dt_s if dt_s > 0 else 1e-9
        while self._snapshots and self._snapshots[0][0] <= t - self.check_s + tol:
            ts, ys, rs = self._snapshots.popleft()
            y_chk, _ = self._propagate(ys, rs, ts, t)
            err = y - y_chk
            if self._period is not None:
                err = (err + self._period / 2.0) % self._period - self._period / 2.0
            if self._first_check is None:
                self._first_check = t
            self._errors.append((t, err * err))
        while self._errors and self._errors[0][0] < t - self.valid_window_s:
            self._errors.popleft()
        self._snapshots.append((t, y, r))
        y_p, r_p = self.predict(y, r, t)
        self.last_prediction = (y_p, r_p)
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
        e_meas, _ = loop_error(reference, state, self.scale, self.angular)
        u = self.core.step(e, r, dt_s, limited, i_error=e_meas)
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
        g = self.core._pending_gains or self.core.gains
        return {"kp": g.kp, "kd": g.kd, "ki": g.ki, "K": self.model.K, "tau": self.model.tau_s,
                "delay": self.model.delay_s, "y_pred": self.last_prediction[0], "r_pred": self.last_prediction[1],
                "pred_rms": self.prediction_rms(), "pred_ok": 1.0 if self.predictor_valid else 0.0,
                "out": self.core.last_output, **self.core.terms}
