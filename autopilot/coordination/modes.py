"""Coordination and management layer, part one: modes and arming (seed 001 Fig. 5).

One class per mode (ArduSub's custom-mode numbers, so MAVProxy and QGC show
the right names). A mode states what it needs from navigation, may refuse
to start, and each cycle turns the navigation state into set-points for the
control layer. A mode is entered, run and exited (ArduPilot's Mode::init, run
and exit); each returns the guidance events it caused (item reached...), and
the manager queues them in one outbox that the shell drains whatever the mode
is by then. The manager owns the current mode and the armed state and records
why every change happened.

Modes see the rest of the vehicle only through ``ModeContext``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import Protocol

from ..control.layer import depth_by_pitch
from ..guidance.executor import MissionExecutor, NavInput
from ..guidance.offboard import SetpointStream, TrajectoryReference, TrajectorySetpoint
from ..guidance.predictor import HorizontalState, ManoeuvringPredictor
from ..guidance.terrain import HeightHold
from ..mathutil import wrap_pi
from ..mission.items import NAV_LOITER_UNLIM, MissionItem
from ..mission.store import MissionStore
from ..params import ParamDef
from .faults import Action
from .pilot import NEUTRAL, Sticks

# ArduSub custom modes (ArduSub/mode.h).
STABILIZE = 0
ALT_HOLD = 2
AUTO = 3
GUIDED = 4
SURFACE = 9
POSHOLD = 16
MANUAL = 19
SURFTRAK = 21
ICE_RETURN = 22       # not ArduSub's: the under-ice return (coordination/ice.py)

PARAMS = [
    ParamDef("DH_DEPTH_M", -1.0, -1.0, 300.0, "m",
             "depth-hold (ALT_HOLD) target at entry and whenever set; -1 holds the depth at entry (ArduSub)"),
    ParamDef("DH_HEADING_DEG", -1.0, -1.0, 360.0, "deg",
             "heading held in depth-hold and stabilize, at entry and whenever set; -1 holds the heading at entry"),
    ParamDef("DH_SPEED_M_S", 0.0, 0.0, 5.0, "m/s",
             "surge speed held in depth-hold (0 = none; seed 001 7.2 runs its heading tests at 1 knot)"),
    ParamDef("SURF_DEPTH_M", 0.45, 0.0, 5.0, "m",
             "depth at which SURFACE mode counts the vehicle as surfaced "
             "(floating, the Arctic AUV's CG is 0.35 m down)"),
    ParamDef("WPNAV_CRAB_TC", 20.0, 0.0, 600.0, "s",
             "course control: time constant of the current estimate the crab angle comes from "
             "(0 = steer heading, no crab compensation)"),
]


@dataclass(frozen=True)
class Setpoints:
    """What guidance asks of the control layer this cycle (None = loop not controlled)."""

    depth_m: float | None = None
    heading_rad: float | None = None
    yaw_rate_ff_rad_s: float = 0.0                  # guidance's turn-rate feed-forward
    surge_speed_m_s: float | None = None            # closed-loop surge speed
    hold_ne_m: tuple[float, float] | None = None    # station keeping (overrides surge speed)
    surge_n: float = 0.0                            # open-loop force demands (MANUAL, failsafes)
    sway_n: float = 0.0
    cross_track_m: float = 0.0                      # guidance's cross-track error (+ right), for telemetry
    heave_n: float = 0.0                            # used when depth_m is None
    # The pilot's open-loop demand (surge, sway, heave, yaw) as shares of each axis's thrust, added on
    # the axes no loop closes (MANUAL all four; the holding modes those they do not hold).
    pilot_share: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    heading_ahead: tuple[float, float] | None = None  # (yaw_rad, yaw_rate_rad_s) predicted one thrust delay ahead
    # A moving station-keeping target (GUIDED trajectories): its velocity now (the damping's reference),
    # the velocity and acceleration the force feed-forward is for, and the depth rate.
    hold_velocity_ne_m_s: tuple[float, float] = (0.0, 0.0)
    hold_ff_velocity_ne_m_s: tuple[float, float] = (0.0, 0.0)
    hold_ff_accel_ne_m_s2: tuple[float, float] = (0.0, 0.0)
    depth_rate_m_s: float = 0.0
    # GUIDED's reference (position, velocity) for a trajectory law that flies it whole (coordination/trajectory.py)
    trajectory: TrajectoryReference | None = None


class ModeContext(Protocol):
    """What modes may know of the vehicle beyond the navigation state they are given."""

    @property
    def mission_store(self) -> MissionStore: ...

    @property
    def predictor(self) -> ManoeuvringPredictor | None: ...   # guidance's view one thrust delay ahead

    def to_ned(self, lat_deg: float, lon_deg: float) -> tuple[float, float]: ...

    def to_geo(self, north_m: float, east_m: float) -> tuple[float, float]: ...

    def position_ok(self) -> bool: ...

    @property
    def sticks(self) -> Sticks: ...                            # the pilot's input this cycle (neutral if none)

    def bottom_range(self): ...                                # the newest RangeReading, or None

    # ``ice``: coordination/ice.IceState when the vehicle has one (the ICE_RETURN mode, the SURFACE redirect)


# What a mode's loops control: body axes (X Y Z K M N indices) and depth, which a frame holds by heave
# thrust or by pitching with headway (control/layer.py); a frame that cannot control one cannot fly it.
SURGE, SWAY, YAW, DEPTH = 0, 1, 5, 6
AXIS_NAMES = {SURGE: "surge", SWAY: "sway", YAW: "yaw", DEPTH: "depth"}


def controllable(capability) -> frozenset:
    """What a frame with this per-axis capability (X Y Z K M N, vehicle.axis_capability) can control."""
    axes = {i for i, c in enumerate(capability) if c > 0.0}
    if capability[2] > 0.0 or depth_by_pitch(capability):
        axes.add(DEPTH)
    return frozenset(axes)


class Mode(ABC):
    number = -1
    name = "?"
    piloted = False
    needs_axes: frozenset = frozenset()
    needs_attitude = True
    needs_depth = False
    needs_position = False
    executor: MissionExecutor | None = None     # the modes that fly items have one

    def __init__(self, params, context: ModeContext | None):
        self.params = params
        self.context = context

    def enter(self, nav) -> list | None:
        """Start the mode from this navigation state: the events it caused, or None to refuse it."""
        return []

    @abstractmethod
    def run(self, nav) -> tuple[Setpoints, list]:
        """Set-points for this cycle, and the events it caused."""

    def exit(self) -> list:
        """Leave the mode (another one has started): the events that causes."""
        return []

    def target_ne_m(self) -> tuple[float, float] | None:
        """Where the mode is taking the vehicle, if anywhere (NAV_CONTROLLER_OUTPUT)."""
        return self.executor.target_ne_m() if self.executor is not None else None


class _Piloted(Mode):
    """A mode the pilot flies: the sticks, and the time since the last cycle (the modes have no clock)."""

    piloted = True                                  # FS_PILOT_INPUT watches the input in these modes

    def enter(self, nav) -> list | None:
        self._last_s = None if nav is None else nav.time_s
        return []

    def sticks(self) -> Sticks:
        return NEUTRAL if self.context is None else self.context.sticks

    def step_s(self, nav) -> float:
        dt = 0.0 if self._last_s is None else min(max(nav.time_s - self._last_s, 0.0), 0.5)
        self._last_s = nav.time_s
        return dt

    def share(self, s: Sticks, x: bool = True, y: bool = True, z: bool = True, r: bool = True) -> tuple:
        g = self.params["PILOT_GAIN"]
        return (g * s.x if x else 0.0, g * s.y if y else 0.0, g * s.z if z else 0.0, g * s.r if r else 0.0)


class ManualMode(_Piloted):
    """Sticks straight to the thrusters through the allocation (ArduSub's MANUAL): no loop closed."""

    number, name, needs_attitude = MANUAL, "MANUAL", False

    def run(self, nav) -> tuple[Setpoints, list]:
        return Setpoints(pilot_share=self.share(self.sticks())), []


class _ScriptedTarget:
    """A parameter that scripts a set-point (seed 001's runs): a value >= 0 applies at entry and again
    whenever it is set; -1 leaves the set-point to the pilot."""

    def __init__(self, params, name: str):
        self.params, self.name = params, name
        self._seen = None

    def at_entry(self) -> float | None:
        self._seen = value = self.params[self.name]
        return value if value >= 0 else None

    def newly_set(self) -> float | None:
        value = self.params[self.name]
        if value == self._seen:
            return None
        self._seen = value
        return value if value >= 0 else None


class _HeadingHoldMode(_Piloted):
    """Hold a heading; the yaw stick turns at up to PILOT_YAW_RATE and the heading at release is held.
    DH_HEADING_DEG >= 0 is the heading at entry and whenever it is set."""

    def __init__(self, params, context: ModeContext | None):
        super().__init__(params, context)
        self._heading_param = _ScriptedTarget(params, "DH_HEADING_DEG")

    def enter(self, nav) -> list | None:
        super().enter(nav)
        h = self._heading_param.at_entry()
        self._heading_rad = nav.yaw_rad if h is None else math.radians(h)
        return []

    def heading(self, nav, r_stick: float) -> tuple[float, float]:
        """(heading set-point, yaw-rate feed-forward) for this cycle."""
        h = self._heading_param.newly_set()
        if h is not None:
            self._heading_rad = math.radians(h)
        if r_stick == 0.0:
            return self._heading_rad, 0.0
        # A rate demand: the set-point follows the vehicle and the loop's damping acts on rate - rate_d.
        self._heading_rad = wrap_pi(nav.yaw_rad)
        return self._heading_rad, r_stick * math.radians(self.params["PILOT_YAW_RATE"])


class StabilizeMode(_HeadingHoldMode):
    number, name = STABILIZE, "STABILIZE"
    needs_axes = frozenset({YAW})

    def run(self, nav) -> tuple[Setpoints, list]:
        s = self.sticks()
        self.step_s(nav)
        heading, rate = self.heading(nav, s.r)
        return Setpoints(heading_rad=heading, yaw_rate_ff_rad_s=rate, pilot_share=self.share(s, r=False)), []


class _DepthHoldMode(_HeadingHoldMode):
    """Hold a depth; the vertical stick moves it at up to PILOT_SPEED_Z and the depth at release is held."""

    def enter(self, nav) -> list | None:
        super().enter(nav)
        self._depth_m = nav.depth_m
        return []

    def set_depth(self, depth_m: float) -> None:
        """A new depth to hold (SET_POSITION_TARGET_GLOBAL_INT's altitude in ALT_HOLD, as ArduSub)."""
        self._depth_m = depth_m

    def depth(self, nav, z_stick: float, dt: float) -> tuple[float, float]:
        """(depth set-point, its rate) for this cycle."""
        rate = -z_stick * self.params["PILOT_SPEED_Z"]         # stick up: shallower
        self._depth_m = min(max(self._depth_m + rate * dt, 0.0), self.params["MIS_MAX_DEPTH"])
        return self._depth_m, rate


class DepthHoldMode(_DepthHoldMode):
    number, name, needs_depth = ALT_HOLD, "ALT_HOLD", True
    needs_axes = frozenset({DEPTH, YAW})

    def __init__(self, params, context: ModeContext | None):
        super().__init__(params, context)
        self._depth_param = _ScriptedTarget(params, "DH_DEPTH_M")

    def enter(self, nav) -> list | None:
        super().enter(nav)
        d = self._depth_param.at_entry()
        if d is not None:
            self._depth_m = d
        return []

    def run(self, nav) -> tuple[Setpoints, list]:
        d = self._depth_param.newly_set()
        if d is not None:
            self._depth_m = d
        s = self.sticks()
        depth, depth_rate = self.depth(nav, s.z, self.step_s(nav))
        heading, rate = self.heading(nav, s.r)
        speed = self.params["DH_SPEED_M_S"]
        return Setpoints(depth_m=depth, depth_rate_m_s=depth_rate, heading_rad=heading, yaw_rate_ff_rad_s=rate,
                         surge_speed_m_s=speed if speed > 0 and s.x == 0.0 else None,
                         pilot_share=self.share(s, z=False, r=False)), []


class SurftrakMode(_HeadingHoldMode):
    """ALT_HOLD over the bottom (ArduSub's SURFTRAK): hold a height above the seabed from the DVL's range
    (guidance/terrain.py), SURFTRAK_HGT_M or, when 0, the height at entry; heading and speed as ALT_HOLD.
    Without a range it holds the depth it has (and says so); the height comes when the range does."""

    number, name, needs_depth = SURFTRAK, "SURFTRAK", True
    needs_axes = frozenset({DEPTH, YAW})

    def __init__(self, params, context: ModeContext | None):
        super().__init__(params, context)
        self.height = HeightHold(params)

    def enter(self, nav) -> list | None:
        super().enter(nav)
        self.height.reset()
        reading = self.context.bottom_range() if self.context is not None else None
        self._entry_height_m = reading.range_m if self.height.valid(nav.time_s, reading) else None
        return []

    def target_height_m(self, reading) -> float | None:
        h = self.params["SURFTRAK_HGT_M"]
        if h > 0:
            return h
        if self._entry_height_m is None and reading is not None:
            self._entry_height_m = reading.range_m          # the first range after entry
        return self._entry_height_m

    def run(self, nav) -> tuple[Setpoints, list]:
        reading = self.context.bottom_range() if self.context is not None else None
        valid = self.height.valid(nav.time_s, reading)
        target = self.target_height_m(reading if valid else None)
        sp, events = self.height.update(nav.time_s, nav.depth_m, reading if target is not None else None,
                                        target if target is not None else 0.0)
        s = self.sticks()
        self.step_s(nav)
        heading, rate = self.heading(nav, s.r)
        speed = self.params["DH_SPEED_M_S"]
        return Setpoints(depth_m=sp.depth_m, depth_rate_m_s=sp.depth_rate_m_s, heading_rad=heading,
                         yaw_rate_ff_rad_s=rate, surge_speed_m_s=speed if speed > 0 and s.x == 0.0 else None,
                         pilot_share=self.share(s, z=False, r=False)), events


class SurfaceMode(Mode):
    """Rise to the surface under control, then let positive buoyancy hold it there."""

    number, name, needs_depth = SURFACE, "SURFACE", True
    needs_axes = frozenset({DEPTH, YAW})

    def enter(self, nav) -> list | None:
        self._entry_heading_rad = nav.yaw_rad
        return []

    def run(self, nav) -> tuple[Setpoints, list]:
        if nav.depth_m <= self.params["SURF_DEPTH_M"]:
            return Setpoints(heading_rad=self._entry_heading_rad), []
        return Setpoints(depth_m=0.0, heading_rad=self._entry_heading_rad), []


_COURSE_MIN_SPEED_M_S = 0.15     # below this the course over the ground is noise


def nav_input(nav, ahead: HorizontalState | None = None, ahead_s: float = 0.0,
              height_m: float | None = None) -> NavInput:
    """What guidance sees: the navigation state, or its horizontal part as predicted ``ahead``;
    ``height_m`` above the bottom when the range is known."""
    if ahead is not None:
        course = ahead.course_rad if ahead.speed_m_s >= _COURSE_MIN_SPEED_M_S else None
        return NavInput(nav.time_s, ahead.north_m, ahead.east_m, nav.depth_m, ahead.yaw_rad, ahead.speed_m_s, course,
                        ahead_s, height_m)
    n, e, _ = nav.position_ned_m
    u, v, _ = nav.velocity_body_m_s
    vn, ve, _ = nav.velocity_ned_m_s
    course = math.atan2(ve, vn) if math.hypot(vn, ve) >= _COURSE_MIN_SPEED_M_S else None
    return NavInput(nav.time_s, n, e, nav.depth_m, nav.yaw_rad, math.hypot(u, v), course, height_m=height_m)


def horizontal_state(nav) -> HorizontalState:
    n, e, _ = nav.position_ned_m
    u, v, _ = nav.velocity_body_m_s
    return HorizontalState(n, e, nav.yaw_rad, u, v, nav.body_rate_rad_s[2])


def from_guidance(sp) -> Setpoints:
    """The guidance executor's set-point as control-layer set-points."""
    if sp.hold_ne_m is not None:
        return Setpoints(depth_m=sp.depth_m, heading_rad=sp.heading_rad, hold_ne_m=sp.hold_ne_m)
    return Setpoints(depth_m=sp.depth_m, heading_rad=sp.heading_rad, yaw_rate_ff_rad_s=sp.yaw_rate_rad_s,
                     surge_speed_m_s=sp.surge_speed_m_s, cross_track_m=sp.cross_track_m)


class PosHoldMode(_DepthHoldMode):
    """Hold position, depth and heading where the mode was entered (lateral thrusters too); the
    sticks move the held position (PILOT_SPEED_XY, in the body's axes), depth and heading."""

    number, name, needs_depth, needs_position = POSHOLD, "POSHOLD", True, True
    needs_axes = frozenset({SURGE, SWAY, DEPTH, YAW})

    def enter(self, nav) -> list | None:
        super().enter(nav)
        self._heading_rad = nav.yaw_rad            # the hold is where the vehicle is, whatever DH_HEADING_DEG says
        self._at = nav.position_ned_m[:2] if self.context is None or self.context.position_ok() else None
        return []

    def run(self, nav) -> tuple[Setpoints, list]:
        s = self.sticks()
        dt = self.step_s(nav)
        depth, depth_rate = self.depth(nav, s.z, dt)
        heading, rate = self.heading(nav, s.r)
        if self._at is None:
            # Without a position (a failsafe hold before any origin): depth and heading, the sticks open loop.
            return Setpoints(depth_m=depth, depth_rate_m_s=depth_rate, heading_rad=heading, yaw_rate_ff_rad_s=rate,
                             pilot_share=self.share(s, z=False, r=False)), []
        speed = self.params["PILOT_SPEED_XY"]
        c, sn = math.cos(nav.yaw_rad), math.sin(nav.yaw_rad)
        vn, ve = speed * (c * s.x - sn * s.y), speed * (sn * s.x + c * s.y)
        self._at = (self._at[0] + vn * dt, self._at[1] + ve * dt)
        return Setpoints(depth_m=depth, depth_rate_m_s=depth_rate, heading_rad=heading, yaw_rate_ff_rad_s=rate,
                         hold_ne_m=self._at, hold_velocity_ne_m_s=(vn, ve)), []


class CrabCompensation:
    """Steer the course, not the heading (Fossen 2011 sec. 10.3.2: psi_d = chi_d - beta).

    Guidance asks for a course over the ground; in a current the vehicle must point upstream of
    it. The crab angle comes from an estimate of the current in NED, not from the sideslip seen
    in the body: a vehicle moving through the water along its own x axis has all of its sway
    over the ground from the current, so each DVL-aided velocity gives one component of the
    current, v_ground . n_psi = c . n_psi (n_psi the body's y axis in NED), and the heading's
    turns make both components observable. The estimate is low-passed with WPNAV_CRAB_TC along
    n_psi. The heading that cancels it on course chi, moving at U through the water, is
    chi - asin(c . n_chi / U). Unlike a filtered sideslip, this does not flip sign when the
    vehicle turns onto the next lane, and it is a function of the course alone, so the heading
    loop does not chase its own sideslip.
    """

    def __init__(self, params):
        self.params = params
        self.current_ne_m_s = [0.0, 0.0]
        self._last_s: float | None = None

    def reset(self) -> None:
        self._last_s = None                  # the current estimate is kept: the sea did not change

    def observe(self, nav, water_u_m_s: float | None = None) -> None:
        """Update the current estimate from this cycle's navigation state.

        ``water_u_m_s``: the surge through the water, if known (a model speed log,
        ``ManoeuvringPredictor.water_velocity``): the current along the hull is then seen too.
        """
        tc = self.params["WPNAV_CRAB_TC"]
        dt = 0.0 if self._last_s is None else max(0.0, nav.time_s - self._last_s)
        self._last_s = nav.time_s
        if tc <= 0.0:
            return
        vn, ve, _ = nav.velocity_ned_m_s
        c = self.current_ne_m_s
        u = nav.velocity_body_m_s[0]
        cos_psi, sin_psi = math.cos(nav.yaw_rad), math.sin(nav.yaw_rad)
        if u > 0.15 and dt > 0.0:                          # under way: the sway over ground is the current's
            # body y axis in NED: (-sin psi, cos psi)
            innovation = (ve - c[1]) * cos_psi - (vn - c[0]) * sin_psi
            k = 1.0 - math.exp(-dt / tc)
            c[0] -= k * innovation * sin_psi
            c[1] += k * innovation * cos_psi
            if water_u_m_s is not None:                    # body x axis in NED: (cos psi, sin psi)
                along = (vn - c[0]) * cos_psi + (ve - c[1]) * sin_psi - water_u_m_s
                c[0] += k * along * cos_psi
                c[1] += k * along * sin_psi

    def heading(self, course_rad: float, nav) -> float:
        """The heading that makes good ``course_rad`` over the ground in the estimated current."""
        if self.params["WPNAV_CRAB_TC"] <= 0.0:
            return course_rad
        c = self.current_ne_m_s
        u = nav.velocity_body_m_s[0]
        cos_psi, sin_psi = math.cos(nav.yaw_rad), math.sin(nav.yaw_rad)
        # Through-water speed along the body: ground surge minus the current's share of it.
        u_water = max(u - (c[0] * cos_psi + c[1] * sin_psi), 0.2)
        across = -c[0] * math.sin(course_rad) + c[1] * math.cos(course_rad)
        return course_rad - math.asin(max(-0.9, min(0.9, across / u_water)))


class AutoMode(Mode):
    """Fly the stored mission (guidance/executor.py); its events go to the shell."""

    number, name, needs_depth, needs_position = AUTO, "AUTO", True, True
    needs_axes = frozenset({SURGE, DEPTH, YAW})

    def __init__(self, params, context: ModeContext):
        super().__init__(params, context)
        self.executor = MissionExecutor(context.to_ned, params)
        self.crab = CrabCompensation(params)
        self.height = HeightHold(params)             # terrain-frame items: a height above the bottom
        self._loaded_version = -1

    def enter(self, nav) -> list | None:
        self.crab.reset()
        self.height.reset()
        store = self.context.mission_store
        if store.count <= store.first_seq:
            return None                                  # nothing to fly
        if store.version != self._loaded_version:
            self.executor.load(store.items)
            self._loaded_version = store.version
        return self.executor.start(nav_input(nav), store.current_seq)

    def set_current(self, seq: int, nav, reset: bool) -> list:
        return self.executor.set_current(seq, nav_input(nav), reset)

    def run(self, nav) -> tuple[Setpoints, list]:
        predictor = self.context.predictor
        ahead = None
        if predictor is not None and self.params["WPNAV_PRED"]:
            self.crab.observe(nav, predictor.water_velocity(nav.time_s, nav.body_rate_rad_s[2])[0])
            ahead = predictor.predict(nav.time_s, horizontal_state(nav), self.crab.current_ne_m_s)
        else:
            self.crab.observe(nav)
        reading = self.context.bottom_range()
        height = reading.range_m if self.height.valid(nav.time_s, reading) else None
        sp, events = self.executor.update(nav_input(nav, ahead, predictor.delay_s if ahead else 0.0, height))
        out = from_guidance(sp)
        if sp.height_m is not None:                  # a terrain-frame leg: the depth that holds the height
            hs, said = self.height.update(nav.time_s, nav.depth_m, reading, sp.height_m)
            out = replace(out, depth_m=hs.depth_m, depth_rate_m_s=hs.depth_rate_m_s)
            events = [*events, *said]
        else:
            self.height.reset()
        if out.hold_ne_m is None:
            out = replace(out, heading_rad=self.crab.heading(out.heading_rad, nav),
                          heading_ahead=None if ahead is None else (ahead.yaw_rad, ahead.r_rad_s))
        return out, events


class GuidedMode(Mode):
    """Go to the last GUIDED destination and hold there (with none yet, hold where entered); or track a
    stream of set-points with velocity and acceleration, holding where it stopped when it is lost
    (guidance/offboard.py)."""

    number, name, needs_depth, needs_position = GUIDED, "GUIDED", True, True

    def __init__(self, params, context: ModeContext):
        super().__init__(params, context)
        self.executor = MissionExecutor(context.to_ned, params)
        self.stream = SetpointStream(params, context.predictor.delay_s if context.predictor is not None else 0.0)
        self.target = None                    # (lat_deg, lon_deg, depth_m)
        # The shell's: True while a trajectory law (TRJ_LAW) flies GUIDED's references on this frame; then
        # without a stream the target is held by that law (a reference standing still), not by station keeping.
        self.trajectory_law = lambda: False
        self._held: TrajectoryReference | None = None

    @property
    def needs_axes(self) -> frozenset:
        if self.trajectory_law():
            return frozenset({SURGE, DEPTH, YAW})
        return frozenset({SURGE, SWAY, DEPTH, YAW})   # station keeping and set-point streams use sway

    def enter(self, nav) -> list | None:
        lat, lon = self.context.to_geo(*nav.position_ned_m[:2])
        self._go(nav, (lat, lon, nav.depth_m))
        return []

    def set_target(self, nav, lat_deg: float, lon_deg: float, depth_m: float) -> None:
        self._go(nav, (lat_deg, lon_deg, depth_m))

    def set_trajectory(self, nav, sp: TrajectorySetpoint) -> None:
        """A streamed set-point (not a destination): track it from now on."""
        n, e, _ = nav.position_ned_m
        self.stream.accept(sp, nav.time_s, (n, e), nav.depth_m, nav.yaw_rad)

    def _go(self, nav, target) -> None:
        self.stream.stop()
        self.target = target
        lat, lon, depth = target
        n, e = self.context.to_ned(lat, lon)
        self._held = TrajectoryReference((n, e), depth, (0.0, 0.0), 0.0, (0.0, 0.0), nav.yaw_rad, 0.0)
        self.executor.load([MissionItem(seq=0, frame=3, command=NAV_LOITER_UNLIM, x=lat, y=lon, z=-depth)])
        self.executor.start(nav_input(nav))          # a GUIDED target is not a mission item: no events

    def run(self, nav) -> tuple[Setpoints, list]:
        if self.stream.active:
            return self._track(nav)
        if self.trajectory_law():
            held = self._held
            return Setpoints(depth_m=held.depth_m, heading_rad=held.heading_rad, trajectory=held), []
        sp, _ = self.executor.update(nav_input(nav))
        return from_guidance(sp), []

    def _track(self, nav) -> tuple[Setpoints, list]:
        ref, events = self.stream.sample(nav.time_s)
        # The horizontal thrust acts one thrust delay late (3 s on the Arctic AUV): the force
        # feed-forward is the one the reference will need then.
        predictor = self.context.predictor
        ahead = self.stream.ahead(nav.time_s, predictor.delay_s) if predictor is not None else ref
        return Setpoints(depth_m=ref.depth_m, heading_rad=ref.heading_rad, yaw_rate_ff_rad_s=ref.yaw_rate_rad_s,
                         hold_ne_m=ref.ne_m, hold_velocity_ne_m_s=ref.velocity_ne_m_s,
                         hold_ff_velocity_ne_m_s=ahead.velocity_ne_m_s, hold_ff_accel_ne_m_s2=ahead.accel_ne_m_s2,
                         depth_rate_m_s=ref.depth_rate_m_s, trajectory=ref), events

    def target_ne_m(self) -> tuple[float, float] | None:
        return self.stream.target_ne_m() or self.executor.target_ne_m()


MODE_CLASSES = (ManualMode, StabilizeMode, DepthHoldMode, SurftrakMode, SurfaceMode, PosHoldMode, AutoMode,
                GuidedMode)


class ModeManager:
    """Owns the mode and the armed state, and the outbox of what the modes caused.

    Two queues, drained by the shell each cycle whatever the mode is then: the modes' guidance
    events (``take_guidance_events``) and human-readable changes for STATUSTEXT (``take_texts``).
    """

    def __init__(self, params, context: ModeContext | None = None, mode_classes=MODE_CLASSES,
                 initial: int = MANUAL, axes: frozenset | None = None):
        self.modes = {cls.number: cls(params, context) for cls in mode_classes}
        self.context = context
        self.axes = axes                  # what the frame can control (``controllable``); None: not checked
        self.mode = self.modes[initial]
        self.armed = False
        self._guidance_events: list = []
        self._texts: list[str] = []

    def names(self) -> dict[int, str]:
        return {n: m.name for n, m in self.modes.items()}

    def take_guidance_events(self) -> list:
        out, self._guidance_events = self._guidance_events, []
        return out

    def take_texts(self) -> list[str]:
        out, self._texts = self._texts, []
        return out

    def _switch(self, mode: Mode, events: list, text: str) -> None:
        """``mode`` has accepted entry with ``events``: it replaces the current one."""
        if mode is not self.mode:
            self._guidance_events.extend(self.mode.exit())
            self._texts.append(text)
        self._guidance_events.extend(events)
        self.mode = mode

    def missing_axes(self, mode: Mode) -> list[str]:
        """What ``mode`` needs to control that the frame cannot."""
        return [] if self.axes is None else [AXIS_NAMES[a] for a in sorted(mode.needs_axes - self.axes)]

    def failsafe_hold(self, nav) -> bool:
        """Hold here (position if known, else depth and heading): a failsafe's HOLD action."""
        mode = self.modes[POSHOLD]
        events = None if nav is None or self.missing_axes(mode) else mode.enter(nav)
        if events is None:
            return False
        self._switch(mode, events, "Mode POSHOLD (failsafe)")
        return True

    def failsafe(self, response: Action, nav, position_ok: bool) -> bool:
        """Apply a failsafe response to an armed vehicle: HOLD, else SURFACE, else cut thrust (disarm,
        float up on the positive buoyancy). True when thrust was cut."""
        if not self.armed:
            return False
        if response == Action.ICE_RETURN:
            if self.mode.number == ICE_RETURN:
                return False                          # already on the way back
            if self._under_ice(nav):
                ok, _ = self.set_mode(ICE_RETURN, nav, nav is not None, position_ok)
                # cannot return (no position, no such mode): hold where it is, never up
                if ok or self.failsafe_hold(nav) or self.set_mode(ALT_HOLD, nav, nav is not None)[0]:
                    return False
            response = Action.SURFACE                 # open water above: surface as usual
        if response == Action.HOLD and self.failsafe_hold(nav):
            return False
        if response in (Action.HOLD, Action.SURFACE):
            ok, _ = self.set_mode(SURFACE, nav, nav is not None, position_ok)
            if ok:
                return False
            response = Action.CUT_THRUST              # cannot hold or surface under control: float up
        if response == Action.CUT_THRUST:
            self.disarm()
            return True
        return False

    def _under_ice(self, nav) -> bool:
        ice = getattr(self.context, "ice", None)
        return ice is not None and nav is not None and ice.under_ice(nav.time_s)

    def set_mode(self, number: int, nav, nav_ok: bool, position_ok: bool = True) -> tuple[bool, str]:
        if number == SURFACE and ICE_RETURN in self.modes and self._under_ice(nav):
            number = ICE_RETURN                       # never straight up into the ice
            self._texts.append("Under ice: SURFACE becomes ICE_RETURN")
        mode = self.modes.get(number)
        if mode is None:
            return False, f"mode {number} is not supported"
        missing = self.missing_axes(mode)
        if missing:
            return False, f"{mode.name} needs {' and '.join(missing)} control: this vehicle has none"
        if (mode.needs_attitude or mode.needs_depth) and not nav_ok:
            return False, f"{mode.name} needs a navigation solution"
        if mode.needs_position and not position_ok:
            return False, f"{mode.name} needs a position (no origin yet)"
        events = mode.enter(nav)
        if events is None:
            return False, f"{mode.name} refused to start"
        self._switch(mode, events, f"Mode {mode.name}")
        return True, ""

    def set_current(self, seq: int, nav, reset: bool) -> None:
        """A new current mission item (DO_SET_MISSION_CURRENT): AUTO, if flying, goes there now."""
        if self.mode.number == AUTO and nav is not None:
            self._guidance_events.extend(self.mode.set_current(seq, nav, reset))

    def set_mission_speed(self, speed_m_s: float) -> None:
        """DO_CHANGE_SPEED outside a mission item: every executor's surge speed from now on."""
        for mode in self.modes.values():
            if mode.executor is not None:
                mode.executor.set_speed(speed_m_s)

    def arm(self, nav_ok: bool) -> tuple[bool, str]:
        if self.armed:
            return True, ""
        if not nav_ok:
            return False, "PreArm: navigation not ready"
        self.armed = True
        self._texts.append("Armed")
        return True, ""

    def disarm(self) -> None:
        if self.armed:
            self.armed = False
            self._texts.append("Disarmed")

    def run(self, nav) -> Setpoints:
        setpoints, events = self.mode.run(nav)
        self._guidance_events.extend(events)
        return setpoints
