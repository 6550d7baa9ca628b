"""The mission executor: mission items in, heading/depth/speed set-points out.

Items run one at a time, in list order (the PX4 reading, which is also how
a mission reads on paper); each has a start and a verify (ArduPilot's
AP_Mission idea), and the mission moves on only when the current item
verifies:

- NAV_WAYPOINT: track the segment from the previous target (or from where
  the vehicle was when the item started) to the waypoint with the selected
  law, depth following the depth profile; reached when within the
  acceptance radius (param2, or WPNAV_RADIUS when 0) or past the
  waypoint's perpendicular, and within WPNAV_DEPTH_TOL of its depth; then
  hold position for param1 seconds.
- NAV_LOITER_TIME: go there, then hold position for param1 seconds.
- NAV_LOITER_UNLIM: go there, hold for ever (set the current item to leave).
- NAV_RETURN_TO_LAUNCH: go home at WPNAV_RTL_DEPTH (-1: the depth it had),
  then surface; done at WPNAV_SURF_DEPTH.
- NAV_LAND: for a submarine, surface; at x/y if given, else where it is.
- NAV_DELAY: hold position where it is for param1 seconds.
- DO_CHANGE_SPEED: param2 m/s (-1: no change) from now on; immediate.
- DO_JUMP: to param1, param2 times (-1: for ever), then fall through.
- CONDITION_DELAY: wait param1 seconds before the next item; the vehicle
  keeps doing what it was doing (holding at the last waypoint, usually).

An item in MAV_FRAME_GLOBAL_TERRAIN_ALT asks for a height above the bottom
(its z) instead of a depth: its leg's set-point carries ``height_m`` (AUTO
turns it into a depth from the DVL's range, guidance/terrain.py), it counts
as reached within WPNAV_DEPTH_TOL of that height (horizontally alone while
the range is lost), and the hold after it keeps the height.

Lat/lon 0/0 on a NAV item means "here" (ArduPilot). Between items, and
after the mission, the vehicle holds the last target. Everything is pure:
``update(nav)`` is a function of its inputs and the executor's state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from autopilot.guidance.laws import PARAMS as LAW_PARAMS
from autopilot.guidance.laws import L1Guidance, LosGuidance, depth_profile, track
from autopilot.mathutil import wrap_pi
from autopilot.mission.items import (
    CONDITION_DELAY,
    DO_CHANGE_SPEED,
    DO_JUMP,
    NAV_DELAY,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_UNLIM,
    NAV_RETURN_TO_LAUNCH,
    NAV_WAYPOINT,
    MissionItem,
    is_home_item,
)
from autopilot.params import ParamDef

PARAMS = [
    ParamDef("WPNAV_LAW", 0, 0, 1, "", "Path law: 0 L1 on a virtual vehicle (seed 003), 1 lookahead LOS", is_int=True),
    ParamDef("WPNAV_SPEED", 0.5, 0.0, 10.0, "m/s",
             "Mission surge speed until a DO_CHANGE_SPEED (Arctic AUV: ~1 knot; top ~0.7)"),
    ParamDef("WPNAV_RADIUS", 3.0, 0.1, 100.0, "m", "Acceptance radius when an item gives none"),
    ParamDef("WPNAV_DEPTH_TOL", 0.5, 0.05, 20.0, "m", "Depth error within which a target depth counts as reached"),
    ParamDef("WPNAV_DPROF", 1, 0, 1, "",
             "Depth between waypoints: 0 step to the next depth, 1 linear along track", is_int=True),
    ParamDef("WPNAV_SURF_DEPTH", 0.45, 0.0, 5.0, "m",
             "Depth at which RTL/LAND counts as surfaced (floating CG depth + margin)"),
    ParamDef("WPNAV_RTL_DEPTH", -1.0, -1.0, 1000.0, "m",
             "Depth of the way home in RTL (-1: stay at the current depth)"),
    ParamDef("WPNAV_RATE_MAX", 20.0, 1.0, 180.0, "deg/s", "Largest yaw rate guidance asks for"),
]

_DEFAULTS = {d.name: d.default for d in PARAMS + LAW_PARAMS}
Vec2 = tuple[float, float]


@dataclass(frozen=True)
class NavInput:
    """What the executor needs of the navigation state (stamped with its sample time)."""

    time_s: float
    north_m: float
    east_m: float
    depth_m: float
    yaw_rad: float
    speed_m_s: float = 0.0
    course_rad: float | None = None  # over the ground; None: the heading (no current, or too slow to tell)
    # How far ahead of time_s the horizontal fields are predicted (guidance/predictor.py): legs
    # switch on the prediction, and MISSION_ITEM_REACHED waits until the vehicle is there.
    ahead_s: float = 0.0
    height_m: float | None = None    # above the bottom (the range), None when unknown

    @property
    def course_or_yaw_rad(self) -> float:
        return self.yaw_rad if self.course_rad is None else self.course_rad


@dataclass(frozen=True)
class Setpoint:
    """Guidance output for the control layer, stamped with the nav sample it came from."""

    time_s: float
    heading_rad: float
    yaw_rate_rad_s: float            # feed-forward (0 when holding)
    depth_m: float
    surge_speed_m_s: float
    hold_ne_m: Vec2 | None = None    # station-keeping target; None: follow heading and speed
    seq: int = -1                    # the current mission item
    cross_track_m: float = 0.0       # where the vehicle is across the leg it follows (+ right)
    height_m: float | None = None    # a terrain-frame leg: hold this height above the bottom (depth_m unused)


@dataclass(frozen=True)
class ItemReached:
    seq: int                         # -> MISSION_ITEM_REACHED


@dataclass(frozen=True)
class CurrentChanged:
    seq: int                         # -> store.set_current, MISSION_CURRENT


@dataclass(frozen=True)
class MissionFinished:
    seq: int                         # the last item run


# What the vehicle is doing; nav items change it, DO/CONDITION items do not.
@dataclass(frozen=True)
class _Track:
    start: Vec2
    target: Vec2
    start_depth_m: float
    target_depth_m: float
    height_m: float | None = None


@dataclass(frozen=True)
class _Hold:
    at: Vec2
    depth_m: float
    heading_rad: float
    height_m: float | None = None


def _horizontal_arrival(start: Vec2, target: Vec2, radius_m: float, p: Vec2) -> bool:
    """At ``target`` of the leg from ``start``: within ``radius_m``, or past the target's perpendicular."""
    if math.hypot(p[0] - target[0], p[1] - target[1]) <= radius_m:
        return True
    t = track(start, target, p)
    return t.length_m > 0.0 and t.along_m >= t.length_m


