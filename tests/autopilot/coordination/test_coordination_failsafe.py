"""The failsafe decision (autopilot/coordination/failsafe.py) and the control layer applying it."""

from __future__ import annotations

from autopilot_stubs import registry

from autopilot.control.allocation import Allocator, load_frame
from autopilot.control.layer import ControlLayer
from autopilot.coordination.failsafe import FailsafeDecision, FaultReport, decide
from autopilot.coordination.faults import Action, FaultEvent
from autopilot.files import PARAMS_DIR


def _event(onset, action, text="Failsafe: DVL lost"):
    return FaultEvent("dvl", onset, action, 1.0, 0.5, text)


def test_onsets_start_their_response_and_clears_only_announce():
    d = decide([_event(True, Action.SURFACE), _event(True, Action.WARN, "Failsafe: GCS lost"),
                _event(False, Action.HOLD, "Cleared: DVL lost")], [Action.SURFACE, Action.WARN])
    assert d == FailsafeDecision((FaultReport("Failsafe: DVL lost", True, Action.SURFACE),
                                  FaultReport("Failsafe: GCS lost", False, Action.WARN),
                                  FaultReport("Cleared: DVL lost", False, None)), fixed_pid=False)


def test_fixed_pid_while_a_fault_asking_for_it_is_active():
    assert decide([], [Action.WARN, Action.FIXED_PID]).fixed_pid
    assert decide([_event(True, Action.FIXED_PID)], [Action.FIXED_PID]).reports[0].critical
    assert not decide([_event(False, Action.FIXED_PID)], []).fixed_pid          # cleared: back to the switch


def test_control_layer_applies_the_fallback_to_both_loops():
    control = ControlLayer(registry(), Allocator(load_frame(PARAMS_DIR / "frames" / "arctic.yaml")))
    control.apply_failsafe(decide([], [Action.FIXED_PID]))
    assert control.heading.fallback and control.depth.fallback and control.heading.cap() == 0
    control.apply_failsafe(decide([], []))
    assert not control.heading.fallback and not control.depth.fallback
