"""A vertical range as navigation keeps it: the DVL's to the bottom (DISTANCE_SENSOR, orientation down)
or the upward sonar's to the ice's underside or the sea surface (orientation up).

Each valid sample is stamped with its time and the depth it was taken at, so guidance knows the
boundary's depth (the bottom: depth + range; the ice: depth - range) and how old the range is.
``offset_m`` is where the sensor sits below the depth reference (the upward sonar on top of the
hull: negative). A sample outside the sensor's own band, or not finite, is not a range (MAVLink's
UINT16_MAX "unknown", beyond the maximum); closer than the minimum, the sensor reports its
minimum: kept, as "at most that close".
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class RangeReading:
    time_s: float
    range_m: float                  # vertical range from the sensor to the boundary
    boundary_depth_m: float         # the bottom's (or the ice's underside's) depth


class VerticalRange:
    def __init__(self, looking_up: bool = False, offset_m: float = 0.0) -> None:
        self.sign = -1.0 if looking_up else 1.0
        self.offset_m = offset_m
        self.reading: RangeReading | None = None
        self.refused = 0            # samples that were not a range

    def update(self, time_s: float, range_m: float, depth_m: float, max_m: float = math.inf) -> bool:
        """One DISTANCE_SENSOR sample; True when it was a range."""
        if not (math.isfinite(range_m) and math.isfinite(depth_m) and 0.0 <= range_m <= max_m):
            self.refused += 1
            return False
        self.reading = RangeReading(time_s, range_m, depth_m + self.offset_m + self.sign * range_m)
        return True
