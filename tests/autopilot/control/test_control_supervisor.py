"""Supervisory switch (seed 001 Fig. 8): law per validity combination, bumpless transfer, events."""

from __future__ import annotations

import numpy as np
import pytest
from loop_plants import HEADING, simulate_loop

from autopilot.adaptive.models import LoopModel
from autopilot.adaptive.online import IdentConfig, OnlineIdentifier
from autopilot.control.base import LoopState
from autopilot.control.pid import PidGains
from autopilot.control.predictive import PredictiveConfig, PredictivePid
from autopilot.control.selftuning import SelfTuningPid
from autopilot.control.supervisor import FIXED, PREDICTIVE, SELFTUNING, SupervisorySwitch

MODEL = LoopModel(0.0286, 3.35, 3.0)


class P:
    """A tiny local proportional law (the lead's fixed PID stands here in the tests)."""

    def __init__(self, kp=15.0, name="p"):
        self.kp, self.name = kp, name
        self.resets = []
        self.tracked = 0

    def reset(self, output=0.0):
        self.resets.append(output)

    def update(self, reference, state, dt_s, limited=False):
        return self.kp * (reference - state.value)

    def report(self):
        return {"kp": self.kp}


class Tracking(P):
    def track(self, output, reference, state, dt_s):
        self.tracked += 1


def make(dwell=0.0, **kw):
    f, s, p = P(15.0, "f"), P(20.0, "s"), Tracking(25.0, "p")
    return SupervisorySwitch(f, s, p, dwell_s=dwell, **kw), f, s, p


@pytest.mark.parametrize("ident,pred,law", [(False, False, FIXED), (False, True, FIXED),
                                            (True, False, SELFTUNING), (True, True, PREDICTIVE)])
def test_law_for_each_validity_combination(ident, pred, law):
    sup, *_ = make()
    sup.select(ident, pred, 0.0)
    assert sup.active == law
    # and from any starting law
    for start in (FIXED, SELFTUNING, PREDICTIVE):
        sup.force(start, 1.0)
        sup.select(ident, pred, 2.0)
        assert sup.active == law


def test_missing_laws_fall_back():
    sup = SupervisorySwitch(P(), None, None, dwell_s=0.0)
    sup.select(True, True, 0.0)
    assert sup.active == FIXED
    sup2 = SupervisorySwitch(P(), None, Tracking(), dwell_s=0.0)
    sup2.select(True, False, 0.0)
    assert sup2.active == FIXED
    sup2.select(True, True, 1.0)
    assert sup2.active == PREDICTIVE


def test_switch_resets_incoming_law_to_outgoing_output_and_emits_events():
    events = []
    sup, f, s, p = make(on_switch=events.append)
    u = sup.update(10.0, LoopState(4.0, 0.0, 0.0), 0.5)
    assert u == 15.0 * 6.0
    ev = sup.select(True, False, 0.5)
    assert ev is not None and ev.from_law == FIXED and ev.to_law == SELFTUNING and ev.output == u
    assert s.resets == [u] and events == [ev] and sup.switch_count == 1
    assert sup.select(True, False, 1.0) is None and sup.switch_count == 1      # no switch, no event
    sup.update(10.0, LoopState(4.0, 0.0, 0.5), 0.5)
    ev2 = sup.select(False, False, 1.5)
    assert ev2.to_law == FIXED and ev2.reason == "identification invalid" and sup.switch_count == 2
    assert len(ev2.text("HDG")) <= 50 and "selftuning->fixed" in ev2.text("HDG")
    assert sup.report()["active"] == 0.0 and sup.report()["switches"] == 2.0


def test_inactive_law_with_track_is_fed():
    sup, f, s, p = make()
    for k in range(5):
        sup.update(1.0, LoopState(0.0, 0.0, 0.5 * k), 0.5)
    assert p.tracked == 5
    sup.select(True, True, 3.0)
    sup.update(1.0, LoopState(0.0, 0.0, 3.0), 0.5)
    assert p.tracked == 5                                  # active now: updated, not tracked


