"""A surface vessel in AUTO: seed 003's path, virtual ship and law in place of the AUV's loops.

A frame whose actuators give no heave force (a surge force and a yaw moment,
seed 003's tau_u and tau_r) is a surface vessel: no depth loop, HEARTBEAT
type SURFACE_BOAT. In AUTO the NAV_WAYPOINTs of the mission become the path
of segments and arcs (SHIP_ARC_R_M), a virtual ship runs along it at
SHIP_SPEED under L1 (SHIP_L1_K, SHIP_L1_E), and SHIP_LAW picks the
neural-damping law (0) or the tuned PID (1); its tau_u, tau_r go through the
allocator to the actuators. Starting refuses a path whose arcs do not fit,
fewer than two waypoints, or a speed beyond the ship's (the speed at which
the full surge force meets the nominal drag): the shell answers DENIED with
a STATUSTEXT. Modes go to and from the ground station in ArduPilot Rover's
numbers (MANUAL 0, HOLD 4, AUTO 10, GUIDED 15), as a SURFACE_BOAT's are read;
MAVSDK's PX4-style requests (a sub-mode in param3) are taken for the same four
(autopilot/links/commands.py).

HOLD and GUIDED as ArduPilot Rover flies a boat (Rover/mode_hold.cpp,
mode_guided.cpp, mode_loiter.cpp): HOLD stops the motors and centres the
steering, so the ship coasts to a stop and drifts (tau_u = tau_r = 0). GUIDED
loiters where it was entered until a destination comes; a destination
(SET_POSITION_TARGET_GLOBAL_INT / _LOCAL_NED, MAV_CMD_DO_REPOSITION) becomes a
straight path from the ship to it that the virtual ship runs at SHIP_SPEED,
and once the virtual ship is there the ship loiters on it: the same law
chases the destination as a virtual ship at rest, so the ship closes to
SHIP_STANDOFF of it, stops, and comes back when pushed off. AUTO ends the same
way at the mission's last waypoint (Rover: "boats loiter").
"""

from __future__ import annotations

import math

from ..control.neural_damping import (
    NeuralDampingController,
    NeuralDampingGains,
    ShipState,
    ShipTarget,
)
from ..control.ship_pid import ShipPid
from ..guidance.ship_path import PathError, ShipPath
from ..guidance.virtual_ship import VirtualShip
from ..mission.items import NAV_WAYPOINT, is_home_item
from ..params import ParamDef
from ..vehicle import steady_speed_m_s as max_speed_m_s
from .modes import AUTO, GUIDED, MANUAL, POSHOLD

MIN_GUIDED_LEG_M = 1.0          # a destination nearer than this: loiter on it, no path to run

# A SURFACE_BOAT's custom modes are read from ArduPilot Rover's table (Rover/mode.h) by MAVProxy,
# QGC and MAVSDK: the modes a ship has, in Rover's numbers (HOLD is our POSHOLD).
ROVER_MODES = {MANUAL: 0, POSHOLD: 4, AUTO: 10, GUIDED: 15}
ROVER_TO_MODE = {v: k for k, v in ROVER_MODES.items()}

PARAMS = [
    ParamDef("SHIP_ARC_R_M", 1000.0, 1.0, 1e5, "m", "surface vessel: arc radius at each inner waypoint (seed 003)"),
    ParamDef("SHIP_SPEED", 6.0, 0.1, 30.0, "m/s", "surface vessel: the virtual ship's speed u_d along the path"),
    ParamDef("SHIP_LAW", 0, 0, 1, "", "surface vessel law: 0 neural-damping DSC (seed 003), 1 tuned PID", is_int=True),
    ParamDef("SHIP_L1_K", 20.0, 1.0, 600.0, "s", "surface vessel: L1 distance per unit speed, l1 = k u_d"),
    ParamDef("SHIP_L1_E", 20.0, 1.0, 5000.0, "m", "surface vessel: floor e of l1 = sqrt(d^2 + e^2)"),
    ParamDef("SHIP_STANDOFF", 20.0, 0.0, 500.0, "m",
             "surface vessel: least distance zeta_xy kept behind the virtual ship (0 = seed 003's ~1 m)"),
    ParamDef("SHIP_UMAX", 10.0, 0.1, 50.0, "m/s", "surface vessel: the largest surge speed the law may ask for"),
]


