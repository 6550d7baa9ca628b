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
    ParamDef("SPD_KP", 150.0, 0.0, 5000.0, "N/(m/s)", "surge speed loop proportional gain"),
    ParamDef("SPD_KI", 40.0, 0.0, 2000.0, "N/m", "surge speed loop integral gain"),
    ParamDef("SPD_IMAX", 150.0, 0.0, 1000.0, "N", "surge speed loop integrator limit (carries the drag)"),
    ParamDef("POS_KP", 20.0, 0.0, 1000.0, "N/m", "station-keeping proportional gain (surge and sway)"),
    ParamDef("POS_KI", 0.5, 0.0, 100.0, "N/(m s)", "station-keeping integral gain (holds against a current)"),
    ParamDef("POS_KD", 150.0, 0.0, 5000.0, "N/(m/s)", "station-keeping damping on the measured velocity"),
    ParamDef("POS_IMAX", 60.0, 0.0, 500.0, "N", "station-keeping integrator limit"),
]


class ControlLayer:
    def __init__(self, params, allocator: Allocator):
        self.params = params
        self.allocator = allocator
        self.depth = FixedPid("depth_pid", self._depth_gains())
        self.heading = FixedPid("heading_pid", self._heading_gains(), angle=True)
        self.speed = FixedPid("speed_pid", self._speed_gains())
        self.north = FixedPid("north_pid", self._position_gains())
        self.east = FixedPid("east_pid", self._position_gains())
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

    def _speed_gains(self) -> PidGains:
        p = self.params
        return PidGains(p["SPD_KP"], p["SPD_KI"], 0.0, p["SPD_IMAX"])

    def _position_gains(self) -> PidGains:
        p = self.params
        return PidGains(p["POS_KP"], p["POS_KI"], p["POS_KD"], p["POS_IMAX"])

    def _on_param(self, name: str, value: float) -> None:
        if name.startswith("DEP_"):
            self.depth.gains = self._depth_gains()
        elif name.startswith("HDG_"):
            self.heading.gains = self._heading_gains()
        elif name.startswith("SPD_"):
            self.speed.gains = self._speed_gains()
        elif name.startswith("POS_"):
            self.north.gains = self.east.gains = self._position_gains()

    def reset(self) -> None:
        for law in (self.depth, self.heading, self.speed, self.north, self.east):
            law.reset()
        self.limited = False

    def update(self, setpoints, nav, dt_s: float) -> list[float]:
        """Thruster commands in [-1, 1] for this cycle."""
        heave = setpoints.heave_n
        if setpoints.depth_m is not None:
            heave = self.depth.update(setpoints.depth_m, LoopState(nav.depth_m, nav.depth_rate_m_s, nav.time_s),
                                      dt_s, self.limited)
        yaw_moment = 0.0
        if setpoints.heading_rad is not None:
            # Velocity feedback on (rate - feed-forward rate): a commanded turn is not damped away.
            yaw_moment = self.heading.update(
                setpoints.heading_rad,
                LoopState(nav.yaw_rad, nav.body_rate_rad_s[2] - setpoints.yaw_rate_ff_rad_s, nav.time_s),
                dt_s, self.limited)
        surge, sway = setpoints.surge_n, setpoints.sway_n
        if setpoints.hold_ne_m is not None:
            surge, sway = self._station_keep(setpoints.hold_ne_m, nav, dt_s)
        elif setpoints.surge_speed_m_s is not None:
            u = nav.velocity_body_m_s[0]
            surge += self.speed.update(setpoints.surge_speed_m_s, LoopState(u, 0.0, nav.time_s), dt_s, self.limited)
        # Heave and yaw are demanded in the earth-level sense; at small roll and
        # pitch (passively stable frame) body axes are close enough.
        wrench = (surge, sway, heave, 0.0, 0.0, yaw_moment)
        if not all(map(math.isfinite, wrench)):
            wrench = (0.0,) * 6
        self.wrench = wrench
        self.commands, self.limited = self.allocator.allocate(wrench)
        return self.commands

    def _station_keep(self, target_ne_m, nav, dt_s: float) -> tuple[float, float]:
        """North/east PID on position with velocity damping, rotated into body surge/sway."""
        n, e, _ = nav.position_ned_m
        vn, ve, _ = nav.velocity_ned_m_s
        f_n = self.north.update(target_ne_m[0], LoopState(n, vn, nav.time_s), dt_s, self.limited)
        f_e = self.east.update(target_ne_m[1], LoopState(e, ve, nav.time_s), dt_s, self.limited)
        c, s = math.cos(nav.yaw_rad), math.sin(nav.yaw_rad)
        return c * f_n + s * f_e, -s * f_n + c * f_e

    def report(self) -> dict[str, float]:
        out = {f"dep_{k}": v for k, v in self.depth.report().items()}
        out.update({f"hdg_{k}": v for k, v in self.heading.report().items()})
        out["limited"] = float(self.limited)
        return out

