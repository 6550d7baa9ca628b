"""The sea the vehicle is in: one place for density, gravity, the bottom and the rest.

The water current lives in ``sitl.sea`` (it changes with time); this object
holds what is constant over a run.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .bathymetry import GridBottom, SlopedBottom
from .ice import IceCanopy


@dataclass
class Environment:
    water_density_kg_m3: float = 1025.0        # sea water at ~10 degC, 35 PSU (UNESCO EOS-80 ~1025-1027)
    gravity_m_s2: float = 9.80665              # standard gravity
    surface_pressure_pa: float = 101325.0      # standard atmosphere
    seafloor_depth_m: float = 60.0             # the bottom's mean depth, metres below the surface
    # Its relief about that mean (sitl/bathymetry.py): sloped and rippled unless a grid is loaded.
    bottom: SlopedBottom | GridBottom = field(default_factory=SlopedBottom)
    water_temperature_c: float = 4.0
    ice: IceCanopy | None = None               # the ice canopy (sitl/ice.py, --ice); None: open sea
    # Earth magnetic field in NED, gauss (a mid-latitude field; declination 0).
    magnetic_field_ned_gauss: np.ndarray = field(default_factory=lambda: np.array([0.20, 0.0, 0.45]))
    # Initial water current in the earth frame, m/s (sitl.sea.Sea takes it from here).
    current_ned_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # Geodetic origin of the local NED frame (Trondheimsfjord).
    origin_lat_deg: float = 63.44
    origin_lon_deg: float = 10.40

    def bottom_depth_m(self, north_m: float, east_m: float) -> float:
        """Depth of the seabed under a point of the local NED frame."""
        return self.seafloor_depth_m + self.bottom.relief_m(north_m, east_m)

    def ice_draft_m(self, north_m: float, east_m: float) -> float:
        """The ice's draft over a point (0 in open water or with no ice)."""
        return 0.0 if self.ice is None else self.ice.draft_m(north_m, east_m)

    def pressure_pa(self, depth_m: float) -> float:
        """Absolute pressure at a depth (hydrostatic, constant density); above the surface, the air's."""
        return self.surface_pressure_pa + self.water_density_kg_m3 * self.gravity_m_s2 * max(depth_m, 0.0)
