"""Local NED coordinates from latitude/longitude, flat earth around an origin.

A thin view of the navigation's earth model (autopilot/navigation/geodesy.py:
WGS-84 radii of curvature at the origin, Fossen 2011 section 2.4), so that
guidance, navigation and the judges share one implementation.
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.navigation.geodesy import GeoOrigin, geodetic_to_ned, ned_to_geodetic


@dataclass(frozen=True)
class LocalFrame:
    """A tangent plane at (origin_lat_deg, origin_lon_deg): north_m, east_m from lat/lon and back."""

    origin_lat_deg: float
    origin_lon_deg: float

    @property
    def _origin(self) -> GeoOrigin:
        return GeoOrigin(self.origin_lat_deg, self.origin_lon_deg)

    def to_ned(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(north_m, east_m) of a point; longitude differences are wrapped to +-180 degrees."""
        return geodetic_to_ned(self._origin, lat_deg, lon_deg)[:2]

    def to_geo(self, north_m: float, east_m: float) -> tuple[float, float]:
        """(lat_deg, lon_deg) of a local point; the inverse of ``to_ned``."""
        return ned_to_geodetic(self._origin, north_m, east_m)[:2]
