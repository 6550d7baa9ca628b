"""The waypoint path of seed 003 section 3 (Fig. 2): straight segments joined by arcs.

At each inner waypoint W_i the legs W_{i-1} W_i and W_i W_{i+1} (bearings
phi_{i-1,i}, phi_{i,i+1}, seed 003 eq. 7) are joined by an arc of radius R
tangent to both, turning through Delta phi_i = phi_{i,i+1} - phi_{i-1,i}.
The arc starts R tan(|Delta phi_i| / 2) before W_i and ends as far after it;
a leg must hold the tangent lengths of the arcs at both its ends, else the
radius cannot fit and the path is refused (``PathError``).

Local NED (north x, east y), heading 0 north, positive clockwise, as the
paper's x, y, psi. ``point(s)`` gives position, tangent heading and signed
curvature (rad/m, positive turning clockwise) at arc length s;
``project(p, s_hint)`` the nearest point near a hint, so a path that crosses
itself (seed 003's W1-W10 does) is followed leg by leg.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

from ..mathutil import wrap_pi
from .laws import Vec2

# Seed 003's W1-W10 with R = 1000 m fit exactly; a mission's 1e-7 degree coordinates move each
# waypoint by up to ~1 cm, so arcs may overlap by this much (the path then steps by as much).
FIT_TOLERANCE_M = 0.05


class PathError(ValueError):
    """A path that cannot be built (too few waypoints, a repeated point, an arc that does not fit)."""


@dataclass(frozen=True)
class PathPoint:
    x_m: float
    y_m: float
    heading_rad: float
    curvature_1_m: float     # signed: heading rate = curvature * speed


@dataclass(frozen=True)
class _Line:
    start: Vec2
    heading_rad: float
    length_m: float

    def at(self, ds: float) -> PathPoint:
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return PathPoint(self.start[0] + ds * c, self.start[1] + ds * s, self.heading_rad, 0.0)

    def nearest(self, p: Vec2) -> float:
        ds = (p[0] - self.start[0]) * math.cos(self.heading_rad) + (p[1] - self.start[1]) * math.sin(self.heading_rad)
        return min(max(ds, 0.0), self.length_m)

    def reach(self, p: Vec2, radius_m: float, from_ds: float) -> float | None:
        """The first ds >= from_ds at distance ``radius_m`` from ``p`` (None if there is none)."""
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        rx, ry = self.start[0] - p[0], self.start[1] - p[1]
        b = rx * c + ry * s
        disc = b * b - (rx * rx + ry * ry - radius_m * radius_m)
        if disc < 0.0:
            return None
        for t in (-b - math.sqrt(disc), -b + math.sqrt(disc)):
            if from_ds <= t <= self.length_m:
                return t
        return None


@dataclass(frozen=True)
class _Arc:
    start: Vec2
    heading_rad: float       # tangent heading at the start
    radius_m: float
    turn: float              # +1 clockwise (heading grows), -1 anticlockwise
    length_m: float

    @property
    def centre(self) -> Vec2:
        """R to the turning side of the start."""
        side = self.heading_rad + self.turn * math.pi / 2
        return self.start[0] + self.radius_m * math.cos(side), self.start[1] + self.radius_m * math.sin(side)

    def nearest(self, p: Vec2) -> float:
        cx, cy = self.centre
        if p[0] == cx and p[1] == cy:
            return 0.0
        bearing0 = self.heading_rad - self.turn * math.pi / 2         # centre -> start
        swept = self.turn * wrap_pi(math.atan2(p[1] - cy, p[0] - cx) - bearing0)
        span = self.length_m / self.radius_m
        if swept < 0.0 or swept > span:          # outside the arc's sector: the nearer end
            ends = ((0.0, self.at(0.0)), (self.length_m, self.at(self.length_m)))
            return min(ends, key=lambda e: (e[1].x_m - p[0]) ** 2 + (e[1].y_m - p[1]) ** 2)[0]
        return swept * self.radius_m

    def reach(self, p: Vec2, radius_m: float, from_ds: float) -> float | None:
        """The first ds >= from_ds at distance ``radius_m`` from ``p`` (None if there is none):
        the intersections of the arc's circle with the circle of ``radius_m`` about ``p``."""
        cx, cy = self.centre
        dx, dy = p[0] - cx, p[1] - cy
        dist = math.hypot(dx, dy)
        r = self.radius_m
        if dist < 1e-9 or dist > r + radius_m or dist < abs(r - radius_m):
            return None
        a = (r * r - radius_m * radius_m + dist * dist) / (2.0 * dist)     # along centre -> p
        half = math.acos(max(-1.0, min(1.0, a / r)))
        base = math.atan2(dy, dx)
        bearing0 = self.heading_rad - self.turn * math.pi / 2
        span = self.length_m / r
        found = sorted(self.turn * wrap_pi(base + k * half - bearing0) * r for k in (-1.0, 1.0))
        for ds in found:
            if from_ds <= ds <= span * r:
                return ds
        return None

    def at(self, ds: float) -> PathPoint:
        # centre is R to the turning side of the start; the heading grows as turn * ds / R
        h0, r = self.heading_rad, self.radius_m
        cx, cy = self.centre
        h = h0 + self.turn * ds / r
        bearing = h - self.turn * math.pi / 2       # from the centre to the point
        return PathPoint(cx + r * math.cos(bearing), cy + r * math.sin(bearing), wrap_pi(h), self.turn / r)


