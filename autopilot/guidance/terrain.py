"""Height above the seabed: the depth set-point that holds a height over the bottom the range sees.

The DVL's range (DISTANCE_SENSOR, orientation down; navigation/rangefinder.py) plus the depth it
was taken at gives the bottom's depth under the vehicle. An alpha-beta tracker on those samples
(a constant-rate bottom between pings, as the vehicle moves over a slope) gives the bottom and
its rate now; the depth set-point is bottom - height, moving at the bottom's rate (the depth
loop's damping reference, so a sloping bottom is followed without lag from the damping).
The tracker (``BoundaryTracker``) and the staleness rule (``range_valid``) are the ones the ice
above uses too (coordination/ice.py, the upward sonar's range to the ice's underside).

Safety, in this order:
- the height asked for is never below SURFTRAK_MIN_M, and the set-point is never deeper than
  the newest raw bottom sample minus SURFTRAK_MIN_M (the tracker may lag a rising bottom);
- a range older than SURFTRAK_TMO_S is lost: the set-point becomes the depth the vehicle is at
  then, held (never a dive on a stale range), and the mode says so; when the range comes
  back the tracker starts afresh from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.params import ParamDef

PARAMS = [
    ParamDef("SURFTRAK_HGT_M", 0.0, 0.0, 100.0, "m",
             "height above the bottom SURFTRAK holds (0: the height at entry, as ArduSub)"),
    ParamDef("SURFTRAK_MIN_M", 1.0, 0.3, 50.0, "m",
             "never commanded closer to the bottom than this (height hold, terrain-frame items)"),
    ParamDef("SURFTRAK_TMO_S", 1.0, 0.1, 10.0, "s",
             "range older than this is lost: the depth at that moment is held"),
]

# alpha-beta gains per range sample (about 4 Hz from the DVL): the bottom follows a new level
# within a few pings and its rate within a few seconds; the rate smooths the range noise.
_ALPHA = 0.5
_BETA = 0.08


@dataclass(frozen=True)
class RangeLost:
    depth_m: float

    @property
    def text(self) -> str:
        return f"Range lost: holding depth {self.depth_m:.1f} m"


@dataclass(frozen=True)
class RangeRestored:
    height_m: float

    @property
    def text(self) -> str:
        return f"Range restored: {self.height_m:.1f} m above the bottom"


@dataclass(frozen=True)
class HeightSetpoint:
    depth_m: float
    depth_rate_m_s: float


def range_valid(time_s: float, reading, timeout_s: float) -> bool:
    """A reading recent enough to fly on."""
    return (reading is not None and math.isfinite(reading.range_m)
            and 0.0 <= time_s - reading.time_s <= timeout_s)


class BoundaryTracker:
    """The alpha-beta tracker of a boundary's depth (the bottom, the ice's underside) from range samples."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.sample_s: float | None = None       # the range sample the tracker last took (None: start afresh)
        self.depth_m = math.nan
        self.rate_m_s = 0.0
        self.raw_m = math.nan                    # the newest sample's boundary depth

    def take(self, reading) -> None:
        if reading.time_s == self.sample_s:
            return
        z = reading.boundary_depth_m
        self.raw_m = z
        if self.sample_s is None:
            self.depth_m, self.rate_m_s = z, 0.0
        else:
            dt = reading.time_s - self.sample_s
            predicted = self.depth_m + self.rate_m_s * dt
            residual = z - predicted
            self.depth_m = predicted + _ALPHA * residual
            self.rate_m_s += _BETA * residual / max(dt, 1e-3)
        self.sample_s = reading.time_s

    def now_m(self, time_s: float) -> float:
        return self.depth_m + self.rate_m_s * (time_s - self.sample_s)


class HeightHold:
    """``update(time_s, depth_m, reading, height_m) -> (HeightSetpoint, events)``; reading is the
    newest RangeReading (or None) from navigation."""

    def __init__(self, params):
        self.params = params
        self.bottom = BoundaryTracker()
        self.reset()

    def reset(self) -> None:
        self.bottom.reset()
        self._held_depth_m: float | None = None  # set while the range is lost
        self._tracking: bool | None = None       # None until the first update

    def valid(self, time_s: float, reading) -> bool:
        return range_valid(time_s, reading, self.params["SURFTRAK_TMO_S"])

    def update(self, time_s: float, depth_m: float, reading, height_m: float) -> tuple[HeightSetpoint, list]:
        events = []
        if not self.valid(time_s, reading):
            if self._held_depth_m is None:
                self._held_depth_m = depth_m
            if self._tracking is not False:
                events.append(RangeLost(self._held_depth_m))
            self._tracking = False
            self.bottom.reset()                   # a range coming back starts the tracker afresh
            return HeightSetpoint(self._held_depth_m, 0.0), events
        if self._tracking is False:
            events.append(RangeRestored(reading.range_m))
        self._tracking = True
        self._held_depth_m = None
        self.bottom.take(reading)
        min_m = self.params["SURFTRAK_MIN_M"]
        target_m = max(height_m, min_m)
        depth_sp = min(self.bottom.now_m(time_s) - target_m, self.bottom.raw_m - min_m)
        return HeightSetpoint(max(depth_sp, 0.0), self.bottom.rate_m_s), events