def is_surface_vessel(thrusters) -> bool:
    """No actuator makes a heave force or a roll or pitch moment: the vehicle floats (seed 003's ship:
    tau_u and tau_r). Seed 002's torpedo has no heave force either, but dives by its pitch moment."""
    return all(abs(t.direction[0]) < 1e-9 and abs(t.direction[1]) < 1e-9 if t.is_moment
               else abs(t.direction[2]) < 1e-9 for t in thrusters)


class ShipPilot:
    """The surface vessel's AUTO: ``start`` from the mission, ``update`` each cycle -> (tau_u, tau_r)."""

    def __init__(self, params, m_u_kg: float, m_r_kg_m2: float, tau_u_max_n: float, tau_r_max_nm: float,
                 drag_lin: float = 0.0, drag_quad: float = 0.0):
        self.params = params
        self.m_u, self.m_r = m_u_kg, m_r_kg_m2
        self.tau_u_max, self.tau_r_max = tau_u_max_n, tau_r_max_nm
        self.max_speed = max_speed_m_s(tau_u_max_n, drag_lin, drag_quad)
        self.virtual: VirtualShip | None = None
        self.law = None
        self.loiter_ne_m: tuple[float, float] | None = None   # GUIDED's point before a destination came
        self.mode: int | None = None                          # the mode this pilot was last set up for

    def start(self, waypoints_ne: list[tuple[float, float]], heading_rad: float) -> str | None:
        """Build the path and the law; a reason (str) when refused, None when started."""
        p = self.params
        speed = p["SHIP_SPEED"]
        if (why := self._too_fast()) is not None:
            return why
        try:
            path = ShipPath(waypoints_ne, p["SHIP_ARC_R_M"])
        except PathError as exc:
            return f"Ship path refused: {exc}"
        w0 = path.point(0.0)
        self.virtual = VirtualShip(path, speed, k_s=p["SHIP_L1_K"], l1_floor_m=p["SHIP_L1_E"],
                                   start=(w0.x_m, w0.y_m, heading_rad))
        self.loiter_ne_m = None
        self._make_law()
        self.mode = AUTO
        return None

    def _too_fast(self) -> str | None:
        speed = self.params["SHIP_SPEED"]
        if speed > self.max_speed:
            return f"Ship speed {speed:g} m/s beyond the ship's {self.max_speed:.1f} m/s"
        return None

    def _make_law(self) -> None:
        p = self.params
        u_max = min(self.max_speed, max(p["SHIP_UMAX"], p["SHIP_SPEED"]))
        kinematics = NeuralDampingGains(standoff_m=p["SHIP_STANDOFF"])
        if int(p["SHIP_LAW"]) == 1:
            self.law = ShipPid(self.m_u, self.m_r, self.tau_u_max, self.tau_r_max, kinematics=kinematics,
                               u_max_m_s=u_max)
        else:
            self.law = NeuralDampingController(self.m_u, self.m_r, self.tau_u_max, self.tau_r_max, kinematics,
                                               u_max_m_s=u_max)

    def enter(self, mode_number: int, nav) -> None:
        """Set up for a mode the ship has just entered (AUTO is set up by ``start``): HOLD stops the
        motors; GUIDED loiters where the ship is until a destination comes (Rover's boats)."""
        self.stop()
        self.mode = mode_number
        if mode_number == GUIDED and nav is not None:
            self.loiter_ne_m = (nav.position_ned_m[0], nav.position_ned_m[1])
            self._make_law()

    def go_to(self, target_ne_m: tuple[float, float], nav) -> str | None:
        """A GUIDED destination: a straight path from the ship to it, run by the virtual ship, then a
        loiter on it. A reason (str) when refused (a speed beyond the ship's), None when taken."""
        if (why := self._too_fast()) is not None:
            return why
        here = (nav.position_ned_m[0], nav.position_ned_m[1])
        self.stop()
        self.mode = GUIDED
        self._make_law()
        if math.dist(here, target_ne_m) < MIN_GUIDED_LEG_M:
            self.loiter_ne_m = tuple(target_ne_m)
            return None
        path = ShipPath([here, tuple(target_ne_m)], self.params["SHIP_ARC_R_M"])   # one leg: no arc to fit
        self.virtual = VirtualShip(path, self.params["SHIP_SPEED"], k_s=self.params["SHIP_L1_K"],
                                   l1_floor_m=self.params["SHIP_L1_E"], start=(here[0], here[1], nav.yaw_rad))
        return None

    @staticmethod
    def rover_number(mode_number: int) -> int:
        """The Rover custom-mode number the ground station is told for one of our modes."""
        return ROVER_MODES.get(mode_number, mode_number)

    @staticmethod
    def mode_from_rover(rover_number: int) -> int | None:
        """Our mode for a Rover custom-mode number asked for, None for one a ship does not have."""
        return ROVER_TO_MODE.get(rover_number)

    @staticmethod
    def has_mode(mode_number: int | None) -> bool:
        """One of our modes that a ship has (the four of ROVER_MODES)."""
        return mode_number in ROVER_MODES

    @staticmethod
    def mission_waypoints(items, to_ne) -> list[tuple[float, float]]:
        """The mission's NAV_WAYPOINTs (home left out) in local NE metres."""
        return [to_ne(it.x, it.y) for it in items if it.command == NAV_WAYPOINT and not is_home_item(it)]

    def stop(self) -> None:
        self.virtual = self.law = self.loiter_ne_m = None
        self.mode = None

    @property
    def active(self) -> bool:
        return self.virtual is not None or self.loiter_ne_m is not None

    def target(self) -> ShipTarget | None:
        """What the law chases: the virtual ship, or at the end of its path (and in GUIDED before a
        destination) a point at rest: the loiter."""
        if self.virtual is not None:
            vs = self.virtual.state
            return ShipTarget(vs.x_m, vs.y_m, vs.heading_rad, 0.0 if vs.done else vs.speed_m_s)
        if self.loiter_ne_m is not None:
            return ShipTarget(*self.loiter_ne_m, 0.0, 0.0)
        return None

    def update(self, mode_number: int, nav, dt_s: float) -> tuple[float, float] | None:
        """(tau_u N, tau_r N m) this cycle in the ship's own modes (HOLD, GUIDED, a started AUTO), None
        in the others (MANUAL's sticks go through the control layer). A mode entered without this pilot
        being told (a failsafe's HOLD) is set up here."""
        if mode_number != self.mode and mode_number in (POSHOLD, GUIDED):
            self.enter(mode_number, nav)
        if mode_number == POSHOLD:
            return 0.0, 0.0                            # Rover's HOLD: motors stopped, steering centred
        target = self.target() if mode_number == self.mode else None
        if target is None:
            return None
        n, e = nav.position_ned_m[0], nav.position_ned_m[1]
        u, v = nav.velocity_body_m_s[0], nav.velocity_body_m_s[1]
        cmd = self.law.update(ShipState(n, e, nav.yaw_rad, u, v, nav.body_rate_rad_s[2]), target, dt_s)
        if self.virtual is not None and not self.virtual.state.done:
            self.virtual.update((n, e), dt_s)
        return cmd.tau_u_n, cmd.tau_r_nm


def pilot_for(params, frame, model) -> ShipPilot | None:
    """The surface vessel's pilot (``frame`` is one, see is_surface_vessel) when its nominal model is known,
    else None."""
    if model is None:
        return None
    surge, _, yaw = model.axes
    # the limits from the frame itself: the surge force of the actuators along x, the moment ones about z
    tau_u = sum(min(t.max_forward_n, t.max_reverse_n) * abs(t.direction[0]) for t in frame if t.kind == "force")
    tau_r = sum(min(t.max_forward_n, t.max_reverse_n) * abs(t.direction[2]) for t in frame if t.is_moment)
    return ShipPilot(params, surge.inertia, yaw.inertia, tau_u, tau_r, -surge.linear, -surge.quadratic)
