"""Local NED <-> geodetic conversion around an origin (flat-earth approximation).

An AUV survey spans a few kilometres, so the tangent plane at the origin is
enough: north = dlat * R_M, east = dlon * R_N * cos(lat0), with the WGS-84
meridian (R_M) and prime-vertical (R_N) radii of curvature at the origin
latitude. The main error is the change of cos(lat) away from the origin:
about east_m * (north_m / R) * tan(lat0), i.e. 0.16 m for a point 1 km north
and 1 km east of an origin at 45 deg latitude (0.6 m at 2 km x 2 km) - below
GPS accuracy at the surface for a survey-sized area; beyond ~5 km pick a
new origin. The conversion pair is an exact inverse of itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

WGS84_A_M = 6378137.0                 # semi-major axis
WGS84_F = 1.0 / 298.257223563         # flattening
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared


@dataclass(frozen=True)
class GeoOrigin:
    """The geodetic point where local NED is (0, 0, 0) (altitude: sea surface)."""

    lat_deg: float
    lon_deg: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lat_deg) and -90.0 < self.lat_deg < 90.0):
            raise ValueError(f"origin latitude {self.lat_deg!r} deg must be finite and inside (-90, 90)")
        if not (math.isfinite(self.lon_deg) and -180.0 <= self.lon_deg <= 360.0):
            raise ValueError(f"origin longitude {self.lon_deg!r} deg must be finite and inside [-180, 360]")

    @property
    def radii_m(self) -> tuple[float, float]:
        """(R_M meridian, R_N prime vertical) radii of curvature at the origin latitude, m."""
        s = math.sin(math.radians(self.lat_deg))
        w = 1.0 - WGS84_E2 * s * s
        r_n = WGS84_A_M / math.sqrt(w)
        r_m = WGS84_A_M * (1.0 - WGS84_E2) / (w * math.sqrt(w))
        return r_m, r_n


def _wrap_deg(dlon_deg: float) -> float:
    return (dlon_deg + 180.0) % 360.0 - 180.0


def geodetic_to_ned(origin: GeoOrigin, lat_deg: float, lon_deg: float,
                    depth_m: float = 0.0) -> tuple[float, float, float]:
    """(north_m, east_m, down_m) of a geodetic point relative to ``origin`` (flat earth)."""
    r_m, r_n = origin.radii_m
    north = math.radians(lat_deg - origin.lat_deg) * r_m
    east = math.radians(_wrap_deg(lon_deg - origin.lon_deg)) * r_n * math.cos(math.radians(origin.lat_deg))
    return north, east, depth_m


def ned_to_geodetic(origin: GeoOrigin, north_m: float, east_m: float,
                    down_m: float = 0.0) -> tuple[float, float, float]:
    """(lat_deg, lon_deg, depth_m) of a local NED point; the exact inverse of geodetic_to_ned."""
    r_m, r_n = origin.radii_m
    lat = origin.lat_deg + math.degrees(north_m / r_m)
    lon = origin.lon_deg + math.degrees(east_m / (r_n * math.cos(math.radians(origin.lat_deg))))
    return lat, _wrap_deg(lon), down_m
