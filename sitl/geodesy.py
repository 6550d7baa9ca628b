"""sitl's earth model: the plant's flat NED frame placed on the WGS-84 ellipsoid.

The plant integrates in a local NED frame at ``Environment.origin_*``
(Fossen's flat-earth navigation). Its latitude and longitude (GPS and ground
truth) scale north and east by the WGS-84 meridian and prime-vertical radii
of curvature at the origin's latitude: the model the autopilot's navigation
and guidance use (autopilot/navigation/geodesy.py; sitl may not import it),
so a metre in sitl's NED is a metre in the autopilot's and the judges'.
tests/sitl/test_geodesy.py checks the two against each other to a millimetre over
10 km.
"""

from __future__ import annotations

import math

WGS84_A_M = 6378137.0                 # semi-major axis
WGS84_F = 1.0 / 298.257223563         # flattening
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared


class Geodesy:
    """NED offsets from the origin -> (lat_deg, lon_deg), with the radii computed once."""

    def __init__(self, origin_lat_deg: float, origin_lon_deg: float):
        self.origin_lat_deg = float(origin_lat_deg)
        self.origin_lon_deg = float(origin_lon_deg)
        s = math.sin(math.radians(self.origin_lat_deg))
        w = 1.0 - WGS84_E2 * s * s
        self.r_meridian_m = WGS84_A_M * (1.0 - WGS84_E2) / (w * math.sqrt(w))
        self.r_east_m = WGS84_A_M / math.sqrt(w) * math.cos(math.radians(self.origin_lat_deg))

    def lat_lon_deg(self, north_m: float, east_m: float) -> tuple[float, float]:
        lat = self.origin_lat_deg + math.degrees(north_m / self.r_meridian_m)
        lon = self.origin_lon_deg + math.degrees(east_m / self.r_east_m)
        return lat, (lon + 180.0) % 360.0 - 180.0
