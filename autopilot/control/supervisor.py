"""The supervisory controller of seed 001 Fig. 8: which law drives the loop.

- predictive PID when the predictor is valid (and so the identification);
- self-tuning PID when only the identification is valid;
- the fixed PID otherwise (it is always there: the fallback at start-up and
  whenever the identification fails, seed 001 section 7.2).

Every switch is bumpless: the incoming law is reset to the outgoing law's
last output, so the demand is continuous across the switch. Downgrades
happen at once (an invalid model must not drive the vehicle); upgrades wait
until the better law's condition has held for ``dwell_s`` (no chattering
when validity flickers at its threshold). Each switch returns a
``SwitchEvent`` from ``select`` and is passed to the ``on_switch`` callback,
so the shell can send a STATUSTEXT. While inactive, laws that have a
``track(output, reference, state, dt_s)`` method are fed the applied output
(the predictor must run all the time to judge its own validity).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from autopilot.control.base import Controller, LoopState
from autopilot.params import ParamDef

FIXED = "fixed"
SELFTUNING = "selftuning"
PREDICTIVE = "predictive"
LAW_INDEX = {FIXED: 0, SELFTUNING: 1, PREDICTIVE: 2}   # for telemetry (NAMED_VALUE_FLOAT)

PARAMS = [
    ParamDef("SV_DWELL_S", 5.0, 0.0, 600.0, "s", "Validity must hold this long before switching up to an adaptive law"),
]


@dataclass(frozen=True)
class SwitchEvent:
    time_s: float
    from_law: str
    to_law: str
    reason: str
    output: float          # the demand carried across the switch
    count: int             # switches so far, this one included

    def text(self, loop: str = "") -> str:
        """A STATUSTEXT line (at most 50 characters)."""
        head = f"{loop} " if loop else ""
        return f"{head}ctl {self.from_law}->{self.to_law}: {self.reason}"[:50]


class SupervisorySwitch:
    """Controller that runs one of a fixed, a self-tuning and a predictive law."""

    name = "supervisor"

    def __init__(self, fixed: Controller, selftuning: Controller | None = None, predictive: Controller | None = None,
                 *, dwell_s: float = 5.0, on_switch: Callable[[SwitchEvent], None] | None = None):
        if dwell_s < 0:
            raise ValueError(f"dwell_s must be >= 0, got {dwell_s}")
        self.laws: dict[str, Controller] = {FIXED: fixed}
        if selftuning is not None:
            self.laws[SELFTUNING] = selftuning
        if predictive is not None:
            self.laws[PREDICTIVE] = predictive
        self.dwell_s = dwell_s
        self.on_switch = on_switch
        self.active = FIXED
        self.switch_count = 0
        self.last_output = 0.0
        self.last_event: SwitchEvent | None = None
        self._want: str | None = None
        self._want_since = 0.0

    @property
    def law(self) -> Controller:
        return self.laws[self.active]

    def _target(self, ident_valid: bool, predictor_valid: bool) -> str:
        if ident_valid and predictor_valid and PREDICTIVE in self.laws:
            return PREDICTIVE
        if ident_valid and SELFTUNING in self.laws:
            return SELFTUNING
        return FIXED

    def select(self, ident_valid: bool, predictor_valid: bool, time_s: float) -> SwitchEvent | None:
        """Decide the law from the validity flags (seed 001 Fig. 8); returns the switch, if any."""
        target = self._target(bool(ident_valid), bool(predictor_valid))
        if target == self.active:
            self._want = None
            return None
        upgrade = LAW_INDEX[target] > LAW_INDEX[self.active]
        if upgrade and self.dwell_s > 0.0:
            if self._want != target:
                self._want, self._want_since = target, time_s
                return None
            if time_s - self._want_since < self.dwell_s:
                return None
        if target == PREDICTIVE:
            reason = "predictor valid"
        elif target == SELFTUNING:
            reason = "identification valid" if upgrade else "predictor invalid"
        else:
            reason = "identification invalid"
        return self._switch(target, reason, time_s)

    def force(self, law: str, time_s: float, reason: str = "forced") -> SwitchEvent | None:
        """Switch to ``law`` now (e.g. a user's choice or a fault), bumplessly."""
        if law not in self.laws:
            raise ValueError(f"no {law!r} law here; have {sorted(self.laws)}")
        if law == self.active:
            return None
        return self._switch(law, reason, time_s)

    def _switch(self, target: str, reason: str, time_s: float) -> SwitchEvent:
        self.laws[target].reset(self.last_output)       # bumpless: start from the outgoing demand
        self.switch_count += 1
        event = SwitchEvent(time_s, self.active, target, reason, self.last_output, self.switch_count)
        self.active = target
        self._want = None
        self.last_event = event
        if self.on_switch is not None:
            self.on_switch(event)
        return event

    def apply_estimate(self, estimate, time_s: float | None = None) -> SwitchEvent | None:
        """Route an IdentEstimate: retune the adaptive laws when valid, then select.

        The predictor's validity is the predictive law's own ``predictor_valid``.
        """
        t = estimate.time_s if time_s is None else time_s
        if estimate.valid:
            st = self.laws.get(SELFTUNING)
            if st is not None and hasattr(st, "set_model"):
                st.set_model(estimate.K, estimate.tau_s, estimate.delay_s)
            pp = self.laws.get(PREDICTIVE)
            if pp is not None and hasattr(pp, "set_model"):
                pp.set_model(estimate.K, estimate.tau_s, estimate.delay_s)
        pp = self.laws.get(PREDICTIVE)
        predictor_ok = bool(getattr(pp, "predictor_valid", False)) if pp is not None else False
        return self.select(estimate.valid, estimate.valid and predictor_ok, t)

    # -- Controller protocol -------------------------------------------------------------------

    def reset(self, output: float = 0.0) -> None:
        self.last_output = float(output) if math.isfinite(output) else 0.0
        self.law.reset(self.last_output)

    def update(self, reference: float, state: LoopState, dt_s: float, limited: bool = False) -> float:
        u = self.law.update(reference, state, dt_s, limited)
        if not math.isfinite(u):
            u = 0.0
        self._track(u, reference, state, dt_s, skip=self.active)
        return u

    def track(self, output: float, reference: float, state: LoopState, dt_s: float) -> None:
        """While something else drives the loop: every law that tracks is fed the applied ``output``
        (the predictor keeps judging itself), and a later ``reset`` starts from it (bumpless)."""
        self._track(output, reference, state, dt_s)

    def _track(self, output: float, reference: float, state: LoopState, dt_s: float, skip: str = "") -> None:
        for name, law in self.laws.items():
            if name != skip and hasattr(law, "track"):
                law.track(output, reference, state, dt_s)
        self.last_output = output

    def report(self) -> dict[str, float]:
        out = {"active": float(LAW_INDEX[self.active]), "switches": float(self.switch_count), "out": self.last_output}
        for k, v in self.law.report().items():
            out[f"{self.active[:2]}_{k}"] = v
        return out