class MissionExecutor:
    """Runs a list of MissionItem; see the module docstring for item semantics.

    ``to_ned(lat_deg, lon_deg) -> (north_m, east_m)`` places items in the
    navigation frame (``LocalFrame(lat0, lon0).to_ned``, or nav's own).
    ``params`` is a mapping with the WPNAV_/L1_/LOS_ names (the registry),
    read on every update; None uses the defaults.
    """

    def __init__(self, to_ned: Callable[[float, float], Vec2],
                 params: Mapping[str, float] | None = None, home_ne_m: Vec2 = (0.0, 0.0)):
        self.to_ned = to_ned
        self.params = params
        self.home_ne_m = home_ne_m
        self._laws = {0: L1Guidance(), 1: LosGuidance()}
        self._law_id: int | None = None
        self.items: tuple[MissionItem, ...] = ()
        self.first_seq = 0
        self.current_seq: int | None = None       # None: not started or finished
        self.finished = False
        self._jumps: dict[int, int | None] = {}
        self._behaviour: _Track | _Hold | None = None
        self._last_target: Vec2 | None = None
        self._last_depth_m: float | None = None
        self._started = False                     # the current item's start has run
        self._phase = ""
        self._until_s = math.inf
        self._next_seq: int | None = None
        self._speed_m_s: float | None = None      # DO_CHANGE_SPEED's; None: WPNAV_SPEED, live
        self._last_time_s: float | None = None
        self.last_output = None                   # the law's last GuidanceOutput, for logs
        self._queue: list[tuple[float, object]] = []   # (release time_s, event): out in order, each in its time

    # ------------------------------------------------------------------ API
    def load(self, items: Sequence[MissionItem]) -> None:
        """A new mission (stopped). Seq 0 is skipped if it is the ArduPilot-style home entry."""
        self.items = tuple(items)
        self.first_seq = 1 if self.items and is_home_item(self.items[0]) else 0
        self.current_seq = None
        self.finished = False
        self._reset_jumps()
        self._speed_m_s = None
        self._queue.clear()

    def start(self, nav: NavInput, seq: int | None = None) -> list:
        """Begin (or resume) at ``seq`` (default: the first item to fly); returns events.

        Call on entering AUTO (with the store's current seq to resume); while
        running, a new current item goes through ``set_current``.
        """
        self.finished = False
        self._last_time_s = None
        self._last_target = None
        self._last_depth_m = None
        self._queue.clear()
        self._behaviour = _Hold((nav.north_m, nav.east_m), nav.depth_m, wrap_pi(nav.yaw_rad))
        self._law(reset_heading=nav.course_or_yaw_rad, force=True)
        self._go_to(seq if seq is not None else self.first_seq, nav)
        return self._release(nav)

    def set_current(self, seq: int, nav: NavInput, reset: bool = False) -> list:
        """Jump to ``seq`` on the shortest path (DO_SET_MISSION_CURRENT / MISSION_SET_CURRENT)."""
        if reset:
            self._reset_jumps()
        if self._behaviour is None:
            return self.start(nav, seq)
        self._last_target = None                 # the new leg starts where the vehicle is
        self._queue.clear()                      # a waypoint left behind is not reached
        self._law(reset_heading=nav.course_or_yaw_rad, force=True)
        self._go_to(seq, nav)
        return self._release(nav)

    def set_speed(self, speed_m_s: float) -> None:
        """MAV_CMD_DO_CHANGE_SPEED outside a mission item: the surge speed from now on."""
        self._speed_m_s = speed_m_s

    def set_home(self, north_m: float, east_m: float) -> None:
        self.home_ne_m = (north_m, east_m)

    def target_ne_m(self) -> Vec2 | None:
        """Where the vehicle is going now (track target or hold point); None when idle."""
        beh = self._behaviour
        if isinstance(beh, _Track):
            return beh.target
        return beh.at if isinstance(beh, _Hold) else None

    def update(self, nav: NavInput) -> tuple[Setpoint, list]:
        """One guidance step: the set-point for ``nav`` and the events it caused."""
        dt = 0.0 if self._last_time_s is None else max(0.0, nav.time_s - self._last_time_s)
        self._last_time_s = nav.time_s
        # Bounded: a DO_JUMP loop without a nav item must not hang the loop.
        for _ in range(len(self.items) + 2):
            if self.current_seq is None:
                break
            if not self._started:
                self._start_item(self.items[self.current_seq], nav)
            if not self._verify(self.items[self.current_seq], nav):
                break
            self._complete(nav)
        return self._setpoint(nav, dt), self._release(nav)

    def _release(self, nav: NavInput) -> list:
        """The queued events that are due, in order."""
        out = []
        while self._queue and self._queue[0][0] <= nav.time_s:
            out.append(self._queue.pop(0)[1])
        return out

    # -------------------------------------------------------------- sequencing
    def _go_to(self, seq: int, nav: NavInput) -> None:
        seq = max(seq, self.first_seq)
        if not self.items or seq >= len(self.items):
            self.current_seq = None
            return
        self.current_seq = seq
        self.finished = False
        self._started = False
        self._queue.append((-math.inf, CurrentChanged(seq)))

    def _complete(self, nav: NavInput) -> None:
        item = self.items[self.current_seq]
        if item.is_nav:
            # On a predicted state the vehicle is not there yet: say so when it is.
            self._queue.append((nav.time_s + nav.ahead_s, ItemReached(item.seq)))
        nxt = self._next_seq if self._next_seq is not None else item.seq + 1
        self._next_seq = None
        if nxt >= len(self.items):
            self.current_seq = None
            self.finished = True
            self._queue.append((-math.inf, MissionFinished(item.seq)))
            if not isinstance(self._behaviour, _Hold):
                self._hold_here(nav)
            return
        self._go_to(nxt, nav)

    def _reset_jumps(self) -> None:
        self._jumps = {it.seq: (None if it.param2 < 0 else int(it.param2))
                       for it in self.items if it.command == DO_JUMP}

    # ------------------------------------------------------ start and verify
    def _start_item(self, item: MissionItem, nav: NavInput) -> None:
        self._started = True
        self._phase = "transit"
        self._until_s = math.inf
        here = (nav.north_m, nav.east_m)
        cmd = item.command
        if cmd in (NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LOITER_UNLIM):
            height = item.height_m
            self._begin_track(self._place(item, nav), nav.depth_m if height is not None else item.depth_m, nav,
                              height)
        elif cmd == NAV_RETURN_TO_LAUNCH:
            rtl_depth = self._p("WPNAV_RTL_DEPTH")
            self._last_target = None             # straight home from here
            self._begin_track(self.home_ne_m, nav.depth_m if rtl_depth < 0 else rtl_depth, nav)
        elif cmd == NAV_LAND:
            target = self._place(item, nav)
            self._begin_track(target, self._current_depth_target(nav), nav)
        elif cmd == NAV_DELAY:
            self._phase = "hold"
            self._until_s = nav.time_s + item.param1
            self._behaviour = _Hold(here, self._current_depth_target(nav), nav.yaw_rad, self._height_target())
        elif cmd == DO_CHANGE_SPEED:
            if item.param2 >= 0.0:
                self._speed_m_s = item.param2
        elif cmd == DO_JUMP:
            left = self._jumps.get(item.seq)
            if left is None or left > 0:
                if left is not None:
                    self._jumps[item.seq] = left - 1
                self._next_seq = max(int(item.param1), self.first_seq)
        elif cmd == CONDITION_DELAY:
            self._until_s = nav.time_s + item.param1
            beh = self._behaviour
            if isinstance(beh, _Track) and beh.target == self._last_target:
                # The last waypoint is behind us: wait over it rather than run on along its line.
                self._behaviour = _Hold(beh.target, beh.target_depth_m, wrap_pi(nav.yaw_rad), beh.height_m)

    def _verify(self, item: MissionItem, nav: NavInput) -> bool:
        cmd = item.command
        if cmd in (DO_CHANGE_SPEED, DO_JUMP):
            return True
        if cmd in (CONDITION_DELAY, NAV_DELAY):
            return nav.time_s >= self._until_s
        if self._phase == "transit":
            radius = item.param2 if cmd == NAV_WAYPOINT and item.param2 > 0 else self._p("WPNAV_RADIUS")
            if not self._arrived(nav, radius):
                return False
            beh = self._behaviour
            self._last_target = beh.target
            # after a height leg the next depth profile starts where the vehicle is
            self._last_depth_m = beh.target_depth_m if beh.height_m is None else nav.depth_m
            if cmd in (NAV_RETURN_TO_LAUNCH, NAV_LAND):
                self._phase = "surface"
                self._behaviour = _Hold(beh.target, 0.0, nav.yaw_rad)
            else:
                self._phase = "hold"
                hold_s = item.param1 if cmd in (NAV_WAYPOINT, NAV_LOITER_TIME) else math.inf
                self._until_s = nav.time_s + hold_s
                if hold_s > 0.0:
                    self._behaviour = _Hold(beh.target, beh.target_depth_m, nav.yaw_rad, beh.height_m)
        if self._phase == "surface":
            return nav.depth_m <= self._p("WPNAV_SURF_DEPTH")
        return nav.time_s >= self._until_s

    def _arrived(self, nav: NavInput, radius_m: float) -> bool:
        beh = self._behaviour
        if not isinstance(beh, _Track):
            return True
        # (start == target: already there, holding station over the point for the depth to come)
        if beh.start != beh.target and not _horizontal_arrival(beh.start, beh.target, radius_m,
                                                               (nav.north_m, nav.east_m)):
            return False
        tol = self._p("WPNAV_DEPTH_TOL")
        if beh.height_m is not None:
            if nav.height_m is None or abs(nav.height_m - beh.height_m) <= tol:
                return True
        elif abs(nav.depth_m - beh.target_depth_m) <= tol:
            return True
        # There but not at depth: hold station over the point until the depth comes.
        self._behaviour = _Track(beh.target, beh.target, beh.target_depth_m, beh.target_depth_m, beh.height_m)
        return False

    # ----------------------------------------------------------- behaviours
    def _begin_track(self, target: Vec2, depth_m: float, nav: NavInput, height_m: float | None = None) -> None:
        start = self._last_target if self._last_target is not None else (nav.north_m, nav.east_m)
        start_depth = self._last_depth_m if self._last_depth_m is not None else nav.depth_m
        if isinstance(self._behaviour, _Hold) or self._behaviour is None:
            self._law(reset_heading=nav.course_or_yaw_rad, force=True)     # bumpless out of a hold
        self._behaviour = _Track(start, target, start_depth, depth_m, height_m)

    def _hold_here(self, nav: NavInput) -> None:
        at = self._last_target if self._last_target is not None else (nav.north_m, nav.east_m)
        self._behaviour = _Hold(at, self._current_depth_target(nav), nav.yaw_rad, self._height_target())

    def _height_target(self) -> float | None:
        beh = self._behaviour
        return beh.height_m if isinstance(beh, (_Track, _Hold)) else None

    def _current_depth_target(self, nav: NavInput) -> float:
        beh = self._behaviour
        if self._height_target() is not None:
            return nav.depth_m                   # a height leg's depth is wherever the bottom put it
        if isinstance(beh, _Track):
            return beh.target_depth_m
        if isinstance(beh, _Hold):
            return beh.depth_m
        return nav.depth_m

    def _place(self, item: MissionItem, nav: NavInput) -> Vec2:
        if item.x == 0.0 and item.y == 0.0:
            return (nav.north_m, nav.east_m)     # ArduPilot: 0/0 means "here"
        return self.to_ned(item.x, item.y)

    def _setpoint(self, nav: NavInput, dt_s: float) -> Setpoint:
        seq = -1 if self.current_seq is None else self.current_seq
        beh = self._behaviour
        if beh is None:
            return Setpoint(nav.time_s, wrap_pi(nav.yaw_rad), 0.0, nav.depth_m, 0.0,
                            (nav.north_m, nav.east_m), seq)
        if isinstance(beh, _Hold):
            return Setpoint(nav.time_s, beh.heading_rad, 0.0, beh.depth_m, 0.0, beh.at, seq, height_m=beh.height_m)
        if beh.start == beh.target:
            # Station keeping over a point (arrived, waiting for depth).
            return Setpoint(nav.time_s, wrap_pi(nav.yaw_rad), 0.0, beh.target_depth_m, 0.0, beh.target, seq,
                            height_m=beh.height_m)
        # The laws steer the course over the ground (AUTO turns it into a heading, crab included).
        law = self._law(reset_heading=nav.course_or_yaw_rad)
        out = law.update(beh.start, beh.target, (nav.north_m, nav.east_m), nav.course_or_yaw_rad,
                         self.speed_m_s, dt_s)
        self.last_output = out
        depth = depth_profile(beh.start_depth_m, beh.target_depth_m, out.along_track_m, out.length_m,
                              linear=self._p("WPNAV_DPROF") == 1)
        return Setpoint(nav.time_s, out.heading_rad, out.yaw_rate_rad_s, depth, self.speed_m_s, None, seq,
                        out.cross_track_m, beh.height_m)

    @property
    def speed_m_s(self) -> float:
        """The mission surge speed: the last DO_CHANGE_SPEED, else WPNAV_SPEED."""
        return self._speed_m_s if self._speed_m_s is not None else self._p("WPNAV_SPEED")

    def _law(self, reset_heading: float, force: bool = False):
        """The selected law with live parameters; reset (to ``reset_heading``) on a switch or ``force``."""
        law_id = int(self._p("WPNAV_LAW"))
        law = self._laws[law_id]
        law.max_rate_rad_s = math.radians(self._p("WPNAV_RATE_MAX"))
        if isinstance(law, L1Guidance):
            law.k_s, law.l1_min_m = self._p("L1_K"), self._p("L1_MIN")
        else:
            law.lookahead_m = self._p("LOS_LOOKAHEAD")
        if law_id != self._law_id or force:
            law.reset(reset_heading)
            self._law_id = law_id
        return law

    def _p(self, name: str) -> float:
        return self.params[name] if self.params is not None else _DEFAULTS[name]
