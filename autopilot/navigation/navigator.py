"""The navigator: preprocessing -> error-state EKF -> state and health, one call per sensor sample.

The scheduler calls, each cycle (time in seconds of the sample, from the
clock object; never read here):

    nav.predict(t, gyro_rad_s, accel_m_s2)           # every IMU sample (loop rate)
    nav.update_magnetometer(mag_body_gauss)          # when fields_updated says so
    nav.update_pressure(abs_pressure_pa)
    nav.update_dvl(v_body_m_s, variance, bottom_lock)  # ODOMETRY, 5-10 Hz
    nav.update_gps(lat_deg, lon_deg, horizontal_std_m) # HIL_GPS fix at the surface
    nav.state, nav.health

Updates are applied at the time of the last predict (all sensors of a frame
share its time stamp). Until initialised (``NAV_INIT_N`` IMU samples and at
least one compass and one pressure sample, with the vehicle at rest near the
surface) the calls only collect: level from the mean specific force, heading
from the tilt-compensated compass, depth from pressure, gyro bias from the
mean rate (``NAV_GB_REST``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .config import NavConfig
from .ekf import (
    COMPASS_GAIN_MASK,
    GRAVITY_M_S2,
    IBA,
    IBG,
    ITH,
    N_STATES,
    ErrorStateEKF,
    euler_from_dcm,
    quat_from_euler,
    quat_to_dcm,
    tilt_compensated_heading,
    wrap_pi,
)
from .geodesy import GeoOrigin, geodetic_to_ned, ned_to_geodetic
from .preprocess import ChannelSpec, Preprocessor

SENSORS = ("gyro", "accel", "mag", "pressure", "dvl", "gps")


@dataclass(frozen=True)
class NavState:
    """The navigation solution at ``time_s`` (NED earth, FRD body, SI units)."""

    time_s: float
    position_ned_m: tuple
    velocity_ned_m_s: tuple
    velocity_body_m_s: tuple
    quaternion_wxyz: tuple
    roll_rad: float
    pitch_rad: float
    yaw_rad: float                  # (-pi, pi]
    body_rate_rad_s: tuple          # gyro minus estimated bias
    depth_m: float
    depth_rate_m_s: float


@dataclass(frozen=True)
class SensorHealth:
    present: bool          # a sample has been seen
    healthy: bool          # recent, not stuck, not persistently rejected
    test_ratio: float      # sqrt(NIS / gate) of the last gated update (>1 = rejected), 0 if none
    fused: int             # updates fused
    rejected: int          # updates refused by the innovation gate
    pre_rejected: int      # samples refused by preprocessing
    frozen: bool           # preprocessing sees a stuck value


@dataclass(frozen=True)
class NavHealth:
    time_s: float
    initialised: bool
    good_to_control: bool           # the single "control on this" flag (see Navigator.health)
    gyro: SensorHealth
    accel: SensorHealth
    mag: SensorHealth
    pressure: SensorHealth
    dvl: SensorHealth
    gps: SensorHealth
    dvl_bottom_lock: bool
    origin_set: bool
    pos_horiz_sd_m: float
    pos_vert_sd_m: float
    vel_sd_m_s: float               # sqrt of the trace of the velocity covariance
    heading_sd_rad: float
    gps_realigns: int
    dvl_realigns: int
    preprocess: dict = field(compare=False)   # per sensor: accepted and rejections by reason


class _Stats:
    """Mutable per-sensor bookkeeping behind SensorHealth."""

    __slots__ = ("present", "last_time", "last_ok_time", "fused", "rejected", "run", "ratio")

    def __init__(self) -> None:
        self.present = False
        self.last_time = -math.inf
        self.last_ok_time = -math.inf
        self.fused = self.rejected = self.run = 0
        self.ratio = 0.0


class Navigator:
    """Pure-logic AUV navigation: preprocessing, EKF, health. See module docstring."""

    def __init__(self, config: NavConfig | None = None):
        self.config = cfg = config or NavConfig()
        self.ekf = ErrorStateEKF(cfg.gyro_nd, cfg.accel_nd, cfg.gyro_bias_rw, cfg.accel_bias_rw, cfg.pos_rw)
        self._gates = {**cfg.gates, "transponder": cfg.gates["gps"]}
        self._rho_g = cfg.rho_kg_m3 * GRAVITY_M_S2
        self._dec_rad = math.radians(cfg.mag_declination_deg)
        self._r_mag = math.radians(cfg.mag_heading_sd_deg) ** 2
        self._r_baro = cfg.baro_sd_m ** 2
        self._h_baro = np.zeros(N_STATES)
        self._h_baro[2] = 1.0
        self._eye3 = np.eye(3)
        self._ht_gps = np.zeros((N_STATES, 2))
        self._ht_gps[0, 0] = self._ht_gps[1, 1] = 1.0
        fz = cfg.frozen_s
        self.pre = Preprocessor([
            ChannelSpec("gyro", 0.0, 35.0, cfg.jump_gyro, 20.0, fz, 5, cfg.imu_lpf_hz),
            ChannelSpec("accel", 0.0, 160.0, cfg.jump_accel, 100.0, fz, 5, cfg.imu_lpf_hz),
            ChannelSpec("mag", 0.05, 2.0, cfg.jump_mag, 2.0, fz, 5, 0.0),
            ChannelSpec("pressure", 5e4, 1.5e7, cfg.jump_pressure, 5e4, cfg.frozen_baro_s, 5, cfg.baro_lpf_hz),
            ChannelSpec("dvl", 0.0, 10.0, cfg.jump_dvl, 5.0, fz * 4.0, 3, 0.0),
        ])
        self._stats = {s: _Stats() for s in SENSORS}
        self._stats["transponder"] = _Stats()        # not in NavHealth's sensors: counted on its own
        self.origin: GeoOrigin | None = None
        self.initialised = False
        self.time_s = 0.0
        self._gyro = None      # last good IMU sample (replaces a rejected one)
        self._accel = None
        self._acc = {"gyro": [0.0] * 3, "accel": [0.0] * 3, "mag": [0.0] * 3, "pressure": 0.0,
                     "n_imu": 0, "n_mag": 0, "n_prs": 0, "t0": None}
        self._dvl_lock = False
        self._dvl_before_init = None
        self.gps_realigns = 0
        self.dvl_realigns = 0
        self.imu_substituted = 0

    # ----------------------------------------------------------------- origin
    def set_origin(self, lat_deg: float, lon_deg: float) -> None:
        """Fix the geodetic point of local NED (0, 0). Raises ValueError on a bad point."""
        self.origin = GeoOrigin(float(lat_deg), float(lon_deg))

    def ned_to_geodetic(self, north_m: float, east_m: float, down_m: float = 0.0) -> tuple:
        if self.origin is None:
            raise ValueError("navigation origin not set")
        return ned_to_geodetic(self.origin, north_m, east_m, down_m)

    def geodetic_to_ned(self, lat_deg: float, lon_deg: float, depth_m: float = 0.0) -> tuple:
        if self.origin is None:
            raise ValueError("navigation origin not set")
        return geodetic_to_ned(self.origin, lat_deg, lon_deg, depth_m)

    # --------------------------------------------------------------- predict
    def predict(self, time_s: float, gyro_rad_s, accel_m_s2) -> None:
        """Propagate to ``time_s`` with one IMU sample (body FRD; specific force, at rest (0, 0, -g))."""
        t = float(time_s)
        st_g, st_a = self._stats["gyro"], self._stats["accel"]
        st_g.present = st_a.present = True
        st_g.last_time = st_a.last_time = t
        g = self.pre.process("gyro", t, (float(gyro_rad_s[0]), float(gyro_rad_s[1]), float(gyro_rad_s[2])))
        a = self.pre.process("accel", t, (float(accel_m_s2[0]), float(accel_m_s2[1]), float(accel_m_s2[2])))
        if g is not None:
            st_g.last_ok_time = t
            self._gyro = g
        if a is not None:
            st_a.last_ok_time = t
            self._accel = a
        if not self.initialised:
            if g is not None and a is not None:
                acc = self._acc
                if acc["t0"] is None:
                    acc["t0"] = t
                for i in range(3):
                    acc["gyro"][i] += g[i]
                    acc["accel"][i] += a[i]
                acc["n_imu"] += 1
            self.time_s = t
            self._try_init()
            return
        if g is None or a is None:
            if self._gyro is None or self._accel is None:
                return
            self.imu_substituted += 1
            g, a = self._gyro, self._accel
        dt = t - self.time_s
        if not dt > 0.0:
            return  # repeated or out-of-order stamp: nothing to integrate
        self.ekf.predict(dt, g[0], g[1], g[2], a[0], a[1], a[2])
        self.time_s = t

    # ---------------------------------------------------------------- updates
    def _gate(self, name: str, y, H: np.ndarray, R) -> bool:
        """Fuse through the gate: scalar (y float, H = h (15,), R float) or vector (H = H' (15, m))."""
        st = self._stats[name]
        gate = self._gates[name]
        if isinstance(y, float):
            ok = self.ekf.fuse_scalar(y, H, R, gate, COMPASS_GAIN_MASK if name == "mag" else None)
        else:
            ok = self.ekf.fuse(y, H, R, gate)
        nis = self.ekf.nis
        st.ratio = math.sqrt(nis / gate) if nis >= 0.0 else math.inf
        if ok:
            st.fused += 1
            st.run = 0
            st.last_ok_time = self.time_s
        else:
            st.rejected += 1
            st.run += 1
        return ok

    def _seen(self, name: str) -> _Stats:
        st = self._stats[name]
        st.present = True
        st.last_time = self.time_s
        return st

    def update_magnetometer(self, mag_body_gauss) -> bool:
        """Fuse the tilt-compensated compass heading (+ declination). True if fused."""
        self._seen("mag")
        m = self.pre.process("mag", self.time_s, (float(mag_body_gauss[0]), float(mag_body_gauss[1]),
                                                  float(mag_body_gauss[2])))
        if m is None:
            return False
        if not self.initialised:
            acc = self._acc
            for i in range(3):
                acc["mag"][i] += m[i]
            acc["n_mag"] += 1
            self._try_init()
            return False
        ekf = self.ekf
        r = ekf.R
        roll = math.atan2(r[7], r[8])
        pitch = -math.asin(max(-1.0, min(1.0, r[6])))
        mxl, myl, mzl = _level_field(roll, pitch, m)
        horiz = math.sqrt(mxl * mxl + myl * myl)
        if horiz < self.config.mag_horiz_min_g:
            return False
        heading = math.atan2(-myl, mxl)
        yaw, h = ekf.compass_model(roll, pitch, mxl, myl, mzl)
        y = wrap_pi(heading + self._dec_rad - yaw)  # angle-safe residual
        return self._gate("mag", y, h, self._r_mag)

    def update_pressure(self, abs_pressure_pa: float) -> bool:
        """Fuse depth = (p - NAV_P0_PA) / (NAV_RHO_KG_M3 g). True if fused."""
        self._seen("pressure")
        pr = self.pre.process("pressure", self.time_s, (float(abs_pressure_pa),))
        if pr is None:
            return False
        depth = (pr[0] - self.config.surface_pressure_pa) / self._rho_g
        if not self.initialised:
            self._acc["pressure"] += depth
            self._acc["n_prs"] += 1
            self._try_init()
            return False
        y = depth - self.ekf.p[2]
        return self._gate("pressure", y, self._h_baro, self._r_baro)

    def update_dvl(self, velocity_body_m_s, variance_m2_s2: float, bottom_lock: bool) -> bool:
        """Fuse DVL body velocity over bottom (FRD, m/s), only with bottom lock. True if fused."""
        st = self._seen("dvl")
        self._dvl_lock = bool(bottom_lock)
        if not bottom_lock:
            return False
        vm = self.pre.process("dvl", self.time_s, (float(velocity_body_m_s[0]), float(velocity_body_m_s[1]),
                                                   float(velocity_body_m_s[2])))
        if vm is None:
            return False
        if not self.initialised:
            self._dvl_before_init = vm          # a vehicle drifting in a current starts with that velocity
            return False
        cfg = self.config
        speed = math.sqrt(vm[0] * vm[0] + vm[1] * vm[1] + vm[2] * vm[2])
        var = float(variance_m2_s2) if variance_m2_s2 is not None else math.nan
        floor = cfg.dvl_sd_floor + cfg.dvl_sd_scale * speed
        if not (math.isfinite(var) and var > 0.0):
            var = floor * floor
        var = max(var, cfg.dvl_sd_floor ** 2)
        vb, H = self.ekf.body_velocity_model()
        y = (vm[0] - vb[0], vm[1] - vb[1], vm[2] - vb[2])
        R = self._eye3 * var
        ok = self._gate("dvl", y, H, R)
        if not ok and st.run >= cfg.dvl_reset_n:
            # persistently refused while the compass and depth agree: the velocity
            # estimate has left its covariance (long dropout); realign to the DVL
            r = self.ekf.R
            vn = [r[3 * i] * vm[0] + r[3 * i + 1] * vm[1] + r[3 * i + 2] * vm[2] for i in range(3)]
            self.ekf.reset_velocity(vn[0], vn[1], vn[2], var)
            self.dvl_realigns += 1
            st.run = 0
            st.last_ok_time = self.time_s
            return True
        return ok

    def update_gps(self, lat_deg: float, lon_deg: float, horizontal_std_m: float) -> bool:
        """Fuse a surface GPS fix as N, E position. True if fused (or realigned).

        Without an origin, the first fix sets it so that the current estimate
        keeps its local coordinates. After NAV_GPS_RST_N consecutive gated
        fixes the horizontal position is realigned to GPS (the dive's drift
        exceeded what the covariance admits).
        """
        st = self._seen("gps")
        lat, lon, std = float(lat_deg), float(lon_deg), float(horizontal_std_m)
        if not (math.isfinite(lat) and math.isfinite(lon) and -90.0 < lat < 90.0 and -180.0 <= lon <= 360.0):
            return False
        if not self.initialised:
            return False
        if not (math.isfinite(std) and std > 0.0):
            std = 10.0 * self.config.gps_sd_min_m
        std = max(std, self.config.gps_sd_min_m)
        ekf = self.ekf
        if self.origin is None:
            provisional = GeoOrigin(lat, lon)
            olat, olon, _ = ned_to_geodetic(provisional, -ekf.p[0], -ekf.p[1])
            self.set_origin(olat, olon)
            # The origin is this one fix, so where the vehicle is in it is known to the fix's accuracy,
            # not to NAV_POS_INIT_SD: otherwise the first fix's error stays for minutes.
            if ekf.P[0, 0] < std * std:
                ekf.reset_position_horizontal(ekf.p[0], ekf.p[1], std * std)
            return True
        n, e, _ = geodetic_to_ned(self.origin, lat, lon)
        y = (n - ekf.p[0], e - ekf.p[1])
        R = np.diag((std * std, std * std))
        ok = self._gate("gps", y, self._ht_gps, R)
        if not ok and st.run >= self.config.gps_reset_n:
            ekf.reset_position_horizontal(n, e, std * std)
            self.gps_realigns += 1
            st.run = 0
            st.last_ok_time = self.time_s
            return True
        return ok

    def update_transponder(self, range_m: float, bearing_rad: float, age_s: float, transponder_ned_m,
                           range_sd_m: float, bearing_sd_rad: float) -> bool:
        """Fuse a homing transponder's fix: the slant range and the true bearing from the vehicle to a
        transponder at the known local position ``transponder_ned_m``, taken ``age_s`` ago (its acoustic
        travel). An EKF measurement update on position, h(p) = (|T - p|, atan2(T_e - p_e, T_n - p_n)),
        evaluated where the vehicle was when the fix was taken (p - v age), gated like GPS (NAV_GATE_GPS).
        True if fused. Within 3 m horizontally the bearing is ill-conditioned: the fix is not used."""
        self._seen("transponder")
        if not (self.initialised and all(map(math.isfinite, (range_m, bearing_rad, age_s)))
                and range_m > 0.0 and 0.0 <= age_s <= 10.0):
            return False
        p, v = self.ekf.p, self.ekf.v
        then = [p[i] - v[i] * age_s for i in range(3)]
        if (then[0] - transponder_ned_m[0]) ** 2 + (then[1] - transponder_ned_m[1]) ** 2 < 9.0:
            return False
        (r, b), Ht = transponder_model(then, transponder_ned_m)
        y = (range_m - r, wrap_pi(bearing_rad - b))
        R = np.diag((range_sd_m * range_sd_m, bearing_sd_rad * bearing_sd_rad))
        return self._gate("transponder", y, Ht, R)

    @property
    def transponder_counts(self) -> dict:
        st = self._stats["transponder"]
        return {"fused": st.fused, "rejected": st.rejected, "ratio": st.ratio}

    # --------------------------------------------------------- initialisation
    def _try_init(self) -> None:
        acc, cfg = self._acc, self.config
        if acc["n_imu"] < cfg.init_samples or acc["n_mag"] < 1 or acc["n_prs"] < 1:
            return
        n, nm = acc["n_imu"], acc["n_mag"]
        f = [x / n for x in acc["accel"]]
        m = [x / nm for x in acc["mag"]]
        gmean = [x / n for x in acc["gyro"]]
        depth = acc["pressure"] / acc["n_prs"]
        g_meas = math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2)
        if g_meas < 0.5 * GRAVITY_M_S2:
            self._acc = {**acc, "gyro": [0.0] * 3, "accel": [0.0] * 3, "n_imu": 0}  # not at rest
            return
        roll = math.atan2(-f[1], -f[2])
        pitch = math.atan2(f[0], math.hypot(f[1], f[2]))
        heading, horiz = tilt_compensated_heading(roll, pitch, *m)
        if horiz < cfg.mag_horiz_min_g:
            return
        yaw = wrap_pi(heading + self._dec_rad)
        q = quat_from_euler(roll, pitch, yaw)
        bg = gmean if cfg.gyro_bias_from_rest else [0.0, 0.0, 0.0]
        dt = (self.time_s - acc["t0"]) / (n - 1) if n > 1 and self.time_s > acc["t0"] else 0.02
        # covariance: tilt error from averaged accel noise and accel bias, dtheta = [f]x e / g^2
        # (at rest f = R'(-g) + ba + noise, and the levelled attitude absorbs the part of
        # ba + noise perpendicular to f) - so tilt and accel bias start correlated
        P = np.zeros((N_STATES, N_STATES))
        P[0, 0] = P[1, 1] = cfg.pos_init_sd ** 2
        P[2, 2] = cfg.baro_sd_m ** 2 / acc["n_prs"]
        for i in range(3, 6):
            P[i, i] = cfg.vel_init_sd ** 2
        var_noise = cfg.accel_nd ** 2 / dt / n
        var_ba = cfg.accel_bias_init_sd ** 2
        A = np.array([[0.0, -f[2], f[1]], [f[2], 0.0, -f[0]], [-f[1], f[0], 0.0]]) / (g_meas * g_meas)
        P[ITH:ITH + 3, ITH:ITH + 3] = A @ A.T * (var_noise + var_ba)
        P[ITH:ITH + 3, IBA:IBA + 3] = A * var_ba
        P[IBA:IBA + 3, ITH:ITH + 3] = A.T * var_ba
        for i in range(3):
            P[IBG + i, IBG + i] = cfg.gyro_bias_init_sd ** 2
            P[IBA + i, IBA + i] = var_ba
        self.ekf.set_state((0.0, 0.0, depth), (0.0, 0.0, 0.0), q, bg, (0.0, 0.0, 0.0), P)
        # heading: the initial yaw makes the compass residual zero, h . dtheta = -noise,
        # with h the full compass row (tilt error leaks in through the inclination).
        # So dtheta_z = c . (dtheta_x, dtheta_y) - noise / h_z: yaw starts correlated
        # with tilt and accel bias; build it by that linear map.
        self.ekf.set_state((0.0, 0.0, depth), (0.0, 0.0, 0.0), q, bg, (0.0, 0.0, 0.0), P)
        _, h = self.ekf.compass_model(roll, pitch, *_level_field(roll, pitch, m))
        L = np.eye(N_STATES)
        L[ITH + 2, ITH + 2] = 0.0
        L[ITH + 2, ITH] = -h[ITH] / h[ITH + 2]
        L[ITH + 2, ITH + 1] = -h[ITH + 1] / h[ITH + 2]
        P = L @ P @ L.T
        P[ITH + 2, ITH + 2] += math.radians(cfg.mag_heading_sd_deg) ** 2 / nm / h[ITH + 2] ** 2
        v0 = (0.0, 0.0, 0.0)
        if self._dvl_before_init is not None:
            # Start at the DVL's velocity over the bottom rather than at rest.
            r = quat_to_dcm(*q)
            vb = self._dvl_before_init
            v0 = tuple(r[3 * i] * vb[0] + r[3 * i + 1] * vb[1] + r[3 * i + 2] * vb[2] for i in range(3))
        self.ekf.set_state((0.0, 0.0, depth), v0, q, bg, (0.0, 0.0, 0.0), P)
        self.ekf.omega = tuple(g - b for g, b in zip(self._gyro, bg)) if self._gyro else (0.0, 0.0, 0.0)
        self.initialised = True

    # ------------------------------------------------------------------ outputs
    @property
    def state(self) -> NavState:
        ekf = self.ekf
        r = ekf.R
        roll, pitch, yaw = euler_from_dcm(r)
        p, v = ekf.p, ekf.v
        return NavState(
            time_s=self.time_s,
            position_ned_m=(p[0], p[1], p[2]),
            velocity_ned_m_s=(v[0], v[1], v[2]),
            velocity_body_m_s=ekf.body_velocity(),
            quaternion_wxyz=ekf.q,
            roll_rad=roll, pitch_rad=pitch, yaw_rad=yaw,
            body_rate_rad_s=tuple(ekf.omega),
            depth_m=p[2], depth_rate_m_s=v[2],
        )

    @property
    def covariance(self) -> np.ndarray:
        """Copy of the 15x15 error-state covariance (order: ekf.STATE_NAMES)."""
        return self.ekf.P.copy()

    def heading_sd_rad(self) -> float:
        _, h = self.ekf.heading_model()
        v = float(h.dot(self.ekf.P).dot(h))  # h is the EKF's scratch row; used at once
        return math.sqrt(max(v, 0.0))

    def _sensor_health(self, name: str, aided: bool) -> SensorHealth:
        st, cfg = self._stats[name], self.config
        ch = self.pre.channels.get(name)
        frozen = bool(ch is not None and ch.frozen)
        # Time-based (a sensor's own timeout, a few of its sample periods): the fault monitor
        # need not debounce these again. A DVL that lost bottom lock is not fused, so loss
        # of lock and dropout are the same condition here.
        recent = self.time_s - st.last_ok_time <= cfg.timeout_s(name)
        healthy = st.present and recent and not frozen and st.run < cfg.reject_unhealthy_n
        return SensorHealth(
            present=st.present, healthy=bool(healthy and (self.initialised or not aided)),
            test_ratio=st.ratio, fused=st.fused, rejected=st.rejected,
            pre_rejected=ch.rejected if ch is not None else 0, frozen=frozen,
        )

    @property
    def good_to_control(self) -> bool:
        """The control flag alone (cheap enough for every cycle; ``health`` costs ~50 us)."""
        if not self.initialised:
            return False
        cfg, ekf = self.config, self.ekf
        st = self._stats
        over = (cfg.fs_thresh > 0.0 and st["mag"].ratio >= cfg.fs_thresh and st["dvl"].ratio >= cfg.fs_thresh)
        if over or not self._sensor_health("pressure", True).healthy:
            return False
        if not all(math.isfinite(x) for x in (*ekf.p, *ekf.v, *ekf.q)):
            return False
        hdg = self.heading_sd_rad()
        return bool(hdg <= math.radians(cfg.heading_sd_max_deg))  # False for NaN too

    @property
    def health(self) -> NavHealth:
        """Per-sensor health and the one control flag.

        good_to_control = initialised, finite, depth healthy, heading std under
        NAV_HDG_SD_MAX, and not (compass ratio >= NAV_FS_THRESH and velocity
        ratio >= NAV_FS_THRESH) - ArduSub's ekf_over_threshold() with
        FS_EKF_THRESH. Persistence (ArduSub waits ~1 s) belongs to the failsafe.
        """
        P = self.ekf.P
        sens = {s: self._sensor_health(s, s not in ("gyro", "accel")) for s in SENSORS}
        if self.initialised:
            pos_h = math.sqrt(max(P[0, 0] + P[1, 1], 0.0))
            pos_v = math.sqrt(max(P[2, 2], 0.0))
            vel = math.sqrt(max(P[3, 3] + P[4, 4] + P[5, 5], 0.0))
            hdg = self.heading_sd_rad()
        else:
            pos_h = pos_v = vel = hdg = math.inf
        return NavHealth(
            time_s=self.time_s, initialised=self.initialised, good_to_control=self.good_to_control,
            **sens, dvl_bottom_lock=self._dvl_lock, origin_set=self.origin is not None,
            pos_horiz_sd_m=pos_h, pos_vert_sd_m=pos_v, vel_sd_m_s=vel, heading_sd_rad=hdg,
            gps_realigns=self.gps_realigns, dvl_realigns=self.dvl_realigns,
            preprocess=self.pre.report(),
        )


def transponder_model(p, transponder_ned_m) -> tuple[tuple[float, float], np.ndarray]:
    """The transponder's (slant range, true bearing from the vehicle to it) seen from position ``p``, and
    its transposed Jacobian (15, 2) on the error state (position only)."""
    d = [transponder_ned_m[i] - p[i] for i in range(3)]
    h2 = d[0] * d[0] + d[1] * d[1]
    r = math.sqrt(h2 + d[2] * d[2])
    Ht = np.zeros((N_STATES, 2))
    Ht[0:3, 0] = [-d[0] / r, -d[1] / r, -d[2] / r]            # d range / d p
    Ht[0, 1], Ht[1, 1] = d[1] / h2, -d[0] / h2                 # d bearing / d p
    return (r, math.atan2(d[1], d[0])), Ht


def _level_field(roll: float, pitch: float, m) -> tuple:
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    my1 = cr * m[1] - sr * m[2]
    mz1 = sr * m[1] + cr * m[2]
    return cp * m[0] + sp * mz1, my1, -sp * m[0] + cp * mz1
