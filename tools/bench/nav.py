"""Navigation benchmark and the synthetic truth + sensor generator the nav tests share.

    python -m tools.bench.nav [--json] [--seed N] [--distance-m 1000]

A 1 km lawnmower survey at 1 knot (0.514 m/s) at depth with DVL, compass and
pressure (GPS only in the first seconds at the surface). The instruments are
sitl's own: sitl.sensors.SensorSuite on the plant's ``sensors`` section (the
Arctic's ADIS16448 IMU, PNI TCM compass, MS5837 depth gauge, DVL1000-class DVL,
each at its own rate, with its noise, turn-on biases, random walks,
quantisation and latency), read off the kinematic truth below; the EKF runs
with the autopilot's deployed NAV_* parameters (params/autopilot.yaml). In the
same run, on the same sensor samples, a dead-reckoning baseline (DVL velocity
rotated by the tilt-compensated compass heading and integrated; no EKF).
Figures: drift of both as % of the distance travelled, heading and depth RMS
error, and the filter's cost per predict and per update. With --json the last
stdout line is one JSON object. Exit status 1 when a target is missed.

Truth generator: a kinematic trajectory (Euler angles and NED velocity on a
time grid) becomes a rigid-body truth whose IMU samples are exact for the
piecewise-constant model the strapdown uses (body rate constant over each
step, specific force constant in the body frame over each step), so that with
noise-free sensors the filter must reproduce truth to rounding. Sensors then
get datasheet-class noise (see SensorNoise) and faults (dropout, stuck): the
nav unit tests' controlled sensors. The benchmark reads the same truth with
sitl's sensors instead (sitl_sensor_truth).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from autopilot.mathutil import wrap_pi
from autopilot.navigation import NavConfig, Navigator
from autopilot.navigation.ekf import GRAVITY_M_S2, tilt_compensated_heading
from autopilot.navigation.geodesy import GeoOrigin

EARTH_FIELD_NED_G = (0.20, 0.0, 0.45)
RHO_KG_M3 = 1025.0
P0_PA = 101325.0
KNOT_M_S = 0.514


@dataclass
class SensorNoise:
    """Per-sample standard deviations (SI); zeros give perfect sensors."""

    gyro_sd: float = math.radians(0.05)          # per sample at 50 Hz
    gyro_bias_sd: float = math.radians(0.5)      # initial bias, per axis
    gyro_bias_rw: float = 2e-5                   # rad/s/sqrt(s)
    accel_sd: float = 0.02
    mag_sd_g: float = 0.20 * math.radians(0.3)   # per axis: 0.3 deg heading on 0.2 G horizontal
    depth_sd_m: float = 0.01
    dvl_scale: float = 0.003                     # of speed
    dvl_floor: float = 0.002                     # m/s
    gps_sd_m: float = 1.5
    accel_bias_sd: float = 0.0                   # constant accelerometer bias drawn per axis
    dvl_scale_bias: float = 0.0                  # systematic DVL scale-factor error (fraction)
    mag_bias_deg: float = 0.0                    # systematic heading error (uncompensated deviation)

    @classmethod
    def perfect(cls) -> SensorNoise:
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass
class Truth:
    t: np.ndarray            # (N,) s
    p: np.ndarray            # (N, 3) NED m
    v: np.ndarray            # (N, 3) NED m/s
    q: np.ndarray            # (N, 4) wxyz body->NED
    rot: Rotation
    bg: np.ndarray           # (N, 3) gyro bias rad/s
    ba: np.ndarray           # (3,) accelerometer bias m/s^2
    gyro: np.ndarray
    accel: np.ndarray
    mag: np.ndarray
    pressure_pa: np.ndarray
    dvl_mask: np.ndarray     # (N,) bool: a DVL sample at this step
    dvl: np.ndarray          # (N, 3) body velocity measured
    dvl_var: np.ndarray
    dvl_lock: np.ndarray     # (N,) bool
    gps_mask: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    gps_std: float
    origin: GeoOrigin
    mag_mask: np.ndarray = field(default=None)
    pressure_mask: np.ndarray = field(default=None)   # (N,) bool: a pressure sample at this step
    rate_true: np.ndarray = field(default=None)       # (N, 3) true body rate the gyro sampled

    @property
    def yaw(self) -> np.ndarray:
        return self.rot.as_euler("ZYX")[:, 0]


def lawnmower_profile(dt: float, speed_m_s: float, leg_m: float, spacing_m: float, distance_m: float,
                      depth_m: float, rest_s: float = 2.0, start_depth_m: float = 0.2, dive_rate_m_s: float = 0.2,
                      ramp_s: float = 10.0, surface_at_end: bool = False, roll_amp_deg: float = 2.0,
                      pitch_amp_deg: float = 1.0, yaw0_rad: float = 0.0, surface_hold_s: float = 10.0):
    """(t, roll, pitch, yaw, v_ned) of a survey: rest, then legs of ``leg_m`` joined by
    half-circle turns of diameter ``spacing_m`` (alternating right/left), until ``distance_m``
    of horizontal path, while diving to ``depth_m``; optional ascent at the end."""
    r_turn = 0.5 * spacing_m
    t_move = distance_m / speed_m_s + ramp_s
    t_up = (depth_m - start_depth_m) / dive_rate_m_s + surface_hold_s if surface_at_end else 0.0
    n = int(round((rest_s + t_move + t_up) / dt)) + 1
    t = np.arange(n) * dt
    tm = np.clip(t - rest_s, 0.0, None)
    u = speed_m_s * np.clip(tm / ramp_s, 0.0, 1.0) * np.clip((t_move - tm) / ramp_s, 0.0, 1.0)
    s = np.concatenate(([0.0], np.cumsum(0.5 * (u[1:] + u[:-1]) * dt)))
    # yaw as a function of arc length
    cyc = leg_m + math.pi * r_turn
    k = np.floor(s / cyc)
    rem = s - k * cyc
    in_turn = rem > leg_m
    sign = np.where(k % 2 == 0, 1.0, -1.0)        # right turn after even legs, left after odd
    base = np.where(k % 2 == 0, 0.0, math.pi)
    yaw = base + yaw0_rad + np.where(in_turn, sign * (rem - leg_m) / r_turn, 0.0)
    yaw = np.unwrap(yaw)
    roll = math.radians(roll_amp_deg) * np.sin(2 * math.pi * 0.1 * tm)
    pitch = math.radians(pitch_amp_deg) * np.sin(2 * math.pi * 0.07 * tm)
    # depth: rest at start depth, dive at dive_rate, hold, optional ascent
    z = start_depth_m + np.clip(tm * dive_rate_m_s, 0.0, depth_m - start_depth_m)
    if surface_at_end:
        tu = t - (rest_s + t_move)
        z = np.where(tu > 0, np.maximum(depth_m - tu * dive_rate_m_s, start_depth_m), z)
    # smooth the depth corners (1 s moving average) so vertical acceleration is finite
    w = max(1, int(round(1.0 / dt)))
    zp = np.concatenate((np.full(w, z[0]), z, np.full(w, z[-1])))
    z = np.convolve(zp, np.ones(w) / w, mode="same")[w:-w]
    vz = np.gradient(z, dt)
    vz[: int(rest_s / dt)] = 0.0
    v = np.stack((u * np.cos(yaw), u * np.sin(yaw), vz), axis=1)
    return t, roll, pitch, yaw, v


def make_truth(t, roll, pitch, yaw, v_ned, noise: SensorNoise, rng: np.random.Generator,
               p0=(0.0, 0.0, 0.2), dvl_every: int = 10, gps_every: int = 50, gps_max_depth_m: float = 0.5,
               dvl_max_alt_m: float | None = None, origin: GeoOrigin | None = None,
               earth_field=EARTH_FIELD_NED_G) -> Truth:
    """Rigid-body truth and sensor samples for a kinematic profile (see module docstring)."""
    origin = origin or GeoOrigin(59.9, 10.7)
    n = len(t)
    dt = np.diff(t)
    rot = Rotation.from_euler("ZYX", np.stack((yaw, pitch, roll), axis=1))
    qxyzw = rot.as_quat()
    q = np.concatenate((qxyzw[:, 3:4], qxyzw[:, :3]), axis=1)
    # body rate over each step: the rotation vector of R_{k-1}' R_k, divided by dt
    omega = np.zeros((n, 3))
    omega[1:] = (rot[:-1].inv() * rot[1:]).as_rotvec() / dt[:, None]
    omega[0] = omega[1] if n > 1 else 0.0
    # NED acceleration constant over each step; specific force in the prior body frame
    a_n = np.zeros((n, 3))
    a_n[1:] = np.diff(v_ned, axis=0) / dt[:, None]
    g_n = np.array([0.0, 0.0, GRAVITY_M_S2])
    f_b = np.zeros((n, 3))
    f_b[1:] = rot[:-1].inv().apply(a_n[1:] - g_n)
    f_b[0] = rot[0].inv().apply(-g_n)
    p = np.zeros((n, 3))
    p[0] = p0
    p[1:] = p0 + np.cumsum(v_ned[:-1] * dt[:, None] + 0.5 * a_n[1:] * (dt * dt)[:, None], axis=0)
    # sensors
    bg0 = rng.normal(0.0, noise.gyro_bias_sd, 3) if noise.gyro_bias_sd > 0 else np.zeros(3)
    steps = rng.normal(0.0, 1.0, (n, 3)) * noise.gyro_bias_rw * np.sqrt(np.concatenate(([0.0], dt)))[:, None]
    bg = bg0 + np.cumsum(steps, axis=0)
    gyro = omega + bg + rng.normal(0.0, 1.0, (n, 3)) * noise.gyro_sd
    ba = rng.normal(0.0, noise.accel_bias_sd, 3) if noise.accel_bias_sd > 0 else np.zeros(3)
    accel = f_b + ba + rng.normal(0.0, 1.0, (n, 3)) * noise.accel_sd
    # a heading bias b: the compass sees the field as if the vehicle were yawed by +b
    field_n = Rotation.from_euler("z", -math.radians(noise.mag_bias_deg)).apply(np.asarray(earth_field))
    mag = rot.inv().apply(field_n) + rng.normal(0.0, 1.0, (n, 3)) * noise.mag_sd_g
    depth = p[:, 2] + rng.normal(0.0, 1.0, n) * noise.depth_sd_m
    pressure = P0_PA + RHO_KG_M3 * GRAVITY_M_S2 * depth
    vb = rot.inv().apply(v_ned)
    speed = np.linalg.norm(vb, axis=1)
    dvl_sd = noise.dvl_scale * speed + noise.dvl_floor
    dvl = vb * (1.0 + noise.dvl_scale_bias) + rng.normal(0.0, 1.0, (n, 3)) * dvl_sd[:, None]
    dvl_mask = (np.arange(n) % dvl_every) == 0
    dvl_lock = np.ones(n, bool) if dvl_max_alt_m is None else (p[:, 2] < dvl_max_alt_m)
    gps_mask = ((np.arange(n) % gps_every) == 0) & (p[:, 2] < gps_max_depth_m)
    r_m, r_n = origin.radii_m
    gps_n = p[:, 0] + rng.normal(0.0, 1.0, n) * noise.gps_sd_m
    gps_e = p[:, 1] + rng.normal(0.0, 1.0, n) * noise.gps_sd_m
    lat = origin.lat_deg + np.degrees(gps_n / r_m)
    lon = origin.lon_deg + np.degrees(gps_e / (r_n * math.cos(math.radians(origin.lat_deg))))
    return Truth(t=t, p=p, v=np.asarray(v_ned, float), q=q, rot=rot, bg=bg, ba=ba, gyro=gyro, accel=accel, mag=mag,
                 pressure_pa=pressure, dvl_mask=dvl_mask, dvl=dvl, dvl_var=dvl_sd ** 2, dvl_lock=dvl_lock,
                 gps_mask=gps_mask, lat=lat, lon=lon, gps_std=max(noise.gps_sd_m, 1e-3), origin=origin,
                 mag_mask=np.ones(n, bool), pressure_mask=np.ones(n, bool), rate_true=omega)


@dataclass
class RunResult:
    p: np.ndarray
    v: np.ndarray
    q: np.ndarray
    yaw: np.ndarray
    bg: np.ndarray
    ba: np.ndarray
    P: np.ndarray | None      # (M, 15, 15) at the steps in ``p_steps``
    p_steps: np.ndarray
    health: list
    predict_s: float
    update_s: float
    n_predict: int
    n_update: int
    navigator: Navigator


def run_navigator(truth: Truth, config: NavConfig | None = None, cov_every: int = 0, health_every: int = 0,
                  set_origin: bool = True, hooks=None) -> RunResult:
    """Feed the truth's sensor samples to a Navigator in scheduler order; record estimates.

    hooks: optional callable(k, nav) run before step k's sensors (fault injection).
    Costs are timed per predict and per update call in process CPU time
    (time.process_time_ns, so that other processes sharing the cores do not
    count), less the timer's own cost calibrated here.
    """
    nav = Navigator(config or NavConfig())
    if set_origin:
        nav.set_origin(truth.origin.lat_deg, truth.origin.lon_deg)
    n = len(truth.t)
    P_steps = np.arange(0, n, cov_every) if cov_every else np.zeros(0, int)
    Ps = np.zeros((len(P_steps), 15, 15)) if cov_every else None
    out_p = np.zeros((n, 3))
    out_v = np.zeros((n, 3))
    out_q = np.zeros((n, 4))
    out_bg = np.zeros((n, 3))
    out_ba = np.zeros((n, 3))
    health = []
    t_pred = t_upd = 0.0
    n_pred = n_upd = 0
    pc = _cpu_s
    overhead = _timer_overhead_s()
    gyro, accel, mag = truth.gyro.tolist(), truth.accel.tolist(), truth.mag.tolist()
    prs, dvl = truth.pressure_pa.tolist(), truth.dvl.tolist()
    ts = truth.t.tolist()
    ekf = nav.ekf
    j = 0
    for k in range(n):
        if hooks is not None:
            hooks(k, nav)
        c0 = pc()
        nav.predict(ts[k], gyro[k], accel[k])
        c1 = pc()
        if nav.initialised:
            t_pred += c1 - c0
            n_pred += 1
        if truth.mag_mask[k]:
            c0 = pc()
            nav.update_magnetometer(mag[k])
            c1 = pc()
            t_upd += c1 - c0
            n_upd += 1
        if truth.pressure_mask[k]:
            c0 = pc()
            nav.update_pressure(prs[k])
            c1 = pc()
            t_upd += c1 - c0
            n_upd += 1
        if truth.dvl_mask[k]:
            c0 = pc()
            nav.update_dvl(dvl[k], float(truth.dvl_var[k]), bool(truth.dvl_lock[k]))
            c1 = pc()
            t_upd += c1 - c0
            n_upd += 1
        if truth.gps_mask[k]:
            nav.update_gps(float(truth.lat[k]), float(truth.lon[k]), truth.gps_std)
        out_p[k] = ekf.p
        out_v[k] = ekf.v
        out_q[k] = ekf.q
        out_bg[k] = ekf.bg
        out_ba[k] = ekf.ba
        if cov_every and j < len(P_steps) and P_steps[j] == k:
            Ps[j] = ekf.P
            j += 1
        if health_every and k % health_every == 0:
            health.append(nav.health)
    yaw = Rotation.from_quat(np.concatenate((out_q[:, 1:], out_q[:, :1]), axis=1)).as_euler("ZYX")[:, 0]
    t_pred -= overhead * n_pred
    t_upd -= overhead * n_upd
    return RunResult(p=out_p, v=out_v, q=out_q, yaw=yaw, bg=out_bg, ba=out_ba, P=Ps, p_steps=P_steps,
                     health=health, predict_s=t_pred, update_s=t_upd, n_predict=n_pred, n_update=n_upd,
                     navigator=nav)


def _cpu_s() -> float:
    return time.process_time_ns() * 1e-9


def _timer_overhead_s(n: int = 2000) -> float:
    """What an empty timed interval (c0 = t(); c1 = t()) measures, s (best of 3)."""
    best = math.inf
    for _ in range(3):
        tot = 0.0
        for _ in range(n):
            a = _cpu_s()
            b = _cpu_s()
            tot += b - a
        best = min(best, tot / n)
    return best


def attitude_error_body(truth_q: np.ndarray, est_q: np.ndarray) -> np.ndarray:
    """Rotation vector of est' * true (body frame): the filter's dtheta convention."""
    rt = Rotation.from_quat(np.concatenate((truth_q[:, 1:], truth_q[:, :1]), axis=1))
    re = Rotation.from_quat(np.concatenate((est_q[:, 1:], est_q[:, :1]), axis=1))
    return (re.inv() * rt).as_rotvec()


def survey_truth(seed: int = 1, distance_m: float = 1000.0, depth_m: float = 10.0, dt: float = 0.02,
                 noise: SensorNoise | None = None) -> Truth:
    rng = np.random.default_rng(seed)
    prof = lawnmower_profile(dt, KNOT_M_S, leg_m=200.0, spacing_m=20.0, distance_m=distance_m, depth_m=depth_m)
    return make_truth(*prof, noise or SensorNoise(), rng)


def _timed_core(nav: Navigator) -> dict:
    """Wrap the EKF's predict and fuse calls with timers (the filter's own cost, no glue)."""
    ekf, acc = nav.ekf, {"predict": [0.0, 0], "update": [0.0, 0]}
    pc = _cpu_s
    acc["overhead"] = _timer_overhead_s()

    def wrap(fn, key):
        a = acc[key]

        def timed(*args):
            c0 = pc()
            out = fn(*args)
            a[0] += pc() - c0
            a[1] += 1
            return out
        return timed
    ekf.predict = wrap(ekf.predict, "predict")
    ekf.fuse_scalar = wrap(ekf.fuse_scalar, "update")
    ekf.fuse = wrap(ekf.fuse, "update")
    return acc


def sitl_sensor_truth(seed: int = 1, distance_m: float = 1000.0, depth_m: float = 10.0, dt: float = 0.02,
                      vehicle: str = "arctic", dvl_scale_bias: float = 0.0, mag_bias_deg: float = 0.0) -> Truth:
    """The survey's truth read by sitl's own instruments: SensorSuite on the plant file's
    ``sensors`` section and sitl's Environment, sensor seed ``seed``, one frame per ``dt``.

    dvl_scale_bias and mag_bias_deg add errors sitl's parts do not model (a DVL
    scale factor, an uncompensated compass deviation) to the truth they read.
    """
    from sitl.environment import Environment
    from sitl.sensors import SensorSuite
    from sitl.vehicle import load_vehicle

    env = Environment()
    prof = lawnmower_profile(dt, KNOT_M_S, leg_m=200.0, spacing_m=20.0, distance_m=distance_m, depth_m=depth_m)
    exact = make_truth(*prof, SensorNoise.perfect(), np.random.default_rng(0), gps_max_depth_m=0.0,
                       earth_field=env.magnetic_field_ned_gauss)
    # a heading bias b: the compass sees the field as if the vehicle were yawed by +b
    env.magnetic_field_ned_gauss = Rotation.from_euler("z", -math.radians(mag_bias_deg)).apply(
        env.magnetic_field_ned_gauss)
    suite = SensorSuite(load_vehicle(vehicle, env).sensors, env, seed)
    n = len(exact.t)
    gyro, accel, mag, dvl = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    prs, dvl_var, bg = np.zeros(n), np.zeros(n), np.zeros((n, 3))
    mag_mask, prs_mask = np.zeros(n, bool), np.zeros(n, bool)
    dvl_mask, dvl_lock, gps_mask = np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, bool)
    gps_ne = np.zeros((n, 2))
    vb = exact.rot.inv().apply(exact.v) * (1.0 + dvl_scale_bias)
    down_b = exact.rot.inv().apply(np.array([0.0, 0.0, 1.0]))
    # sitl's accelerometer reads nu_dot + omega x v - g down_b; hand it the body acceleration that
    # makes this the truth's specific force, so the strapdown-exact truth stays exact.
    nu_dot = exact.accel - np.cross(exact.rate_true, vb) + env.gravity_m_s2 * down_b
    x = np.concatenate((exact.p, exact.q, vb, exact.rate_true), axis=1).tolist()
    nu_dot = np.concatenate((nu_dot, np.zeros((n, 3))), axis=1).tolist()
    for k, t_s in enumerate(exact.t.tolist()):
        f = suite.sample(t_s, x[k], lambda k=k: nu_dot[k])
        if f.gyro_rad_s is None or f.accel_m_s2 is None:
            raise RuntimeError(f"sitl's IMU gave no sample at frame {k}: the IMU rate must be 1/dt")
        gyro[k], accel[k], bg[k] = f.gyro_rad_s, f.accel_m_s2, suite.gyro.bias
        if f.mag_gauss is not None:
            mag[k], mag_mask[k] = f.mag_gauss, True
        if f.abs_pressure_hpa is not None:
            prs[k], prs_mask[k] = 100.0 * f.abs_pressure_hpa, True
        if f.dvl_new:
            dvl[k], dvl_var[k], dvl_lock[k], dvl_mask[k] = f.dvl_velocity_m_s, f.dvl_variance_m2_s2, \
                f.dvl_bottom_lock, True
        if f.gps_new and f.gps_fix:
            gps_ne[k], gps_mask[k] = exact.p[k, :2] + f.gps_error_ned_m[:2], True
    origin = exact.origin
    r_m, r_n = origin.radii_m
    lat = origin.lat_deg + np.degrees(gps_ne[:, 0] / r_m)
    lon = origin.lon_deg + np.degrees(gps_ne[:, 1] / (r_n * math.cos(math.radians(origin.lat_deg))))
    return dataclasses.replace(
        exact, bg=bg, ba=np.array(suite.accel.bias), gyro=gyro, accel=accel, mag=mag, pressure_pa=prs,
        dvl_mask=dvl_mask, dvl=dvl, dvl_var=dvl_var, dvl_lock=dvl_lock, gps_mask=gps_mask, lat=lat, lon=lon,
        gps_std=suite.gps_h_std_m, mag_mask=mag_mask, pressure_mask=prs_mask)


def dead_reckon(truth: Truth, declination_rad: float = 0.0) -> np.ndarray:
    """(N, 2) north, east of the dead-reckoning baseline on the truth's sensor samples, no EKF.

    Start: the mean of the surface GPS fixes. At every bottom-locked DVL sample the
    velocity is rotated to NED by roll and pitch from the mean accelerometer and the
    tilt-compensated heading of the mean compass reading since the previous DVL
    sample (as a tilt-compensated compass does it), and held until the next one.
    """
    n = len(truth.t)
    g = truth.origin
    r_m, r_n = g.radii_m
    fixes = np.flatnonzero(truth.gps_mask)
    start = np.zeros(2)
    if len(fixes):
        start = np.array([np.mean(np.radians(truth.lat[fixes] - g.lat_deg)) * r_m,
                          np.mean(np.radians(truth.lon[fixes] - g.lon_deg)) * r_n * math.cos(math.radians(g.lat_deg))])
    acc_sum = np.concatenate((np.zeros((1, 3)), np.cumsum(truth.accel, axis=0)))
    mag_m = np.where(truth.mag_mask[:, None], truth.mag, 0.0)
    mag_sum = np.concatenate((np.zeros((1, 3)), np.cumsum(mag_m, axis=0)))
    mag_cnt = np.concatenate(([0], np.cumsum(truth.mag_mask)))
    v_ne = np.zeros((n, 2))
    held = np.zeros(2)
    prev = 0
    pings = np.flatnonzero(truth.dvl_mask)
    for j, k in enumerate(pings):
        if truth.dvl_lock[k] and mag_cnt[k + 1] > mag_cnt[prev]:
            f = (acc_sum[k + 1] - acc_sum[prev]) / (k + 1 - prev)
            m = (mag_sum[k + 1] - mag_sum[prev]) / (mag_cnt[k + 1] - mag_cnt[prev])
            roll = math.atan2(-f[1], -f[2])
            pitch = math.atan2(f[0], math.hypot(f[1], f[2]))
            yaw = tilt_compensated_heading(roll, pitch, *m)[0] + declination_rad
            held = Rotation.from_euler("ZYX", (yaw, pitch, roll)).apply(truth.dvl[k])[:2]
        end = pings[j + 1] if j + 1 < len(pings) else n
        v_ne[k:end] = held
        prev = k + 1
    dt = np.diff(truth.t)
    return start + np.concatenate((np.zeros((1, 2)), np.cumsum(v_ne[:-1] * dt[:, None], axis=0)))


def deployed_nav_config() -> NavConfig:
    """The autopilot's navigation as deployed: NAV_* from params/autopilot.yaml over the defaults."""
    import yaml

    from autopilot.files import PARAMS_DIR
    values = yaml.safe_load((PARAMS_DIR / "autopilot.yaml").read_text(encoding="utf-8")) or {}
    return NavConfig.from_params({k: float(v) for k, v in values.items() if k.startswith("NAV_")})


