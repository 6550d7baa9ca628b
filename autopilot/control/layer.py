"""Control layer (seed 001 Fig. 5, bottom): one law per loop, then allocation.

Set-points and the navigation state go in; normalised thruster commands come
out. Depth and heading each run a law behind the Controller interface (the
fixed PID for now; the adaptive layer swaps in self-tuning and predictive
laws). Loop outputs are forces and moments in SI units; the allocator turns
the wrench into thruster commands and reports saturation back as the
``limited`` flag of the next update (anti-windup).
"""

from __future__ import annotations

import math

from ..params import ParamDef
from .allocation import Allocator
from .base import LoopState
from .pid import FixedPid, PidGains

PARAMS = [
    ParamDef("DEP_KP", 150.0, 0.0, 5000.0, "N/m", "depth loop proportional gain"),
    ParamDef("DEP_KI", 10.0, 0.0, 1000.0, "N/(m s)", "depth loop integral gain"),
    ParamDef("DEP_KD", 400.0, 0.0, 10000.0, "N/(m/s)", "depth loop damping on the measured depth rate"),
    ParamDef("DEP_IMAX", 60.0, 0.0, 500.0, "N", "depth loop integrator limit"),
    ParamDef("HDG_KP", 40.0, 0.0, 2000.0, "N m/rad", "heading loop proportional gain"),
    ParamDef("HDG_KI", 2.0, 0.0, 500.0, "N m/(rad s)", "heading loop integral gain"),
    ParamDef("HDG_KD", 90.0, 0.0, 5000.0, "N m/(rad/s)", "heading loop damping on the measured yaw rate"),
    ParamDef("HDG_IMAX", 10.0, 0.0, 200.0, "N m", "heading loop integrator limit"),
]


class ControlLayer:
    def __init__(self, params, allocator: Allocator):
        self.params = params
        self.allocator = allocator
        self.depth = FixedPid("depth_pid", self._depth_gains())
        self.heading = FixedPid("heading_pid", self._heading_gains(), angle=True)
        self.limited = False
        self.wrench = (0.0,) * 6
        self.commands = [0.0] * allocator.count
        params.on_change(self._on_param)

    def _depth_gains(self) -> PidGains:
        p = self.params
        return PidGains(p["DEP_KP"], p["DEP_KI"], p["DEP_KD"], p["DEP_IMAX"])

    def _heading_gains(self) -> PidGains:
        p = self.params
        return PidGains(p["HDG_KP"], p["HDG_KI"], p["HDG_KD"], p["HDG_IMAX"])

    def _on_param(self, name: str, value: float) -> None:
        if name.startswith("DEP_"):
            self.depth.gains = self._depth_gains()
        elif name.startswith("HDG_"):
            self.heading.gains = self._heading_gains()

    def reset(self) -> None:
        self.depth.reset()
        self.heading.reset()
        self.limited = False

    def update(self, setpoints, nav, dt_s: float) -> list[float]:
        """Thruster commands in [-1, 1] for this cycle."""
        heave = setpoints.heave_n
        if setpoints.depth_m is not None:
            heave = self.depth.update(setpoints.depth_m, LoopState(nav.depth_m, nav.depth_rate_m_s, nav.time_s),
                                      dt_s, self.limited)
        yaw_moment = 0.0
        if setpoints.heading_rad is not None:
            yaw_moment = self.heading.update(setpoints.heading_rad, LoopState(nav.yaw_rad, nav.body_rate_rad_s[2], nav.time_s),
                                             dt_s, self.limited)
        # Heave and yaw are demanded in the earth-level sense; at small roll and
        # pitch (passively stable frame) body axes are close enough.
        wrench = (setpoints.surge_n, setpoints.sway_n, heave, 0.0, 0.0, yaw_moment)
        if not all(map(math.isfinite, wrench)):
            wrench = (0.0,) * 6
        self.wrench = wrench
        self.commands, self.limited = self.allocator.allocate(wrench)
        return self.commands

    def report(self) -> dict[str, float]:
        out = {f"dep_{k}": v for k, v in self.depth.report().items()}
        out.update({f"hdg_{k}": v for k, v in self.heading.report().items()})
        out["limited"] = float(self.limited)
        return out

