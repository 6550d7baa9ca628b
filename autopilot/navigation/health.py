"""Navigation health -> MAVLink figures (plain ints and floats; the link layer packs them).

EKF_STATUS_REPORT (ardupilotmega dialect, id 193) carries the flags bitmask of
ESTIMATOR_STATUS_FLAGS and, despite the field names, the innovation *test
ratios* (sqrt(NIS / gate), 1 = at the gate) as ArduPilot's EKF reports them
(AP_NavEKF3 getVariances); GCSs colour them at 0.5 / 0.8.
SYS_STATUS carries MAV_SYS_STATUS_SENSOR bits: present, enabled, healthy.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from .config import NavConfig
from .navigator import NavHealth


def _ratio(x: float) -> float:
    return float(x) if math.isfinite(x) else 1e3


def ekf_status_report_fields(h: NavHealth, config: NavConfig | None = None) -> dict:
    """Fields of EKF_STATUS_REPORT: flags, velocity/pos_horiz/pos_vert/compass/terrain_alt variance."""
    cfg = config or NavConfig()
    flags = 0
    if h.initialised:
        if h.heading_sd_rad <= math.radians(cfg.heading_sd_max_deg):
            flags |= mav.ESTIMATOR_ATTITUDE
        vel_ok = h.vel_sd_m_s <= cfg.vel_sd_max_m_s
        if vel_ok:
            flags |= mav.ESTIMATOR_VELOCITY_HORIZ
        if h.pressure.healthy or vel_ok:
            flags |= mav.ESTIMATOR_VELOCITY_VERT
        aided = h.dvl.healthy or h.gps.healthy
        pos_ok = h.pos_horiz_sd_m <= cfg.pos_sd_max_m
        if pos_ok and aided:
            flags |= mav.ESTIMATOR_POS_HORIZ_REL
            if h.origin_set:
                flags |= mav.ESTIMATOR_POS_HORIZ_ABS
        if pos_ok:
            flags |= mav.ESTIMATOR_PRED_POS_HORIZ_REL
            if h.origin_set:
                flags |= mav.ESTIMATOR_PRED_POS_HORIZ_ABS
        if not aided:
            flags |= mav.ESTIMATOR_CONST_POS_MODE   # dead reckoning on the IMU alone
        if h.pressure.healthy:
            flags |= mav.ESTIMATOR_POS_VERT_ABS
        if h.gps.present and h.gps.test_ratio > 1.0:
            flags |= mav.ESTIMATOR_GPS_GLITCH
        if not (h.gyro.healthy and h.accel.healthy):
            flags |= mav.ESTIMATOR_ACCEL_ERROR
    return {
        "flags": int(flags),
        "velocity_variance": _ratio(h.dvl.test_ratio),
        "pos_horiz_variance": _ratio(h.gps.test_ratio),
        "pos_vert_variance": _ratio(h.pressure.test_ratio),
        "compass_variance": _ratio(h.mag.test_ratio),
        "terrain_alt_variance": 0.0,
    }


def sys_status_sensor_bits(h: NavHealth) -> tuple[int, int, int]:
    """(onboard_control_sensors_present, _enabled, _health) bits owned by navigation.

    DVL has no SYS_STATUS bit of its own; it is folded into AHRS health only
    through the EKF's solution. OR these with the other subsystems' bits.
    """
    bits = (
        (h.gyro, mav.MAV_SYS_STATUS_SENSOR_3D_GYRO),
        (h.accel, mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
        (h.mag, mav.MAV_SYS_STATUS_SENSOR_3D_MAG),
        (h.pressure, mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
        (h.gps, mav.MAV_SYS_STATUS_SENSOR_GPS),
    )
    present = enabled = healthy = 0
    for s, bit in bits:
        if s.present:
            present |= bit
            enabled |= bit
            if s.healthy:
                healthy |= bit
    present |= mav.MAV_SYS_STATUS_AHRS
    enabled |= mav.MAV_SYS_STATUS_AHRS
    if h.good_to_control:
        healthy |= mav.MAV_SYS_STATUS_AHRS
    return int(present), int(enabled), int(healthy)