def test_upgrade_waits_for_dwell_downgrade_is_immediate():
    sup, *_ = make(dwell=5.0)
    assert sup.select(True, False, 0.0) is None and sup.active == FIXED
    assert sup.select(True, False, 4.0) is None and sup.active == FIXED
    assert sup.select(True, False, 5.0) is not None and sup.active == SELFTUNING
    sup.select(True, True, 6.0)
    sup.select(False, True, 6.5)                           # validity flicker resets the wait
    sup.select(True, True, 7.0)
    assert sup.active == FIXED
    assert sup.select(False, False, 7.5) is None and sup.active == FIXED
    sup.force(PREDICTIVE, 8.0)
    assert sup.select(True, False, 8.5).to_law == SELFTUNING   # down at once


def test_bumpless_in_closed_loop_with_the_real_laws():
    # a fixed PID (Kp 15, as the paper's fallback; here a delay-free PredictivePid, which is a plain
    # PID that honours reset) drives the delayed heading plant; at 40 s the self-tuning law takes over,
    # at 80 s the predictive law, at 120 s the fixed law again: the demand must not jump at any switch
    fixed = PredictivePid(LoopModel(0.0286, 3.35, 0.0),
                          PredictiveConfig(gains=PidGains(kp=15.0), eta=0.0, name="fixed"))
    sup = SupervisorySwitch(fixed, SelfTuningPid(MODEL, epsilon=0.0), PredictivePid(MODEL), dwell_s=0.0)
    plan = {80: (True, False), 160: (True, True), 240: (False, False)}
    switch_k = []
    fresh = {}

    def control(k, t, ref, y, r):
        if k in plan:
            # what the incoming law would say without the transfer
            incoming = {80: SelfTuningPid(MODEL, epsilon=0.0),
                        160: PredictivePid(MODEL, PredictiveConfig(output_limit=1e4)),
                        240: PredictivePid(LoopModel(0.0286, 3.35, 0.0), PredictiveConfig(gains=PidGains(kp=15.0)))}[k]
            fresh[k] = incoming.update(ref, LoopState(y, r, t), 0.5)
            if sup.select(*plan[k], t) is not None:
                switch_k.append(k)
        return sup.update(ref, LoopState(y, r, t), 0.5)
    def ref(t):
        return 0.0 if t < 5 else (30.0 if t < 78 else (-10.0 if t < 118 else 20.0))
    rec = simulate_loop(control, ref, 160.0, **HEADING)
    assert switch_k == [80, 160, 240] and sup.switch_count == 3
    for k in switch_k:
        assert abs(rec.u[k] - rec.u[k - 1]) < 1e-9             # continuous across the switch
        assert abs(fresh[k] - rec.u[k - 1]) > 1.0              # and it would not have been otherwise
    # after the switch the output moves on smoothly: no step bigger than the loop's own
    du = np.abs(np.diff(rec.u))
    assert max(du[k] for k in switch_k) <= np.percentile(du, 99) + 1e-9


def test_apply_estimate_routes_the_model_and_selects():
    from loop_plants import heading_record
    rec = heading_record(400.0, seed=8)
    ident = OnlineIdentifier("rate", IdentConfig())
    st = SelfTuningPid(LoopModel(0.05, 2.0, 0.0))
    sup = SupervisorySwitch(P(), st, None, dwell_s=0.0)
    events = []
    for k in range(1, len(rec.t)):
        est = ident.update(rec.t[k], rec.y[k], rec.rate[k], rec.u[k - 1])
        ev = sup.apply_estimate(est)
        if ev:
            events.append(ev)
    assert est.valid and sup.active == SELFTUNING and events[0].to_law == SELFTUNING
    assert st.model.K == pytest.approx(est.K) and st.model.tau_s == pytest.approx(est.tau_s)
    assert abs(st.model.K - 0.0286) / 0.0286 < 0.05
