"""Local NED coordinates from latitude/longitude, flat earth around an origin.

Good to well under a metre over the few kilometres of an AUV mission: the
WGS-84 meridian and prime-vertical radii of curvature at the origin's
latitude scale degree differences to metres (Fossen 2011, section 2.4,
"flat-earth navigation"). Private to guidance: the navigation layer owns the
vehicle's own origin and may pass its converter to the executor instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3


@dataclass(frozen=True)
class LocalFrame:
    """A tangent plane at (origin_lat_deg, origin_lon_deg): north_m, east_m from lat/lon and back."""

    origin_lat_deg: float
    origin_lon_deg: float

    @property
    def _radii_m(self) -> tuple[float, float]:
        s = math.sin(math.radians(self.origin_lat_deg))
        w = 1.0 - WGS84_E2 * s * s
        r_meridian = WGS84_A_M * (1.0 - WGS84_E2) / w ** 1.5
        r_prime = WGS84_A_M / math.sqrt(w)
        return r_meridian, r_prime

    def to_ned(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(north_m, east_m) of a point; longitude differences are wrapped to +-180 degrees."""
        r_m, r_n = self._radii_m
        dlon = (lon_deg - self.origin_lon_deg + 180.0) % 360.0 - 180.0
        north = math.radians(lat_deg - self.origin_lat_deg) * r_m
        east = math.radians(dlon) * r_n * math.cos(math.radians(self.origin_lat_deg))
        return north, east

    def to_geo(self, north_m: float, east_m: float) -> tuple[float, float]:
        """(lat_deg, lon_deg) of a local point; the inverse of ``to_ned``."""
        r_m, r_n = self._radii_m
        lat = self.origin_lat_deg + math.degrees(north_m / r_m)
        lon = self.origin_lon_deg + math.degrees(east_m / (r_n * math.cos(math.radians(self.origin_lat_deg))))
        return lat, (lon + 180.0) % 360.0 - 180.0
