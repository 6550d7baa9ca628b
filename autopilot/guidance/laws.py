"""Path-following guidance laws for a straight segment A -> B in local NED.

Both laws turn a position, a heading and a desired speed into a heading
set-point and a yaw-rate feed-forward, selectable by WPNAV_LAW:

- ``L1Guidance`` (seed 003 section 3): L1 guidance on a virtual vehicle.
  The virtual vehicle has its own heading psi_d (x_d' = u_d cos psi_d,
  y_d' = u_d sin psi_d, psi_d' = r_d) and sits where the real vehicle is;
  the L1 law steers it with the lateral acceleration
  a_cmd = 2 u_d^2 / l1 * sin(eta), r_d = a_cmd / u_d, where eta is the angle
  from the virtual heading to the line from the vehicle to the L1 point on
  the path, l1 = k u_d (L1_K, seconds), grown to sqrt(d^2 + e^2) when the
  vehicle is d metres off the path (e = L1_MIN: the floor "e" of seed 003
  that keeps l1 from being too small, read here as the least along-path
  lookahead, so the L1 point always exists). The real vehicle is given
  psi_d, which is smooth (integrated from a bounded rate) and so never steps
  at a waypoint, and r_d as feed-forward.
- ``LosGuidance`` (lookahead-based LOS, Fossen 2011 section 10.3.2, as used for
  seed 000's start-to-goal line): chi_d = pi_p - atan(e_y / Delta), with
  pi_p the path angle, e_y the cross-track error (positive right of the
  path) and Delta the lookahead distance LOS_LOOKAHEAD. Feed-forward
  chi_d' = -Delta / (Delta^2 + e_y^2) * e_y', with e_y' = U sin(psi - pi_p).

Angles are NED yaw (0 north, positive clockwise), radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.mathutil import wrap_pi
from autopilot.params import ParamDef

PARAMS = [
    ParamDef("L1_K", 8.0, 1.0, 60.0, "s", "L1 distance per unit speed: l1 = L1_K * u_d (seed 003)"),
    ParamDef("L1_MIN", 4.0, 0.5, 100.0, "m", "Least along-path lookahead of the L1 point (seed 003's e)"),
    ParamDef("LOS_LOOKAHEAD", 8.0, 0.5, 200.0, "m", "LOS lookahead distance Delta (Fossen 2011)"),
]

Vec2 = tuple[float, float]


@dataclass(frozen=True)
class Track:
    """Where the vehicle is relative to the segment A -> B."""

    path_angle_rad: float      # pi_p, bearing of A -> B
    along_m: float             # distance along the path from A (may be < 0 or > length)
    cross_m: float             # cross-track error e_y, positive right of the path
    length_m: float            # |AB|
    origin: Vec2 = (0.0, 0.0)  # the point along_m is measured from (A, or p for a degenerate A == B)


def track(a: Vec2, b: Vec2, p: Vec2) -> Track:
    """Along- and cross-track coordinates of ``p`` for the path ``a -> b`` (NED north, east).

    A degenerate segment (a == b) is replaced by the line from ``p`` to ``b``.
    """
    dn, de = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dn, de)
    if length < 1e-6:
        a = p
        dn, de = b[0] - p[0], b[1] - p[1]
        length = math.hypot(dn, de)
        if length < 1e-6:
            return Track(0.0, 0.0, 0.0, 0.0, p)
    pi_p = math.atan2(de, dn)
    rn, re = p[0] - a[0], p[1] - a[1]
    c, s = math.cos(pi_p), math.sin(pi_p)
    return Track(pi_p, rn * c + re * s, -rn * s + re * c, length, a)


@dataclass(frozen=True)
class GuidanceOutput:
    heading_rad: float
    yaw_rate_rad_s: float      # feed-forward
    cross_track_m: float
    along_track_m: float
    length_m: float


class L1Guidance:
    """L1 guidance on a virtual vehicle (seed 003 section 3). See the module docstring."""

    name = "L1"

    def __init__(self, k_s: float = 8.0, l1_min_m: float = 4.0, max_rate_rad_s: float = math.radians(20.0),
                 min_speed_m_s: float = 0.1):
        self.k_s = k_s
        self.l1_min_m = l1_min_m
        self.max_rate_rad_s = max_rate_rad_s
        self.min_speed_m_s = min_speed_m_s
        self.psi_d: float | None = None
        self.l1_m = 0.0
        self.eta_rad = 0.0

    def reset(self, heading_rad: float) -> None:
        """Start the virtual vehicle on ``heading_rad`` (bumpless)."""
        self.psi_d = wrap_pi(heading_rad)

    def update(self, a: Vec2, b: Vec2, p: Vec2, heading_rad: float, speed_m_s: float,
               dt_s: float) -> GuidanceOutput:
        if self.psi_d is None:
            self.reset(heading_rad)
        t = track(a, b, p)
        if t.length_m == 0.0:
            return GuidanceOutput(self.psi_d, 0.0, 0.0, 0.0, 0.0)
        u_d = max(speed_m_s, self.min_speed_m_s)
        d = t.cross_m
        # seed 003: l1 = k u_d, and l1 = sqrt(d^2 + e^2) so it never falls below the distance to the path.
        self.l1_m = max(self.k_s * u_d, math.hypot(d, self.l1_min_m))
        ahead = math.sqrt(max(self.l1_m ** 2 - d * d, 0.0))
        c, s = math.cos(t.path_angle_rad), math.sin(t.path_angle_rad)
        # The L1 point: on the path, l1 from the vehicle, ahead of the foot of the perpendicular.
        reach = t.along_m + ahead
        target = (t.origin[0] + reach * c, t.origin[1] + reach * s)
        bearing = math.atan2(target[1] - p[1], target[0] - p[0])
        self.eta_rad = wrap_pi(bearing - self.psi_d)
        # Beyond 90 degrees sin(eta) would weaken the turn; turn at full rate instead.
        sin_eta = math.copysign(1.0, self.eta_rad) if abs(self.eta_rad) > math.pi / 2 else math.sin(self.eta_rad)
        a_cmd = 2.0 * u_d * u_d / self.l1_m * sin_eta        # seed 003 section 3: a_cmd = 2 u_d^2 / l1 sin(eta)
        r_d = a_cmd / u_d                                   # r_d = a_cmd / u_d
        r_d = max(-self.max_rate_rad_s, min(self.max_rate_rad_s, r_d))
        self.psi_d = wrap_pi(self.psi_d + r_d * max(dt_s, 0.0))   # virtual vehicle: psi_d' = r_d
        return GuidanceOutput(self.psi_d, r_d, d, t.along_m, t.length_m)


class LosGuidance:
    """Lookahead-based LOS steering (Fossen 2011 section 10.3.2). See the module docstring."""

    name = "LOS"

    def __init__(self, lookahead_m: float = 8.0, max_rate_rad_s: float = math.radians(20.0)):
        self.lookahead_m = lookahead_m
        self.max_rate_rad_s = max_rate_rad_s

    def reset(self, heading_rad: float) -> None:
        """LOS has no state."""

    def update(self, a: Vec2, b: Vec2, p: Vec2, heading_rad: float, speed_m_s: float,
               dt_s: float) -> GuidanceOutput:
        t = track(a, b, p)
        if t.length_m == 0.0:
            return GuidanceOutput(wrap_pi(heading_rad), 0.0, 0.0, 0.0, 0.0)
        delta = self.lookahead_m
        e = t.cross_m
        chi_d = wrap_pi(t.path_angle_rad - math.atan(e / delta))      # chi_d = pi_p - atan(e / Delta)
        e_dot = speed_m_s * math.sin(heading_rad - t.path_angle_rad)
        rate = -delta / (delta * delta + e * e) * e_dot
        rate = max(-self.max_rate_rad_s, min(self.max_rate_rad_s, rate))
        return GuidanceOutput(chi_d, rate, e, t.along_m, t.length_m)


def depth_profile(start_depth_m: float, end_depth_m: float, along_m: float, length_m: float,
                  linear: bool = True) -> float:
    """Depth set-point between two waypoints: linear in along-track distance, or a step to the end."""
    if not linear or length_m <= 0.0:
        return end_depth_m
    f = min(max(along_m / length_m, 0.0), 1.0)
    return start_depth_m + f * (end_depth_m - start_depth_m)
