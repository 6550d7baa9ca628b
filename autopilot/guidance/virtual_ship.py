"""Seed 003 section 3: L1 guidance embedded in a dynamic virtual ship (DVS).

The virtual ship has its own pose and kinematics (seed 003 eq. 6):

    x_d' = u_vs cos psi_d,  y_d' = u_vs sin psi_d,  psi_d' = r_d,

and is steered onto the ``ShipPath`` by L1 (seed 003 eqs. 8-10):

    a_cmd = 2 u_vs^2 / l1 sin(eta),   r_d = a_cmd / u_vs,
    l1 = max(k u_vs, sqrt(d^2 + e^2)),

with d the virtual ship's distance to the path, e the floor (seed 003's
constant "to avoid l1 being too small") and eta the angle from psi_d to the
line towards the L1 point: the point of the path ahead at straight-line
distance l1 from the virtual ship. Taking the L1 point on the arc itself is
the centripetal matching of seed 003: a ship on an arc of radius R sees
sin(eta) = l1 / (2R), so a_cmd = u^2 / R, the arc's centripetal acceleration,
with no special case at the turns.

Speed: the virtual ship runs at u_d (seed 003's u_d = 6 m/s), and faster
when the real ship's along-path position comes within ``lead_min_m`` of it
(0 by default: when the real ship would pass it), so it always stays ahead
of the real ship, which chases it; it stops at the path's end. The real ship tracks (x_d, y_d, psi_d) with the
controller of autopilot/control/neural_damping.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..mathutil import wrap_pi
from .laws import Vec2
from .ship_path import ShipPath


@dataclass(frozen=True)
class VirtualShipState:
    x_m: float
    y_m: float
    heading_rad: float
    speed_m_s: float         # u_vs
    yaw_rate_rad_s: float    # r_d
    accel_cmd_m_s2: float    # a_cmd
    l1_m: float
    s_m: float               # the virtual ship's along-path position
    done: bool               # reached the path's end


class VirtualShip:
    def __init__(self, path: ShipPath, speed_m_s: float, k_s: float = 20.0, l1_floor_m: float = 20.0,
                 lead_min_m: float = 0.0, lead_gain_1_s: float = 0.2, start: tuple[float, float, float] | None = None):
        if not (math.isfinite(speed_m_s) and speed_m_s > 0.0):
            raise ValueError(f"virtual ship speed {speed_m_s} m/s: must be positive")
        self.path = path
        self.u_d = float(speed_m_s)
        self.k_s = k_s
        self.l1_floor_m = l1_floor_m
        self.lead_min_m = lead_min_m
        self.lead_gain_1_s = lead_gain_1_s
        p0 = path.point(0.0)
        x, y, psi = start if start is not None else (p0.x_m, p0.y_m, p0.heading_rad)
        self.x_m, self.y_m, self.psi_rad = float(x), float(y), wrap_pi(psi)
        self.s_m = path.project((self.x_m, self.y_m), 0.0)
        self.s_ship_m = 0.0
        self.state = self._state(0.0, 0.0, 0.0, self._l1(0.0, self.u_d))

    def _l1(self, d_m: float, u: float) -> float:
        return max(self.k_s * u, math.hypot(d_m, self.l1_floor_m))        # seed 003 eqs. 9-10

    def l1_point(self, l1_m: float) -> Vec2:
        """The path point ahead of the virtual ship's foot point at straight-line distance l1 from it
        (the path's end once that is nearer than l1)."""
        q = self.path.point(self.path.reach((self.x_m, self.y_m), l1_m, self.s_m))
        return q.x_m, q.y_m

    def accel_cmd(self, u: float) -> tuple[float, float]:
        """(a_cmd, l1) of seed 003 eq. 8 for the virtual ship where it is, at speed u."""
        d = self.path.cross_track_m((self.x_m, self.y_m), self.s_m)
        l1 = self._l1(d, u)
        tx, ty = self.l1_point(l1)
        eta = wrap_pi(math.atan2(ty - self.y_m, tx - self.x_m) - self.psi_rad)
        # Beyond 90 degrees sin(eta) would weaken the turn: turn as hard as at 90 degrees.
        sin_eta = math.copysign(1.0, eta) if abs(eta) > math.pi / 2 else math.sin(eta)
        return 2.0 * u * u / l1 * sin_eta, l1

    def _state(self, u: float, r_d: float, a: float, l1: float) -> VirtualShipState:
        done = u == 0.0 and self.s_m >= self.path.length_m - 1e-6
        return VirtualShipState(self.x_m, self.y_m, self.psi_rad, u, r_d, a, l1, self.s_m, done)

    def update(self, ship_ne_m: Vec2, dt_s: float) -> VirtualShipState:
        """Advance the virtual ship by ``dt_s`` (Euler, as seed 003 section 5) given the real ship's position."""
        self.s_ship_m = self.path.project(ship_ne_m, self.s_ship_m)
        remaining = self.path.length_m - self.s_m
        u = self.u_d + self.lead_gain_1_s * max(0.0, self.s_ship_m + self.lead_min_m - self.s_m)
        if remaining <= 1e-6:
            u = 0.0
        if u == 0.0:
            self.state = self._state(0.0, 0.0, 0.0, self.state.l1_m)
            return self.state
        a, l1 = self.accel_cmd(u)
        r_d = a / u                                                     # seed 003: r_d = a_cmd / u_d
        self.x_m += u * math.cos(self.psi_rad) * dt_s                   # seed 003 eq. 6
        self.y_m += u * math.sin(self.psi_rad) * dt_s
        self.psi_rad = wrap_pi(self.psi_rad + r_d * dt_s)
        self.s_m = self.path.project((self.x_m, self.y_m), self.s_m, window_m=max(4.0 * u * dt_s, 20.0))
        if self.path.length_m - self.s_m < u * dt_s:     # within one step of the end: stop there
            self.s_m = self.path.length_m
        self.state = self._state(u, r_d, a, l1)
        return self.state
