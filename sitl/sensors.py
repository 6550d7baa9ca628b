"""Sensors: what the vehicle's instruments read, from the true state.

Each reading is the truth plus white Gaussian noise drawn from one seeded
generator, so a fixed seed repeats a run and another seed changes only the
noise. Units are those of the MAVLink messages that carry them (docs/ARCHITECTURE.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .dynamics import quat_to_rotation
from .environment import Environment


@dataclass
class ImuReading:
    accel_m_s2: np.ndarray     # specific force, body FRD
    gyro_rad_s: np.ndarray     # body FRD
    mag_gauss: np.ndarray      # body FRD
    abs_pressure_hpa: float
    temperature_c: float


@dataclass
class DvlReading:
    velocity_body_m_s: np.ndarray
    variance_m2_s2: float
    altitude_m: float
    bottom_lock: bool


class SensorSuite:
    def __init__(self, config: dict, env: Environment, seed: int = 0):
        self.env = env
        self.rng = np.random.default_rng(seed)
        imu = config.get("imu", {})
        self.gyro_noise = float(imu.get("gyro_noise_rad_s", 0.0))
        self.accel_noise = float(imu.get("accel_noise_m_s2", 0.0))
        self.mag_noise = float(config.get("compass", {}).get("noise_gauss", 0.0))
        self.pressure_noise_hpa = float(config.get("pressure", {}).get("noise_hpa", 0.0))
        dvl = config.get("dvl", {})
        self.dvl_noise = float(dvl.get("noise_m_s", 0.0))
        self.dvl_rate_hz = float(dvl.get("rate_hz", 10.0))
        self.dvl_max_altitude_m = float(dvl.get("max_altitude_m", 80.0))

    def imu(self, x: np.ndarray, x_dot: np.ndarray) -> ImuReading:
        R = quat_to_rotation(x[3:7])
        nu, nu_dot = x[7:13], x_dot[7:13]
        # Specific force = body acceleration of the CG minus gravity, in body axes.
        accel = nu_dot[:3] + np.cross(nu[3:], nu[:3]) - R[2] * self.env.gravity_m_s2
        depth_m = x[2]
        pressure_pa = self.env.surface_pressure_pa + self.env.water_density_kg_m3 * self.env.gravity_m_s2 * max(depth_m, 0.0)
        n = self.rng.standard_normal(10)
        return ImuReading(
            accel_m_s2=accel + self.accel_noise * n[0:3],
            gyro_rad_s=nu[3:] + self.gyro_noise * n[3:6],
            mag_gauss=R.T @ self.env.magnetic_field_ned_gauss + self.mag_noise * n[6:9],
            abs_pressure_hpa=pressure_pa / 100.0 + self.pressure_noise_hpa * n[9],
            temperature_c=4.0,
        )

    def dvl(self, x: np.ndarray) -> DvlReading:
        altitude = self.env.seafloor_depth_m - x[2]
        lock = 0.3 < altitude <= self.dvl_max_altitude_m
        v = x[7:10] + self.dvl_noise * self.rng.standard_normal(3)
        return DvlReading(v if lock else np.full(3, np.nan), self.dvl_noise**2, altitude, lock)
