"""Navigation: sensor preprocessing and the error-state EKF (seed 000), with health reporting.

Public interface (what the scheduler wires):
    PARAMS, NavConfig.from_params(p), Navigator(config)
    Navigator.predict / update_magnetometer / update_pressure / update_dvl / update_gps
    Navigator.state -> NavState, Navigator.health -> NavHealth, Navigator.set_origin
    ekf_status_report_fields(health), sys_status_sensor_bits(health)
See docs/NAVIGATION.md.
"""

from .config import PARAMS, NavConfig
from .geodesy import GeoOrigin, geodetic_to_ned, ned_to_geodetic
from .health import ekf_status_report_fields, sys_status_sensor_bits
from .navigator import NavHealth, Navigator, NavState, SensorHealth

__all__ = [
    "PARAMS", "NavConfig", "Navigator", "NavState", "NavHealth", "SensorHealth",
    "GeoOrigin", "geodetic_to_ned", "ned_to_geodetic",
    "ekf_status_report_fields", "sys_status_sensor_bits",
]
