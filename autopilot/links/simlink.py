"""The sim link, autopilot side: sensor messages in, actuator commands out.

``SensorInbox`` turns decoded messages into the latest sample of each sensor
with a "new since last cycle" flag, converted to SI units. It is the only
place that knows the wire units (docs/ARCHITECTURE.md lists them). Ground
truth (HIL_STATE_QUATERNION) is ignored here by construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

HIL_SENSOR_ACC = 0x7
HIL_SENSOR_GYRO = 0x7 << 3
HIL_SENSOR_MAG = 0x7 << 6
HIL_SENSOR_ABS_PRESSURE = 1 << 9


@dataclass
class SensorInbox:
    time_s: float = 0.0
    frame_time_usec: int = -1
    gyro_rad_s: tuple = (0.0, 0.0, 0.0)
    accel_m_s2: tuple = (0.0, 0.0, 0.0)
    mag_gauss: tuple = (0.0, 0.0, 0.0)
    abs_pressure_pa: float = math.nan
    temperature_c: float = math.nan
    dvl_velocity_m_s: tuple = (math.nan, math.nan, math.nan)
    dvl_variance_m2_s2: float = math.nan
    dvl_bottom_lock: bool = False
    altitude_m: float = math.nan
    gps_lat_deg: float = math.nan
    gps_lon_deg: float = math.nan
    gps_fix: bool = False
    gps_h_std_m: float = math.nan
    new_imu: bool = False
    new_mag: bool = False
    new_pressure: bool = False
    new_dvl: bool = False
    new_gps: bool = False
    frames: int = 0
    counts: dict = field(default_factory=dict)

    def take(self, msg) -> bool:
        """Store one decoded message; True when it was a sensor frame (HIL_SENSOR)."""
        kind = msg.get_type()
        self.counts[kind] = self.counts.get(kind, 0) + 1
        if kind == "HIL_SENSOR":
            updated = msg.fields_updated
            self.frame_time_usec = msg.time_usec
            self.time_s = msg.time_usec * 1e-6
            if updated & (HIL_SENSOR_ACC | HIL_SENSOR_GYRO):
                self.accel_m_s2 = (msg.xacc, msg.yacc, msg.zacc)
                self.gyro_rad_s = (msg.xgyro, msg.ygyro, msg.zgyro)
                self.new_imu = True
            if updated & HIL_SENSOR_MAG:
                self.mag_gauss = (msg.xmag, msg.ymag, msg.zmag)
                self.new_mag = True
            if updated & HIL_SENSOR_ABS_PRESSURE:
                self.abs_pressure_pa = msg.abs_pressure * 100.0
                self.temperature_c = msg.temperature
                self.new_pressure = True
            self.frames += 1
            return True
        if kind == "ODOMETRY":
            self.dvl_velocity_m_s = (msg.vx, msg.vy, msg.vz)
            self.dvl_variance_m2_s2 = msg.velocity_covariance[0]
            self.dvl_bottom_lock = msg.quality > 0 and math.isfinite(msg.vx)
            self.new_dvl = True
        elif kind == "DISTANCE_SENSOR":
            self.altitude_m = msg.current_distance / 100.0
        elif kind == "HIL_GPS":
            self.gps_fix = msg.fix_type >= 3
            self.gps_lat_deg = msg.lat * 1e-7
            self.gps_lon_deg = msg.lon * 1e-7
            self.gps_h_std_m = msg.eph / 100.0 if msg.eph != 65535 else math.nan
            self.new_gps = True
        return False

    def clear_new(self) -> None:
        self.new_imu = self.new_mag = self.new_pressure = self.new_dvl = self.new_gps = False
