"""Coordination's failsafe decision (seed 001 Fig. 6: fault -> emergency response), as a typed result.

The fault monitor (faults.py) says which faults began or cleared this cycle; ``decide`` turns that
into what to announce, which response each onset starts, and whether the control layer flies its
fixed PID. It changes nothing: the mode manager applies the responses (``ModeManager.failsafe``)
and the control layer the fallback (``ControlLayer.apply_failsafe``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from .faults import Action, FaultEvent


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


def decide(events: Sequence[FaultEvent], active_actions: Iterable[Action]) -> FailsafeDecision:
    """This cycle's decision from the monitor's events and the actions of the faults still active."""
    reports = tuple(FaultReport(e.text, e.onset and e.action >= Action.FIXED_PID, e.action if e.onset else None)
                    for e in events)
    return FailsafeDecision(reports, any(a == Action.FIXED_PID for a in active_actions))
