"""Coordination and management layer, part one: modes and arming (seed 001 Fig. 5).

One class per mode (ArduSub's custom-mode numbers, so MAVProxy and QGC show
the right names). A mode states what it needs from navigation, may refuse
to start, and each cycle turns the navigation state into set-points for the
control layer. The manager owns the current mode and the armed state and
records why every change happened.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

from ..params import ParamDef

# ArduSub custom modes (ArduSub/mode.h).
STABILIZE = 0
ALT_HOLD = 2
AUTO = 3
GUIDED = 4
SURFACE = 9
POSHOLD = 16
MANUAL = 19

PARAMS = [
    ParamDef("DH_DEPTH_M", 5.0, 0.0, 300.0, "m", "depth held in depth-hold (ALT_HOLD) mode"),
    ParamDef("DH_HEADING_DEG", 0.0, -1.0, 360.0, "deg",
             "heading held in depth-hold and stabilize; -1 holds the heading at mode entry"),
    ParamDef("SURF_DEPTH_M", 0.3, 0.0, 5.0, "m", "depth at which SURFACE mode counts the vehicle as surfaced"),
]


@dataclass(frozen=True)
class Setpoints:
    """What guidance asks of the control layer this cycle (None = loop not controlled)."""

    depth_m: float | None = None
    heading_rad: float | None = None
    surge_n: float = 0.0          # open-loop surge force demand until a speed loop exists
    sway_n: float = 0.0
    heave_n: float = 0.0          # open-loop heave demand, used when depth_m is None


class Mode(ABC):
    number = -1
    name = "?"
    needs_attitude = True
    needs_depth = False

    def __init__(self, params):
        self.params = params

    def enter(self, nav) -> bool:
        """Start the mode from this navigation state; False refuses it."""
        return True

    @abstractmethod
    def run(self, nav) -> Setpoints:
        """Set-points for this cycle."""


class ManualMode(Mode):
    number, name, needs_attitude = MANUAL, "MANUAL", False

    def run(self, nav) -> Setpoints:
        return Setpoints()


class _HeadingHoldMode(Mode):
    def enter(self, nav) -> bool:
        self._entry_heading_rad = nav.yaw_rad
        return True

    def heading_rad(self) -> float:
        h = self.params["DH_HEADING_DEG"]
        return self._entry_heading_rad if h < 0 else math.radians(h)


class StabilizeMode(_HeadingHoldMode):
    number, name = STABILIZE, "STABILIZE"

    def run(self, nav) -> Setpoints:
        return Setpoints(heading_rad=self.heading_rad())


class DepthHoldMode(_HeadingHoldMode):
    number, name, needs_depth = ALT_HOLD, "ALT_HOLD", True

    def run(self, nav) -> Setpoints:
        return Setpoints(depth_m=self.params["DH_DEPTH_M"], heading_rad=self.heading_rad())


class SurfaceMode(_HeadingHoldMode):
    """Rise to the surface under control, then let positive buoyancy hold it there."""

    number, name, needs_depth = SURFACE, "SURFACE", True

    def enter(self, nav) -> bool:
        self._entry_heading_rad = nav.yaw_rad
        return True

    def run(self, nav) -> Setpoints:
        if nav.depth_m <= self.params["SURF_DEPTH_M"]:
            return Setpoints(heading_rad=self._entry_heading_rad)
        return Setpoints(depth_m=0.0, heading_rad=self._entry_heading_rad)


MODE_CLASSES = (ManualMode, StabilizeMode, DepthHoldMode, SurfaceMode)


class ModeManager:
    def __init__(self, params, mode_classes=MODE_CLASSES, initial: int = MANUAL):
        self.modes = {cls.number: cls(params) for cls in mode_classes}
        self.mode = self.modes[initial]
        self.armed = False
        self.events: list[str] = []          # human-readable changes, drained by the shell (STATUSTEXT)

    def names(self) -> dict[int, str]:
        return {n: m.name for n, m in self.modes.items()}

    def set_mode(self, number: int, nav, nav_ok: bool) -> tuple[bool, str]:
        mode = self.modes.get(number)
        if mode is None:
            return False, f"mode {number} is not supported"
        if (mode.needs_attitude or mode.needs_depth) and not nav_ok:
            return False, f"{mode.name} needs a navigation solution"
        if not mode.enter(nav):
            return False, f"{mode.name} refused to start"
        if mode is not self.mode:
            self.events.append(f"Mode {mode.name}")
        self.mode = mode
        return True, ""

    def arm(self, nav_ok: bool) -> tuple[bool, str]:
        if self.armed:
            return True, ""
        if not nav_ok:
            return False, "PreArm: navigation not ready"
        self.armed = True
        self.events.append("Armed")
        return True, ""

    def disarm(self) -> None:
        if self.armed:
            self.armed = False
            self.events.append("Disarmed")

    def run(self, nav) -> Setpoints:
        return self.mode.run(nav)