class ShipPath:
    """Segments and arcs through ``waypoints`` (local NED, metres) with arc radius ``radius_m``."""

    def __init__(self, waypoints: list[Vec2], radius_m: float):
        if not (math.isfinite(radius_m) and radius_m > 0.0):
            raise PathError(f"arc radius {radius_m} m: must be positive")
        pts = [(float(x), float(y)) for x, y in waypoints]
        if len(pts) < 2:
            raise PathError("a path needs at least two waypoints")
        legs = []
        for i in range(len(pts) - 1):
            dx, dy = pts[i + 1][0] - pts[i][0], pts[i + 1][1] - pts[i][1]
            length = math.hypot(dx, dy)
            if length < FIT_TOLERANCE_M:
                raise PathError(f"waypoints {i + 1} and {i + 2} coincide")
            legs.append((math.atan2(dy, dx), length))      # seed 003 eq. 7
        # tangent length of the arc at each inner waypoint
        turns = [wrap_pi(legs[i + 1][0] - legs[i][0]) for i in range(len(legs) - 1)]
        tangent = [0.0] + [radius_m * math.tan(abs(d) / 2.0) for d in turns] + [0.0]
        for i, (_, length) in enumerate(legs):
            need = tangent[i] + tangent[i + 1]
            if need > length + FIT_TOLERANCE_M:
                raise PathError(f"arc radius {radius_m:g} m does not fit between waypoints {i + 1} and {i + 2}: "
                                f"the arcs need {need:.1f} m of a {length:.1f} m leg")
        self.waypoints = pts
        self.radius_m = float(radius_m)
        self.elements: list[_Line | _Arc] = []
        for i, (heading, length) in enumerate(legs):
            c, s = math.cos(heading), math.sin(heading)
            start = (pts[i][0] + tangent[i] * c, pts[i][1] + tangent[i] * s)
            straight = max(length - tangent[i] - tangent[i + 1], 0.0)
            if straight > FIT_TOLERANCE_M:
                self.elements.append(_Line(start, heading, straight))
            if i < len(turns) and turns[i] != 0.0:
                arc_start = (start[0] + straight * c, start[1] + straight * s)
                self.elements.append(_Arc(arc_start, heading, radius_m, math.copysign(1.0, turns[i]),
                                          radius_m * abs(turns[i])))
        self._starts = [0.0]
        for e in self.elements:
            self._starts.append(self._starts[-1] + e.length_m)
        self.length_m = self._starts[-1]

    def point(self, s_m: float) -> PathPoint:
        """Position, heading and curvature at arc length ``s_m`` (clamped to the path)."""
        s = min(max(s_m, 0.0), self.length_m)
        i = min(bisect.bisect_right(self._starts, s) - 1, len(self.elements) - 1)
        return self.elements[i].at(s - self._starts[i])

    def project(self, p: Vec2, s_hint_m: float, window_m: float = 200.0) -> float:
        """Arc length of the point of the path nearest ``p`` among the elements within ``window_m``
        of ``s_hint_m`` (each element projected in closed form)."""
        lo, hi = s_hint_m - window_m, s_hint_m + window_m
        best_s, best_d2 = min(max(s_hint_m, 0.0), self.length_m), math.inf
        i = max(bisect.bisect_right(self._starts, max(lo, 0.0)) - 1, 0)
        while i < len(self.elements) and self._starts[i] <= hi:
            e = self.elements[i]
            ds = e.nearest(p)
            q = e.at(ds)
            d2 = (q.x_m - p[0]) ** 2 + (q.y_m - p[1]) ** 2
            if d2 < best_d2:
                best_s, best_d2 = self._starts[i] + ds, d2
            i += 1
        return best_s

    def reach(self, p: Vec2, radius_m: float, s_from_m: float) -> float:
        """Arc length of the first path point after ``s_from_m`` at straight-line distance ``radius_m``
        from ``p`` (the L1 point); the path's end if none is that far."""
        i = max(bisect.bisect_right(self._starts, s_from_m) - 1, 0)
        i = min(i, len(self.elements) - 1)
        while i < len(self.elements):
            ds = self.elements[i].reach(p, radius_m, max(s_from_m - self._starts[i], 0.0))
            if ds is not None:
                return self._starts[i] + ds
            i += 1
        return self.length_m

    def cross_track_m(self, p: Vec2, s_m: float) -> float:
        """Signed distance of ``p`` from the path at ``s_m`` (positive right of the path's heading)."""
        q = self.point(s_m)
        return -(p[0] - q.x_m) * math.sin(q.heading_rad) + (p[1] - q.y_m) * math.cos(q.heading_rad)
