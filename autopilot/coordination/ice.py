"""Under the ice: what the vehicle knows of the canopy, the guard that keeps it off the ice, and the
failsafe that brings it home to open water (ICE_RETURN) instead of up into the ice.

Knowledge (``IceState``, updated by the navigation task each cycle; pure, time comes in):
- the upward sonar's range (DISTANCE_SENSOR, orientation up; navigation/rangefinder.py) from the top
  of the hull (``ICE_TOP_M`` above the depth navigation reports) gives the draft above the vehicle:
  depth - ICE_TOP_M - range. A draft under ``ICE_OPEN_M`` is open water (the sonar sees the sea
  surface); the same alpha-beta tracker as the height over the bottom follows it (guidance/terrain.py);
- a GPS fix is open water too (there is none under the ice);
- the flown track (``FlownTrack``): a point every ``ICE_TRACK_M`` metres and wherever open water
  begins or ends, each with whether the water above was open and the deepest draft seen since the
  point before.
With ``ICE_ENABLE`` the vehicle is under the ice unless it knows the water above is open (a recent
range says so, or a recent fix): not knowing counts as ice.

The guard (``IceState.guard``), on every mode's set-points: with ice above, the depth set-point is
never shallower than the draft + ICE_STANDOFF_M + ICE_TOP_M (the top of the hull ICE_STANDOFF_M
below the ice); an upward range below the standoff therefore means: descend. A mode that flies no
depth (MANUAL, STABILIZE) gets that depth when the ice comes within the standoff.

The policy (coordination/failsafe.py, ``under_ice_response``): under the ice, SURFACE (commanded, or
any fault's) and cut thrust (any fault's: the hull would float up into the ice), and the hold of the
lost ground station, EKF and thruster failsafes, become ICE_RETURN: hold at the standoff below the
ice (never higher than now) for ICE_HOLD_S, return along the flown track to the last open-water
point, and surface there once the sonar sees open water above, holding the middle of the track's
run through that open water (if the sonar does not see it, go on back along the track, the way the
vehicle came, until it does).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..guidance.executor import MissionExecutor
from ..guidance.terrain import BoundaryTracker, range_valid
from ..mission.items import NAV_LOITER_UNLIM, NAV_WAYPOINT, MissionItem
from ..navigation.rangefinder import VerticalRange
from ..params import ParamDef
from .modes import DEPTH, ICE_RETURN, SURGE, YAW, Mode, Setpoints, from_guidance, nav_input

PARAMS = [
    ParamDef("ICE_ENABLE", 0, 0, 1, "", "1: operating under ice: the ice guard, ICE_RETURN for SURFACE and "
             "cut thrust (any failsafe) and the GCS, EKF and thruster holds, the homing transponder fused",
             is_int=True),
    ParamDef("ICE_STANDOFF_M", 3.0, 0.5, 50.0, "m",
             "never closer to the ice than this (top of the hull to the ice's underside); closer: descend"),
    ParamDef("ICE_TOP_M", 0.35, 0.0, 5.0, "m", "the upward sonar (the hull's top) above the depth navigation reports"),
    ParamDef("ICE_OPEN_M", 0.5, 0.05, 5.0, "m", "a draft the upward sonar sees below this is open water"),
    ParamDef("ICE_RNG_TMO_S", 2.0, 0.2, 30.0, "s", "an upward range (or a GPS fix) older than this says nothing"),
    ParamDef("ICE_HOLD_S", 10.0, 0.0, 600.0, "s", "ICE_RETURN holds this long below the ice before the return"),
    ParamDef("ICE_TRACK_M", 5.0, 1.0, 100.0, "m", "spacing of the flown track's points kept for the return"),
    ParamDef("ICE_SPD_FAULT", 0.25, 0.05, 3.0, "m/s",
             "ICE_RETURN's speed while a thruster fault is active (a lost main leaves too little yaw at full speed)"),
    ParamDef("ICE_TP_N_M", 0.0, -100000.0, 100000.0, "m", "homing transponder: north of home"),
    ParamDef("ICE_TP_E_M", 0.0, -100000.0, 100000.0, "m", "homing transponder: east of home"),
    ParamDef("ICE_TP_D_M", 2.0, 0.0, 1000.0, "m", "homing transponder: its depth"),
    ParamDef("ICE_TP_RNG_SD", 0.3, 0.01, 100.0, "m", "homing transponder: slant range standard deviation"),
    ParamDef("ICE_TP_BRG_SD", 0.5, 0.01, 30.0, "deg", "homing transponder: bearing standard deviation"),
]

_SAID_AGAIN_M = 1.0                 # the guard says an encounter once; again after the set-point was this clear
_MAX_TRACK_POINTS = 4000            # 20 km at 5 m; beyond, every other old point is dropped


@dataclass(frozen=True)
class IceNotice:
    """Something the ice policy did, for the ground station (STATUSTEXT)."""

    text: str


@dataclass(frozen=True)
class TrackPoint:
    north_m: float
    east_m: float
    open_water: bool
    draft_max_m: float               # the deepest ice seen since the point before (0: none seen)


class FlownTrack:
    """The track flown since arming, thinned to a point every ``spacing_m`` and at open water's edges."""

    def __init__(self) -> None:
        self.points: list[TrackPoint] = []
        self._draft_max_m = 0.0

    def observe(self, north_m: float, east_m: float, open_water: bool, draft_m: float | None, spacing_m: float) -> None:
        if draft_m is not None and not open_water:
            self._draft_max_m = max(self._draft_max_m, draft_m)
        last = self.points[-1] if self.points else None
        if (last is None or open_water != last.open_water
                or math.hypot(north_m - last.north_m, east_m - last.east_m) >= spacing_m):
            self.points.append(TrackPoint(north_m, east_m, open_water, self._draft_max_m))
            self._draft_max_m = 0.0
            if len(self.points) > _MAX_TRACK_POINTS:
                self._thin()

    def _thin(self) -> None:
        """Drop every other point of the older half, keeping open water's edges and the deepest drafts."""
        half = len(self.points) // 2
        old, kept = self.points[:half], []
        for i in range(0, len(old) - 1, 2):
            a, b = old[i], old[i + 1]
            if a.open_water != b.open_water:
                kept += [a, b]
            else:
                kept.append(replace(b, draft_max_m=max(a.draft_max_m, b.draft_max_m)))
        if len(old) % 2:
            kept.append(old[-1])
        self.points = kept + self.points[half:]

    def way_back(self) -> list[TrackPoint]:
        """The track newest first: the way the vehicle came."""
        return self.points[::-1]


