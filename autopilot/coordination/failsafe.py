"""Coordination's failsafe decision (seed 001 Fig. 6: fault -> emergency response), as a typed result.

The fault monitor (faults.py) says which faults began or cleared this cycle; ``decide`` turns that
into what to announce, which response each onset starts, and whether the control layer flies its
fixed PID. It changes nothing: the mode manager applies the responses (``ModeManager.failsafe``)
and the control layer the fallback (``ControlLayer.apply_failsafe``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from .faults import ACTION_TEXT, Action, FaultEvent

# Faults whose hold response also becomes ICE_RETURN under the ice (a hold there waits for nobody).
RETURN_FAULTS = frozenset(("gcs", "ekf", "thruster"))


def under_ice_response(fault: str, action: Action, under_ice: bool) -> Action:
    """The response a fault's onset starts, under the ice policy (coordination/ice.py).

    Under the ice nothing may take the vehicle up into the canopy: SURFACE is a controlled ascent and
    cut thrust an uncontrolled one (the hull floats up on its buoyancy), so both become ICE_RETURN
    from any fault, the depth sensor's and the IMU's included: flown on what is left (navigation's
    depth dead-reckoned on the DVL, the upward sonar's range for the guard), a return is the one
    response that does not end against the ice.
    """
    if not under_ice:
        return action
    if action in (Action.SURFACE, Action.CUT_THRUST) or (fault in RETURN_FAULTS and action == Action.HOLD):
        return Action.ICE_RETURN
    return action


@dataclass(frozen=True)
class FaultReport:
    """One fault event to announce, and the response its onset starts (None: announce only)."""

    text: str
    critical: bool                 # an onset that changes how the vehicle is flown
    response: Action | None


@dataclass(frozen=True)
class FailsafeDecision:
    reports: tuple[FaultReport, ...]
    fixed_pid: bool                # some active fault asks the control layer for its fixed PID laws


def decide(events: Sequence[FaultEvent], active_actions: Iterable[Action], under_ice: bool = False) -> FailsafeDecision:
    """This cycle's decision from the monitor's events and the actions of the faults still active; under
    the ice, the responses the ice policy changes (coordination/ice.py) are said in the text."""
    reports = []
    for e in events:
        response = under_ice_response(e.fault, e.action, under_ice) if e.onset else None
        text = e.text if response == e.action or response is None else \
            e.text.replace(f"({ACTION_TEXT[int(e.action)]})", f"({ACTION_TEXT[int(response)]})")[:50]
        reports.append(FaultReport(text, e.onset and e.action >= Action.FIXED_PID, response))
    reports = tuple(reports)
    return FailsafeDecision(reports, any(a == Action.FIXED_PID for a in active_actions))