def run(seed: int = 1, distance_m: float = 1000.0, depth_m: float = 10.0, config: NavConfig | None = None,
        dvl_scale_bias: float = 0.0, mag_bias_deg: float = 0.0) -> dict:
    """The benchmark: figures as a dict (SI units; degrees where named).

    The EKF (``config``, default the deployed NAV_* parameters) and the dead-reckoning
    baseline run on the same sitl sensor samples (sensor seed ``seed``).
    predict_us / update_us: cost of one Navigator call as the scheduler pays it
    (preprocessing, models, EKF, bookkeeping), averaged over the run; ekf_*_us:
    the EKF's predict and fuse alone (a second, instrumented run).
    gyro_noise_sd_rad_s: the white noise of the gyro samples flown (reading less
    true rate and bias), the check that the sensors are sitl's.
    """
    config = config or deployed_nav_config()
    errors = {"dvl_scale_bias": dvl_scale_bias, "mag_bias_deg": mag_bias_deg}
    truth = sitl_sensor_truth(seed, distance_m, depth_m, **errors)
    t0 = time.perf_counter()
    res = run_navigator(truth, config)
    wall = time.perf_counter() - t0
    dr = dead_reckon(truth, math.radians(config.mag_declination_deg))
    core = {}
    short = sitl_sensor_truth(seed, min(distance_m, 100.0), depth_m, **errors)
    run_navigator(short, config, hooks=lambda k, nav: core.update(_timed_core(nav)) if k == 0 else None)
    seg = np.linalg.norm(np.diff(truth.p[:, :2], axis=0), axis=1)
    travelled = float(seg.sum())
    drift = float(np.linalg.norm(res.p[-1, :2] - truth.p[-1, :2]))
    dr_drift = float(np.linalg.norm(dr[-1] - truth.p[-1, :2]))
    start = int(round(5.0 / (truth.t[1] - truth.t[0])))  # after initialisation
    yaw_err = np.array([wrap_pi(a) for a in (res.yaw[start:] - truth.yaw[start:])])
    depth_err = res.p[start:, 2] - truth.p[start:, 2]
    h = res.navigator.health
    out = {
        "distance_m": travelled,
        "duration_s": float(truth.t[-1]),
        "drift_m": drift,
        "drift_pct_of_distance": 100.0 * drift / travelled,
        "dr_drift_m": dr_drift,
        "dr_drift_pct_of_distance": 100.0 * dr_drift / travelled,
        "max_horiz_error_m": float(np.max(np.linalg.norm(res.p[:, :2] - truth.p[:, :2], axis=1))),
        "dr_max_horiz_error_m": float(np.max(np.linalg.norm(dr - truth.p[:, :2], axis=1))),
        "heading_rms_deg": float(np.degrees(np.sqrt(np.mean(yaw_err ** 2)))),
        "depth_rms_m": float(np.sqrt(np.mean(depth_err ** 2))),
        "gyro_bias_error_deg_s": float(np.degrees(np.linalg.norm(res.bg[-1] - truth.bg[-1]))),
        "gyro_noise_sd_rad_s": float(np.std(truth.gyro - truth.rate_true - truth.bg)),
        "predict_us": 1e6 * res.predict_s / max(res.n_predict, 1),
        "update_us": 1e6 * res.update_s / max(res.n_update, 1),
        "ekf_predict_us": 1e6 * (core["predict"][0] / max(core["predict"][1], 1) - core["overhead"]),
        "ekf_update_us": 1e6 * (core["update"][0] / max(core["update"][1], 1) - core["overhead"]),
        "pos_horiz_sd_m": h.pos_horiz_sd_m,
        "mag_rejected": h.mag.rejected,
        "dvl_rejected": h.dvl.rejected,
        "good_to_control": h.good_to_control,
        "wall_s": wall,
        "steps": len(truth.t),
    }
    out["ok"] = bool(out["drift_pct_of_distance"] <= 0.5 and out["heading_rms_deg"] <= 1.0
                     and out["depth_rms_m"] <= 0.05 and out["predict_us"] <= 60.0 and out["update_us"] <= 40.0)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.bench.nav", description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true", help="last stdout line: one JSON object")
    ap.add_argument("--seed", type=int, default=1, help="sitl's sensor seed")
    ap.add_argument("--distance-m", type=float, default=1000.0)
    ap.add_argument("--depth-m", type=float, default=10.0)
    ap.add_argument("--dvl-scale-bias", type=float, default=0.0, help="added systematic DVL scale error (fraction)")
    ap.add_argument("--mag-bias-deg", type=float, default=0.0, help="added systematic compass heading error")
    args = ap.parse_args(argv)
    r = run(args.seed, args.distance_m, args.depth_m, dvl_scale_bias=args.dvl_scale_bias,
            mag_bias_deg=args.mag_bias_deg)
    print(f"lawnmower {r['distance_m']:.0f} m at {KNOT_M_S} m/s, {r['duration_s']:.0f} s, {r['steps']} steps, "
          f"sitl's sensors (seed {args.seed})")
    print(f"  drift            EKF {r['drift_m']:.2f} m = {r['drift_pct_of_distance']:.3f} % of distance "
          f"(target <= 0.5)"
          f" | dead reckoning {r['dr_drift_m']:.2f} m = {r['dr_drift_pct_of_distance']:.3f} %")
    print(f"  max horiz. error EKF {r['max_horiz_error_m']:.2f} m | dead reckoning {r['dr_max_horiz_error_m']:.2f} m")
    print(f"  heading RMS      {r['heading_rms_deg']:.3f} deg (target <= 1)")
    print(f"  depth RMS        {r['depth_rms_m']:.4f} m (target <= 0.05)")
    print(f"  gyro noise flown {math.degrees(r['gyro_noise_sd_rad_s']):.3f} deg/s per sample")
    print(f"  predict          {r['predict_us']:.1f} us/call (target <= 60)")
    print(f"  update           {r['update_us']:.1f} us/call (target <= 40)")
    print(f"  EKF alone        predict {r['ekf_predict_us']:.1f} us, update {r['ekf_update_us']:.1f} us")
    print(f"  ok               {r['ok']}")
    if args.json:
        print(json.dumps(r))
    return 0 if r["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