class IceState:
    """What the vehicle knows of the ice (module docstring); the navigation task updates it."""

    def __init__(self, params):
        self.params = params
        self.up = VerticalRange(looking_up=True)
        self.ceiling = BoundaryTracker()
        self.track = FlownTrack()
        self._fix_s = -math.inf              # the last GPS fix: open water
        self._floor_said = False
        self._armed = False

    @property
    def enabled(self) -> bool:
        return bool(self.params["ICE_ENABLE"])

    def observe_range(self, time_s: float, range_m: float, depth_m: float, max_m: float) -> None:
        self.up.offset_m = -self.params["ICE_TOP_M"]
        if self.up.update(time_s, range_m, depth_m, max_m):
            self.ceiling.take(self.up.reading)

    def observe_fix(self, time_s: float) -> None:
        self._fix_s = time_s

    def draft_m(self, time_s: float) -> float | None:
        """The draft above now (0 or less: open water), None without a recent range."""
        if not range_valid(time_s, self.up.reading, self.params["ICE_RNG_TMO_S"]):
            self.ceiling.reset()
            return None
        return max(self.ceiling.now_m(time_s), self.ceiling.raw_m)      # the deeper: the safer

    def open_above(self, time_s: float) -> bool:
        """The water above is known to be open (a recent range sees the surface, or a recent GPS fix)."""
        if time_s - self._fix_s <= self.params["ICE_RNG_TMO_S"]:
            return True
        d = self.draft_m(time_s)
        return d is not None and d < self.params["ICE_OPEN_M"]

    def under_ice(self, time_s: float) -> bool:
        return self.enabled and not self.open_above(time_s)

    def observe_track(self, nav, armed: bool, returning: bool = False) -> None:
        """One cycle of the flown track (from arming; a new arming starts it afresh). Not while
        ``returning`` along it: the way back would otherwise lead out again."""
        if armed and not self._armed:
            self.track = FlownTrack()
        self._armed = armed
        if armed and self.enabled and not returning:
            n, e, _ = nav.position_ned_m
            self.track.observe(n, e, self.open_above(nav.time_s), self.draft_m(nav.time_s),
                               self.params["ICE_TRACK_M"])

    def depth_below_m(self, draft_m: float) -> float:
        """The depth at which the hull's top is ICE_STANDOFF_M below ice of ``draft_m``."""
        return draft_m + self.params["ICE_STANDOFF_M"] + self.params["ICE_TOP_M"]

    def floor_m(self, time_s: float) -> float | None:
        """The shallowest depth allowed now: below the ice seen above, None in open water or unknown."""
        if not self.enabled:
            return None
        d = self.draft_m(time_s)
        return None if d is None or d < self.params["ICE_OPEN_M"] else self.depth_below_m(d)

    def guard(self, sp: Setpoints, nav) -> tuple[Setpoints, IceNotice | None]:
        """The mode's set-points kept below the ice (module docstring), and a notice when the guard begins.
        A mode flying no depth is taken over only once the vehicle is above the floor."""
        floor = self.floor_m(nav.time_s)
        depth = sp.depth_m if sp.depth_m is not None else nav.depth_m
        if floor is None or depth >= floor:
            if floor is None or depth >= floor + _SAID_AGAIN_M:
                self._floor_said = False          # clear of the ice: the next encounter is said again
            return sp, None
        notice = None
        if not self._floor_said:
            clearance = nav.depth_m - floor + self.params["ICE_STANDOFF_M"]      # hull top to the ice
            notice = IceNotice(f"Ice {clearance:.1f} m above: kept below {floor:.1f} m")
            self._floor_said = True
        return replace(sp, depth_m=floor, depth_rate_m_s=0.0), notice


