"""Navigation parameters (NAV_*) and the typed configuration built from them."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

from scipy.special import gammainc, gammaincinv  # scipy.stats costs seconds of start-up

from autopilot.params import ParamDef

# (param name, NavConfig field, default, min, max, units, description, is_int)
_TABLE = [
    # process noise (continuous densities; per-sample std = density / sqrt(dt))
    ("NAV_GYR_ND", "gyro_nd", 1.234e-4, 1e-6, 0.1, "rad/s/rtHz",
     "Gyro white-noise density (0.05 deg/s per sample at 50 Hz)", False),
    ("NAV_ACC_ND", "accel_nd", 2.83e-3, 1e-5, 1.0, "m/s^2/rtHz",
     "Accelerometer white-noise density (0.02 m/s^2 per sample at 50 Hz)", False),
    ("NAV_GB_RW", "gyro_bias_rw", 2e-5, 0.0, 0.01, "rad/s^2/rtHz", "Gyro bias random walk", False),
    ("NAV_AB_RW", "accel_bias_rw", 1e-4, 0.0, 0.1, "m/s^3/rtHz", "Accelerometer bias random walk", False),
    ("NAV_POS_RW", "pos_rw", 0.01, 0.0, 10.0, "m/rts",
     "Horizontal position random walk: unmodelled aiding errors (DVL scale, misalignment)", False),
    # initialisation
    ("NAV_INIT_N", "init_samples", 10, 1, 500, "", "IMU samples averaged (at rest) to initialise", True),
    ("NAV_GB_REST", "gyro_bias_from_rest", 1, 0, 1, "", "1: initial gyro bias = mean gyro while at rest", True),
    ("NAV_GB_INIT_SD", "gyro_bias_init_sd", 0.002, 1e-6, 0.2, "rad/s", "Initial gyro bias standard deviation", False),
    ("NAV_AB_INIT_SD", "accel_bias_init_sd", 0.005, 1e-6, 2.0, "m/s^2", "Initial accelerometer bias std", False),
    ("NAV_POS_INIT_SD", "pos_init_sd", 0.1, 1e-4, 1000.0, "m", "Initial horizontal position std", False),
    ("NAV_VEL_INIT_SD", "vel_init_sd", 0.05, 1e-4, 10.0, "m/s", "Initial velocity std (starts at rest)", False),
    # measurement noise
    ("NAV_MAG_SD_DEG", "mag_heading_sd_deg", 0.3, 0.01, 30.0, "deg", "Compass heading noise std", False),
    ("NAV_MAG_DEC_DEG", "mag_declination_deg", 0.0, -180.0, 180.0, "deg", "Magnetic declination (east +)", False),
    ("NAV_MAG_MIN_G", "mag_horiz_min_g", 0.03, 0.0, 1.0, "gauss", "Smallest horizontal field to take a heading", False),
    ("NAV_DVL_SD_MS", "dvl_sd_floor", 0.002, 1e-4, 1.0, "m/s", "DVL velocity noise floor", False),
    ("NAV_DVL_SCALE", "dvl_sd_scale", 0.003, 0.0, 0.2, "",
     "DVL noise proportional to speed (if no variance sent)", False),
    ("NAV_BARO_SD_M", "baro_sd_m", 0.01, 1e-4, 10.0, "m", "Depth-from-pressure noise std", False),
    ("NAV_GPS_SD_M", "gps_sd_min_m", 0.5, 0.01, 100.0, "m", "Smallest GPS horizontal std accepted", False),
    ("NAV_RHO_KG_M3", "rho_kg_m3", 1025.0, 990.0, 1050.0, "kg/m^3", "Water density for depth from pressure", False),
    ("NAV_P0_PA", "surface_pressure_pa", 101325.0, 80000.0, 110000.0, "Pa", "Surface (atmospheric) pressure", False),
    # gating and realignment
    ("NAV_GATE_MAG", "gate_mag_sigma", 5.0, 1.0, 100.0, "sigma", "Compass innovation gate", False),
    ("NAV_GATE_DVL", "gate_dvl_sigma", 5.0, 1.0, 100.0, "sigma", "DVL innovation gate", False),
    ("NAV_GATE_BARO", "gate_baro_sigma", 5.0, 1.0, 100.0, "sigma", "Depth innovation gate", False),
    ("NAV_GATE_GPS", "gate_gps_sigma", 5.0, 1.0, 100.0, "sigma", "GPS innovation gate", False),
    ("NAV_GPS_RST_N", "gps_reset_n", 5, 1, 1000, "", "Consecutive gated GPS fixes => realign position to GPS", True),
    ("NAV_DVL_RST_N", "dvl_reset_n", 25, 1, 10000, "", "Consecutive gated DVL samples => realign velocity", True),
    # preprocessing
    ("NAV_FRZ_S", "frozen_s", 0.5, 0.0, 60.0, "s", "IMU/compass/DVL bit-identical this long = stuck (0 off)", False),
    # A live pressure sensor's quantised output (0.25 hPa steps, 0.2 hPa of noise)
    # repeats often at a held depth, most when the depth sits mid-step; the window is long enough
    # that a live sensor never looks stuck (rates per window: docs/FAULTS.md).
    ("NAV_FRZ_BARO_S", "frozen_baro_s", 1.5, 0.0, 600.0, "s",
     "Pressure bit-identical this long = stuck (0 off)", False),
    ("NAV_JMP_GYR", "jump_gyro", 1.0, 0.01, 100.0, "rad/s", "Largest plausible gyro change between samples", False),
    ("NAV_JMP_ACC", "jump_accel", 10.0, 0.1, 500.0, "m/s^2", "Largest plausible accel change between samples", False),
    ("NAV_JMP_MAG", "jump_mag", 0.1, 0.001, 10.0, "gauss", "Largest plausible field change between samples", False),
    ("NAV_JMP_PRS", "jump_pressure", 5000.0, 10.0, 1e6, "Pa",
     "Largest plausible pressure change between samples", False),
    ("NAV_JMP_DVL", "jump_dvl", 1.0, 0.01, 20.0, "m/s", "Largest plausible DVL change between samples", False),
    ("NAV_IMU_LPF_HZ", "imu_lpf_hz", 0.0, 0.0, 1000.0, "Hz", "IMU low-pass cut-off (0 = off)", False),
    ("NAV_BARO_LPF_HZ", "baro_lpf_hz", 0.0, 0.0, 1000.0, "Hz", "Pressure low-pass cut-off (0 = off)", False),
    # health
    ("NAV_REJ_N", "reject_unhealthy_n", 5, 1, 1000, "", "Consecutive rejections => sensor unhealthy", True),
    # Timeouts: no accepted sample this long => unhealthy. Each is a few sample periods of its
    # sensor (IMU 50 Hz, compass 30 Hz, pressure 20 Hz, DVL 4-10 Hz) so a silent sensor is
    # known well within 1 s; GPS (1-5 Hz, only at the surface) keeps a long one.
    ("NAV_TOUT_IMU", "timeout_imu_s", 0.2, 0.02, 60.0, "s", "IMU: no accepted sample this long => unhealthy", False),
    ("NAV_TOUT_MAG", "timeout_mag_s", 0.3, 0.02, 60.0, "s", "Compass: no fused heading this long => unhealthy", False),
    ("NAV_TOUT_BARO", "timeout_baro_s", 0.4, 0.02, 60.0, "s", "Pressure: no fused depth this long => unhealthy", False),
    ("NAV_TOUT_DVL", "timeout_dvl_s", 0.6, 0.05, 60.0, "s",
     "DVL: no fused bottom-locked velocity this long (dropout or loss of lock) => unhealthy", False),
    ("NAV_TOUT_GPS", "timeout_gps_s", 2.0, 0.05, 600.0, "s", "GPS: no fused fix this long => unhealthy", False),
    ("NAV_FS_THRESH", "fs_thresh", 0.8, 0.0, 10.0, "",
     "Compass and velocity test ratios both above this => not good to control on (ArduSub FS_EKF_THRESH; 0 off)",
     False),
    ("NAV_HDG_SD_MAX", "heading_sd_max_deg", 5.0, 0.1, 180.0, "deg",
     "Heading std above this => attitude not good", False),
    ("NAV_POS_SD_MAX", "pos_sd_max_m", 25.0, 0.1, 1e5, "m", "Horizontal position std above this => no position", False),
    ("NAV_VEL_SD_MAX", "vel_sd_max_m_s", 0.5, 0.001, 100.0, "m/s", "Velocity std above this => no velocity", False),
]

PARAMS = [ParamDef(name=n, default=float(d), min=float(lo), max=float(hi), units=u, description=desc, is_int=i)
          for n, _, d, lo, hi, u, desc, i in _TABLE]


def gate_nis(sigma: float, dof: int) -> float:
    """Chi-square threshold on NIS with the same tail probability as |N(0,1)| > sigma."""
    # chi2.ppf(chi2.cdf(s^2, 1), dof), with chi2.cdf(x, k) = P(k/2, x/2) (regularised gamma).
    return float(2.0 * gammaincinv(dof / 2.0, gammainc(0.5, sigma * sigma / 2.0)))


# navigator.SENSORS name -> the NavConfig field of its health timeout (read every cycle: no dict per call)
_TIMEOUT_FIELD = {"gyro": "timeout_imu_s", "accel": "timeout_imu_s", "mag": "timeout_mag_s",
                  "pressure": "timeout_baro_s", "dvl": "timeout_dvl_s", "gps": "timeout_gps_s"}


@dataclass(frozen=True)
class NavConfig:
    gyro_nd: float = 1.234e-4
    accel_nd: float = 2.83e-3
    gyro_bias_rw: float = 2e-5
    accel_bias_rw: float = 1e-4
    pos_rw: float = 0.01
    init_samples: int = 10
    gyro_bias_from_rest: int = 1
    gyro_bias_init_sd: float = 0.002
    accel_bias_init_sd: float = 0.005
    pos_init_sd: float = 0.1
    vel_init_sd: float = 0.05
    mag_heading_sd_deg: float = 0.3
    mag_declination_deg: float = 0.0
    mag_horiz_min_g: float = 0.03
    dvl_sd_floor: float = 0.002
    dvl_sd_scale: float = 0.003
    baro_sd_m: float = 0.01
    gps_sd_min_m: float = 0.5
    rho_kg_m3: float = 1025.0
    surface_pressure_pa: float = 101325.0
    gate_mag_sigma: float = 5.0
    gate_dvl_sigma: float = 5.0
    gate_baro_sigma: float = 5.0
    gate_gps_sigma: float = 5.0
    gps_reset_n: int = 5
    dvl_reset_n: int = 25
    frozen_s: float = 0.5
    frozen_baro_s: float = 1.5
    jump_gyro: float = 1.0
    jump_accel: float = 10.0
    jump_mag: float = 0.1
    jump_pressure: float = 5000.0
    jump_dvl: float = 1.0
    imu_lpf_hz: float = 0.0
    baro_lpf_hz: float = 0.0
    reject_unhealthy_n: int = 5
    timeout_imu_s: float = 0.2
    timeout_mag_s: float = 0.3
    timeout_baro_s: float = 0.4
    timeout_dvl_s: float = 0.6
    timeout_gps_s: float = 2.0
    fs_thresh: float = 0.8
    heading_sd_max_deg: float = 5.0
    pos_sd_max_m: float = 25.0
    vel_sd_max_m_s: float = 0.5

    @classmethod
    def from_params(cls, p: Mapping[str, float]) -> NavConfig:
        """Build from a mapping NAME -> value (a ParamRegistry works); missing names keep defaults."""
        kw = {}
        for name, fld, *_rest in _TABLE:
            is_int = _rest[-1]
            try:
                value = p[name]
            except KeyError:
                continue
            kw[fld] = int(round(value)) if is_int else float(value)
        return cls(**kw)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not math.isfinite(v):
                raise ValueError(f"NavConfig.{f.name} = {v!r} is not finite")

    # derived figures
    def timeout_s(self, sensor: str) -> float:
        """The health timeout of one sensor (navigator.SENSORS names)."""
        return getattr(self, _TIMEOUT_FIELD[sensor])

    @property
    def gates(self) -> dict[str, float]:
        return {
            "mag": gate_nis(self.gate_mag_sigma, 1),
            "dvl": gate_nis(self.gate_dvl_sigma, 3),
            "pressure": gate_nis(self.gate_baro_sigma, 1),
            "gps": gate_nis(self.gate_gps_sigma, 2),
        }
