"""The range to the bottom (the DVL's DISTANCE_SENSOR, orientation down) as navigation keeps it.

Each valid sample is stamped with its time and the depth the vehicle was at, so guidance knows
the bottom's depth (depth + range) and how old the range is. A sample outside the sensor's
own band, or not finite, is not a range (MAVLink's UINT16_MAX "unknown", beyond the maximum);
closer than the minimum, the sensor reports its minimum: kept, as "at most that close".
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class RangeReading:
    time_s: float
    height_m: float                 # range to the bottom, vertical
    bottom_depth_m: float           # depth at the sample + the range


class BottomRange:
    def __init__(self) -> None:
        self.reading: RangeReading | None = None
        self.refused = 0            # samples that were not a range

    def update(self, time_s: float, range_m: float, depth_m: float, max_m: float = math.inf) -> bool:
        """One DISTANCE_SENSOR sample; True when it was a range."""
        if not (math.isfinite(range_m) and math.isfinite(depth_m) and 0.0 <= range_m <= max_m):
            self.refused += 1
            return False
        self.reading = RangeReading(time_s, range_m, depth_m + range_m)
        return True