class IceReturnMode(Mode):
    """ICE_RETURN: hold below the ice, return along the flown track, surface in open water (module docstring).

    Not an ArduSub mode (ArduSub has nothing for ice): number 22, the first free one after SURFTRAK."""

    number, name, needs_depth, needs_position = ICE_RETURN, "ICE_RETURN", True, True
    needs_axes = frozenset({SURGE, DEPTH, YAW})

    def __init__(self, params, context):
        super().__init__(params, context)
        self.executor = MissionExecutor(context.to_ned, params)
        self.phase = "hold"
        self._at: tuple[float, float] | None = None

    @property
    def ice(self) -> IceState:
        return self.context.ice

    def enter(self, nav) -> list | None:
        self.phase = "hold"
        self._since_s = nav.time_s
        self._at = nav.position_ned_m[:2]
        self._heading = nav.yaw_rad
        floor = self.ice.floor_m(nav.time_s)
        self._depth_m = max(nav.depth_m, floor if floor is not None else 0.0)
        self._path: list[TrackPoint] = []
        return [IceNotice(f"Ice return: holding at {self._depth_m:.1f} m for {self.params['ICE_HOLD_S']:g} s")]

    def _start_return(self, nav) -> IceNotice:
        """Fly the track back, newest point first, at a depth below the deepest ice seen on it."""
        self._path = self.ice.track.way_back()
        deepest = max((p.draft_max_m for p in self._path), default=0.0)
        self._depth_m = max(self._depth_m, self.ice.depth_below_m(deepest) if deepest > 0 else 0.0)
        items = [MissionItem(seq=i, frame=3, command=NAV_WAYPOINT, x=lat, y=lon, z=-self._depth_m)
                 for i, (lat, lon) in enumerate(self.context.to_geo(p.north_m, p.east_m) for p in self._path)]
        if not items:                             # nothing flown to return along (ICE_ENABLE set since arming)
            self._since_s = math.inf              # hold for good: never up without knowing where open water is
            return IceNotice("Ice return: no flown track: holding")
        items[-1] = replace(items[-1], command=NAV_LOITER_UNLIM)          # the oldest point: stay there
        self.executor.load(items)
        self.executor.start(nav_input(nav))
        self.phase = "return"
        return IceNotice(f"Ice return: {len(items)} track points back at {self._depth_m:.1f} m")

    def _open_water_ahead(self) -> tuple[float, float] | None:
        """Flying to (or past) the last open-water point of the track: the middle of the track's run
        through that open water (for a hole, between its edge and the launch point), None before."""
        first = next((i for i, p in enumerate(self._path) if p.open_water), None)
        seq = self.executor.current_seq
        if first is None or (seq is not None and seq < first):
            return None
        last = first
        while last + 1 < len(self._path) and self._path[last + 1].open_water:
            last += 1
        p = self._path[(first + last) // 2]
        return p.north_m, p.east_m

    def run(self, nav) -> tuple[Setpoints, list]:
        t, events = nav.time_s, []
        if self.phase == "hold":
            if not t - self._since_s >= self.params["ICE_HOLD_S"]:
                return Setpoints(depth_m=self._depth_m, heading_rad=self._heading, hold_ne_m=self._at), []
            events.append(self._start_return(nav))
            if self.phase == "hold":
                return Setpoints(depth_m=self._depth_m, heading_rad=self._heading, hold_ne_m=self._at), events
        if self.phase == "surface" and self.ice.floor_m(t) is not None:
            self.phase = "return"                 # ice came over on the way up: on back along the track
            events.append(IceNotice("Ice return: ice above, going on back"))
        if self.phase == "return":
            open_point = self._open_water_ahead()
            if not (self.ice.open_above(t) and open_point is not None):
                # slower with a thruster fault: what is left must still turn the vehicle (None: WPNAV_SPEED)
                self.executor.set_speed(self.params["ICE_SPD_FAULT"] if self.context.thrust_fault else None)
                sp, _ = self.executor.update(nav_input(nav))
                return replace(from_guidance(sp), depth_m=self._depth_m), events
            self.phase, self._at, self._heading = "surface", open_point, nav.yaw_rad
            events.append(IceNotice("Ice return: open water above, surfacing"))
        # surface: hold the middle of the open water and rise (the guard stops the rise if ice comes over)
        if nav.depth_m <= self.params["SURF_DEPTH_M"]:
            return Setpoints(heading_rad=self._heading), events
        return Setpoints(depth_m=0.0, heading_rad=self._heading, hold_ne_m=self._at), events

    def target_ne_m(self):
        return self._at if self.phase != "return" else self.executor.target_ne_m()
