"""GUIDED trajectory tracking: a stream of set-points with velocity and acceleration (PX4's offboard idea).

A ground station streams SET_POSITION_TARGET_LOCAL_NED at 2 Hz or more (links/position_target.py
decodes it into a ``TrajectorySetpoint``). Between two set-points the reference moves on from the
last one by its own velocity and acceleration (p + v t + a t^2 / 2, v + a t), as ArduCopter's
position-velocity control advances its target, so a 2 Hz stream gives a smooth reference.
What a set-point leaves out is anchored where the vehicle was when it came: no position, the
vehicle's position (velocity control); no depth, its depth; no yaw, the heading held so far (a
yaw rate alone turns it at that rate).

No set-point for GUID_TIMEOUT seconds: from where it had reached, the reference coasts for the
vehicle's thrust delay (it cannot stop sooner), brakes at GUID_BRAKE_ACC to a stop (a step to
rest would overshoot and swing back) and holds there (position, depth, heading; no feed-forward); a
``StreamLost`` event says so once; the next set-point resumes tracking (``StreamResumed``).
Pure: time comes in with each call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..mathutil import wrap_pi
from ..params import ParamDef

PARAMS = [
    ParamDef("GUID_TIMEOUT", 3.0, 0.1, 30.0, "s",
             "GUIDED: a set-point stream (velocity or acceleration) silent for this long is lost: "
             "the vehicle holds the last position and depth (ArduPilot's GUID_TIMEOUT)"),
    ParamDef("GUID_SPEED_MAX", 1.0, 0.05, 10.0, "m/s",
             "GUIDED: fastest set-point velocity accepted (3-D norm; Arctic AUV top ~0.7 m/s)"),
    ParamDef("GUID_BRAKE_ACC", 0.1, 0.01, 2.0, "m/s^2",
             "GUIDED: deceleration of the reference from the speed it had to the hold when the stream is lost"),
    ParamDef("GUID_ACCEL_MAX", 0.5, 0.01, 10.0, "m/s^2", "GUIDED: largest set-point acceleration accepted (3-D norm)"),
]

Vec2 = tuple[float, float]
_ZERO = (0.0, 0.0)


@dataclass(frozen=True)
class TrajectorySetpoint:
    """One set-point in the local NED frame of the navigation; None: not given (type_mask ignores it).

    Horizontal and vertical parts are separate because a submarine flies them separately (xy
    position with a depth rate is a fair request); an acceleration comes with a velocity. The
    vertical acceleration is checked and not used: the depth loop has no force feed-forward.
    """

    ne_m: Vec2 | None = None
    depth_m: float | None = None
    velocity_ne_m_s: Vec2 | None = None
    depth_rate_m_s: float | None = None
    accel_ne_m_s2: Vec2 | None = None
    depth_accel_m_s2: float | None = None
    yaw_rad: float | None = None
    yaw_rate_rad_s: float | None = None

    @property
    def is_destination(self) -> bool:
        """A position alone: a place to go (flown at WPNAV_SPEED, as ArduSub), not a trajectory to track."""
        return self.ne_m is not None and self.velocity_ne_m_s is None and self.depth_rate_m_s is None \
            and self.accel_ne_m_s2 is None and self.depth_accel_m_s2 is None and self.yaw_rate_rad_s is None

    def values(self) -> list[float]:
        out = []
        for v in (self.ne_m, self.depth_m, self.velocity_ne_m_s, self.depth_rate_m_s, self.accel_ne_m_s2,
                  self.depth_accel_m_s2, self.yaw_rad, self.yaw_rate_rad_s):
            if v is not None:
                out.extend(v if isinstance(v, tuple) else (v,))
        return out


def limits_violation(sp: TrajectorySetpoint, max_depth_m: float, max_speed_m_s: float,
                     max_accel_m_s2: float) -> str | None:
    """Why ``sp`` is outside the vehicle's limits (or not finite), None if it is not."""
    if not all(map(math.isfinite, sp.values())):
        return "not finite"
    if sp.depth_m is not None and not 0.0 <= sp.depth_m <= max_depth_m:
        return "depth out of range"
    vn, ve = sp.velocity_ne_m_s or _ZERO
    if math.sqrt(vn * vn + ve * ve + (sp.depth_rate_m_s or 0.0) ** 2) > max_speed_m_s:
        return "too fast"
    an, ae = sp.accel_ne_m_s2 or _ZERO
    if math.sqrt(an * an + ae * ae + (sp.depth_accel_m_s2 or 0.0) ** 2) > max_accel_m_s2:
        return "acceleration too large"
    return None


