"""The sea the vehicle is in: one place for density, gravity and the rest."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Environment:
    water_density_kg_m3: float = 1025.0        # sea water at ~10 degC, 35 PSU
    gravity_m_s2: float = 9.80665
    surface_pressure_pa: float = 101325.0
    seafloor_depth_m: float = 60.0
    # Earth magnetic field in NED, gauss (a mid-latitude field; declination 0).
    magnetic_field_ned_gauss: np.ndarray = field(default_factory=lambda: np.array([0.20, 0.0, 0.45]))
    # Water current in the earth frame, m/s (constant; issue 3 adds steps and Gauss-Markov).
    current_ned_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # Geodetic origin of the local NED frame (Trondheimsfjord).
    origin_lat_deg: float = 63.44
    origin_lon_deg: float = 10.40
