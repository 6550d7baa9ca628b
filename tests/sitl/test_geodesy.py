"""One earth model each side: sitl's (sitl/geodesy.py) against the autopilot's (navigation/geodesy.py)."""

import itertools

import pytest

from autopilot.guidance.geo import LocalFrame
from autopilot.navigation.geodesy import GeoOrigin, geodetic_to_ned, ned_to_geodetic
from sitl.geodesy import Geodesy


@pytest.mark.parametrize("lat0,lon0", [(63.44, 10.40), (0.0, -179.99), (-45.0, 170.0), (78.2, 15.6)])
def test_sitl_and_autopilot_agree_to_a_millimetre_over_10_km(lat0, lon0):
    sitl, origin = Geodesy(lat0, lon0), GeoOrigin(lat0, lon0)
    for n, e in itertools.product((-10_000.0, -3_300.0, 0.0, 0.25, 4_700.0, 10_000.0), repeat=2):
        lat, lon = sitl.lat_lon_deg(n, e)
        north, east, _ = geodetic_to_ned(origin, lat, lon)
        assert abs(north - n) < 1e-3 and abs(east - e) < 1e-3, (n, e, north, east)


def test_the_earth_is_not_a_sphere():
    """At 63 deg a sphere of the equatorial radius puts 10 km north 12 m away from WGS-84."""
    lat, _ = Geodesy(63.44, 10.4).lat_lon_deg(10_000.0, 0.0)
    sphere_lat = 63.44 + 10_000.0 / 6378137.0 * 57.29577951308232
    assert abs(lat - sphere_lat) * 111_000 > 10.0


def test_guidance_frame_is_the_navigations_model():
    f, o = LocalFrame(63.44, 10.4), GeoOrigin(63.44, 10.4)
    assert f.to_ned(63.45, 10.43) == geodetic_to_ned(o, 63.45, 10.43)[:2]
    assert f.to_geo(120.0, -80.0) == ned_to_geodetic(o, 120.0, -80.0)[:2]