@dataclass(frozen=True)
class TrajectoryReference:
    """What the vehicle is asked to be doing at one instant."""

    ne_m: Vec2
    depth_m: float
    velocity_ne_m_s: Vec2
    depth_rate_m_s: float
    accel_ne_m_s2: Vec2
    heading_rad: float
    yaw_rate_rad_s: float

    def at(self, tau_s: float) -> TrajectoryReference:
        """``tau_s`` later on its own velocity and acceleration (constant acceleration)."""
        (n, e), (vn, ve), (an, ae) = self.ne_m, self.velocity_ne_m_s, self.accel_ne_m_s2
        h = 0.5 * tau_s * tau_s
        return TrajectoryReference((n + vn * tau_s + an * h, e + ve * tau_s + ae * h),
                                   max(0.0, self.depth_m + self.depth_rate_m_s * tau_s),
                                   (vn + an * tau_s, ve + ae * tau_s), self.depth_rate_m_s, self.accel_ne_m_s2,
                                   wrap_pi(self.heading_rad + self.yaw_rate_rad_s * tau_s), self.yaw_rate_rad_s)

    def held(self) -> TrajectoryReference:
        """The same place, standing still."""
        return TrajectoryReference(self.ne_m, self.depth_m, _ZERO, 0.0, _ZERO, self.heading_rad, 0.0)

    def coasting(self) -> TrajectoryReference:
        """The same horizontal velocity from here on; depth and heading held."""
        return TrajectoryReference(self.ne_m, self.depth_m, self.velocity_ne_m_s, 0.0, _ZERO, self.heading_rad, 0.0)

    def braking(self, decel_m_s2: float) -> tuple[TrajectoryReference, float]:
        """The same motion braking at ``decel_m_s2`` (horizontal; depth and heading held at once), and
        how long it takes to stop."""
        vn, ve = self.velocity_ne_m_s
        speed = math.hypot(vn, ve)
        if speed <= 0.0:
            return self.held(), 0.0
        k = -decel_m_s2 / speed
        return replace(self.coasting(), accel_ne_m_s2=(k * vn, k * ve)), speed / decel_m_s2


@dataclass(frozen=True)
class StreamLost:
    timeout_s: float

    @property
    def text(self) -> str:
        return f"GUIDED: set-points lost {self.timeout_s:g}s, holding"


@dataclass(frozen=True)
class StreamResumed:
    @property
    def text(self) -> str:
        return "GUIDED: set-points resumed"


class SetpointStream:
    """The tracked reference of a GUIDED set-point stream and its timeout (module docstring)."""

    def __init__(self, params, coast_s: float = 0.0):
        """``coast_s``: how long after a loss the vehicle cannot but go on (its thrust delay): the
        reference coasts that long before it brakes, so the braking force is asked for in time."""
        self.params = params
        self.coast_s = coast_s
        self.active = False              # a trajectory is being flown (or held after its loss)
        self.lost = False
        self.losses = 0                  # streams lost (GUID_TIMEOUT), for the run's statistics
        self.accepted = 0
        self._ref: TrajectoryReference | None = None
        self._time_s = 0.0
        self._coast: TrajectoryReference | None = None   # after a loss: the coast, then the braking
        self._stop_s = 0.0
        self._events: list = []

    def stop(self) -> None:
        """Another kind of target (a destination, a new mode): no trajectory any more."""
        self.active = self.lost = False
        self._ref = None

    def accept(self, sp: TrajectorySetpoint, time_s: float, ne_m: Vec2, depth_m: float, yaw_rad: float) -> None:
        """A new set-point at ``time_s``; the vehicle's position, depth and yaw anchor what it leaves out."""
        last = self._reference(time_s) if self.active else None
        if sp.yaw_rad is not None:
            heading = sp.yaw_rad
        else:
            heading = last.heading_rad if last is not None else yaw_rad
        self._ref = TrajectoryReference(
            sp.ne_m if sp.ne_m is not None else ne_m,
            sp.depth_m if sp.depth_m is not None else depth_m,
            sp.velocity_ne_m_s or _ZERO, sp.depth_rate_m_s or 0.0, sp.accel_ne_m_s2 or _ZERO,
            heading, sp.yaw_rate_rad_s or 0.0)
        self._time_s = time_s
        if self.lost:
            self._events.append(StreamResumed())
        self.active, self.lost = True, False
        self.accepted += 1

    def sample(self, time_s: float) -> tuple[TrajectoryReference, list]:
        """The reference at ``time_s`` and the events since the last call (a loss, a resumption)."""
        ref = self._reference(time_s)
        events, self._events = self._events, []
        return ref, events

    def _reference(self, time_s: float) -> TrajectoryReference:
        timeout = self.params["GUID_TIMEOUT"]
        age = time_s - self._time_s
        if not self.lost and age > timeout:
            # From where the reference had reached, coast for the thrust delay, then brake to the hold.
            self._coast = self._ref.at(timeout).coasting()
            self._ref, self._stop_s = self._coast.at(self.coast_s).braking(self.params["GUID_BRAKE_ACC"])
            self._time_s = self._time_s + timeout
            self.lost = True
            self.losses += 1
            self._events.append(StreamLost(timeout))
            age = time_s - self._time_s
        return self._at(age)

    def ahead(self, time_s: float, horizon_s: float) -> TrajectoryReference:
        """The reference ``horizon_s`` after ``time_s`` as it stands now (the force feed-forward's, one thrust
        delay ahead); no side effect."""
        return self._at(time_s + horizon_s - self._time_s)

    def _at(self, age_s: float) -> TrajectoryReference:
        if self.lost:
            if age_s < self.coast_s:
                return self._coast.at(age_s)
            age_s -= self.coast_s
            return self._ref.at(age_s) if age_s < self._stop_s else self._ref.at(self._stop_s).held()
        return self._ref.at(max(0.0, age_s))

    def target_ne_m(self) -> Vec2 | None:
        return self._ref.ne_m if self.active else None
