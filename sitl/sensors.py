"""Sensors: what the vehicle's instruments read, from the true state.

Every sensor is a ``Channel``: it samples at its own rate, adds a bias
(fixed + drawn at turn-on + a random walk where the part has one, bounded by a
correlation time where its source gives one) and white
Gaussian noise, quantises to the part's resolution, and delivers the sample
``latency_s`` after it was taken. Each channel draws from its own seeded
stream (``SeedSequence.spawn``; sitl.noise), so a fixed seed repeats a run
and another seed changes only the noise. Faults set at run time (SIM_*
parameters, sitl.params): dropout (no new samples), stuck (the last output
repeated), a bias step added to each axis, and a noise scale.

Units are those of the MAVLink messages that carry them (docs/PLANT.md):
accelerometer m/s^2 (specific force, body FRD), gyro rad/s (body FRD),
magnetometer gauss (body FRD), pressure hPa, DVL m/s (body FRD, over the
bottom) and altitude m, GPS position error m (NED). The DVL is four beams over
the environment's seabed (sitl/dvl.py): its channel adds bias, latency and the
faults; the beams give the noise, the lock and the altitude.

Parameters come from the vehicle YAML's ``sensors`` section; every figure
there names its datasheet (or says that it is assumed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .dvl import JanusDvl
from .environment import Environment
from .noise import NormalStream

# The order of the spawned noise streams; never reorder (it would change every run's noise).
STREAMS = ("accel", "gyro", "compass", "pressure", "dvl", "gps", "sea")
_NO_PING = (False, math.nan, 0, math.nan, False)


class SensorConfigError(ValueError):
    """A sensors section that cannot be used."""


class Channel:
    """One instrument with ``dim`` axes. ``offer(t, truth_fn)`` samples when due;
    ``take(t)`` returns the newest sample whose latency has passed (or None)."""

    def __init__(self, name: str, dim: int, rate_hz: float, noise_std, seed, *, bias=0.0,
                 turn_on_bias_sigma=0.0, bias_rw=0.0, bias_tau_s: float = 0.0, quant=0.0, latency_s: float = 0.0,
                 gm_sigma=0.0, gm_tau_s: float = 0.0):
        if not rate_hz > 0:
            raise SensorConfigError(f"{name}: rate_hz must be > 0")
        if latency_s < 0:
            raise SensorConfigError(f"{name}: latency_s must be >= 0")
        self.name = name
        self.dim = dim
        self.rate_hz = float(rate_hz)
        self.period_s = 1.0 / self.rate_hz
        self.latency_s = float(latency_s)
        self.noise_std = self._axes(noise_std, "noise")
        self.bias_rw = self._axes(bias_rw, "bias random walk")       # units / sqrt(s)
        self.quant = self._axes(quant, "quantisation")
        self.noise = NormalStream(seed)
        tob = self._axes(turn_on_bias_sigma, "turn-on bias")
        fixed = self._axes(bias, "bias")
        self.bias = [b + s * self.noise.next() if s else b for b, s in zip(fixed, tob)]
        sqrt_dt = math.sqrt(self.period_s)
        self._rw_step = [k * sqrt_dt for k in self.bias_rw] if any(self.bias_rw) else None
        # With a correlation time the walk is bounded: a first-order Gauss-Markov bias from 0 about the
        # turn-on bias, b_k+1 = phi b_k + k sqrt(tau/2 (1 - phi^2)) n_k (Maybeck 4-114; the ADIS16448
        # model of rotors_simulator's gazebo_imu_plugin). Without one it is the unbounded random walk.
        self._bias_base = list(self.bias)
        self._bias_phi = 1.0
        if bias_tau_s < 0:
            raise SensorConfigError(f"{name}: the bias correlation time must be >= 0")
        if bias_tau_s > 0 and self._rw_step:
            self._bias_phi = math.exp(-self.period_s / bias_tau_s)
            gain = math.sqrt(bias_tau_s / 2.0 * (1.0 - self._bias_phi ** 2))
            self._rw_step = [k * gain for k in self.bias_rw]
        self._noisy = any(self.noise_std)
        # First-order Gauss-Markov error per axis (a receiver's slowly wandering error), stationary from
        # the start: e_k+1 = phi e_k + sigma sqrt(1 - phi^2) n_k, phi = exp(-period / tau).
        gm = self._axes(gm_sigma, "Gauss-Markov sigma")
        self._gm = None
        if any(gm):
            if not gm_tau_s > 0:
                raise SensorConfigError(f"{name}: a Gauss-Markov error needs a correlation time > 0")
            phi = math.exp(-self.period_s / gm_tau_s)
            self._gm_phi, self._gm_q = phi, [sg * math.sqrt(1.0 - phi * phi) for sg in gm]
            self._gm = [sg * n for sg, n in zip(gm, self.noise.take(dim))]
        self._quantised = any(self.quant)
        self.next_sample_s = 0.0
        self.pending: list[tuple[float, list[float]]] = []
        self.last: list[float] | None = None
        # faults (SIM_* parameters)
        self.dropout = False
        self.stuck = False
        self.bias_step = [0.0] * dim
        self.noise_scale = 1.0

    def _axes(self, value, what: str) -> list[float]:
        if isinstance(value, (int, float)):
            return [float(value)] * self.dim
        value = [float(v) for v in value]
        if len(value) != self.dim:
            raise SensorConfigError(f"{self.name}: {what} needs 1 or {self.dim} numbers")
        return value

    def measure(self, truth) -> list[float]:
        """One noisy, biased, quantised reading of ``truth`` (advances the bias random walk)."""
        bias = self.bias
        if self._rw_step:
            phi = self._bias_phi
            for i, (k, n) in enumerate(zip(self._rw_step, self.noise.take(self.dim))):
                if phi < 1.0:
                    base = self._bias_base[i]
                    bias[i] = base + phi * (bias[i] - base) + k * n
                else:
                    bias[i] += k * n
        out = [t + b + s for t, b, s in zip(truth, bias, self.bias_step)]
        if self._gm is not None:
            phi, ns = self._gm_phi, self.noise_scale
            self._gm = [phi * e + q * n for e, q, n in zip(self._gm, self._gm_q, self.noise.take(self.dim))]
            out = [y + ns * e for y, e in zip(out, self._gm)]
        if self._noisy:
            ns = self.noise_scale
            out = [y + ns * sd * n for y, sd, n in zip(out, self.noise_std, self.noise.take(self.dim))]
        if self._quantised:
            out = [q * round(y / q) if q else y for y, q in zip(out, self.quant)]
        return out

    def offer(self, t_s: float, truth_fn) -> None:
        """Take a sample if one is due at t_s (truth_fn() gives the true values, called only then)."""
        if t_s + 1e-9 < self.next_sample_s:
            return
        # Keep the schedule on the rate's grid even if frames do not divide it.
        self.next_sample_s += self.period_s * max(1, math.floor((t_s + 1e-9 - self.next_sample_s) / self.period_s) + 1)
        if self.dropout:
            return
        if self.stuck and self.last is not None:
            value = list(self.last)
        else:
            value = self.measure(truth_fn())
        self.pending.append((t_s + self.latency_s, value))

    def take(self, t_s: float) -> list[float] | None:
        """The newest sample delivered by t_s, once; None when nothing new arrived."""
        if not self.pending or self.pending[0][0] > t_s + 1e-9:
            return None
        out = None
        while self.pending and self.pending[0][0] <= t_s + 1e-9:
            out = self.pending.pop(0)[1]
        self.last = out
        return out


@dataclass
class SensorFrame:
    """What is new at one frame; None for a sensor with nothing new."""

    accel_m_s2: list | None = None
    gyro_rad_s: list | None = None
    mag_gauss: list | None = None
    abs_pressure_hpa: float | None = None
    temperature_c: float = 4.0
    dvl_velocity_m_s: list | None = None        # None in the frame when no DVL ping; NaNs when no lock
    dvl_new: bool = False
    dvl_bottom_lock: bool = False
    dvl_variance_m2_s2: float = float("nan")
    dvl_beams_locked: int = 0
    altitude_m: float = float("nan")            # mean vertical range of the locked beams; nan if none
    dvl_too_close: bool = False                 # no lock because the bottom is nearer than the minimum
    gps_new: bool = False
    gps_fix: bool = False
    gps_error_ned_m: list | None = None
    gps_h_std_m: float = float("nan")
    gps_v_std_m: float = float("nan")


def _get(cfg: dict, key: str, default):
    v = cfg.get(key, default)
    return default if v is None else v


class SensorSuite:
    """All instruments of a vehicle. ``sample(t, x, nu_dot_fn)`` -> SensorFrame."""

    def __init__(self, config: dict, env: Environment, seed: int | np.random.SeedSequence = 0):
        self.env = env
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        children = dict(zip(STREAMS, ss.spawn(len(STREAMS))))
        self.sea_seed = children["sea"]
        try:
            self._build(config or {}, children)
        except (TypeError, ValueError) as exc:
            if isinstance(exc, SensorConfigError):
                raise
            raise SensorConfigError(f"sensors: {exc}") from None

    def _build(self, config: dict, seeds: dict) -> None:
        imu = config.get("imu", {}) or {}
        rate = float(_get(imu, "rate_hz", 50.0))
        # White noise given as a density N (units/sqrt(Hz)) becomes a per-sample std N sqrt(rate).
        acc_std = _get(imu, "accel_noise_m_s2", None)
        if acc_std is None:
            acc_std = float(_get(imu, "accel_noise_density", 0.0)) * math.sqrt(rate)
        gyr_std = _get(imu, "gyro_noise_rad_s", None)
        if gyr_std is None:
            gyr_std = float(_get(imu, "gyro_noise_density", 0.0)) * math.sqrt(rate)
        lat = float(_get(imu, "latency_s", 0.0))
        self.accel = Channel("accel", 3, rate, acc_std, seeds["accel"], latency_s=lat,
                             bias=_get(imu, "accel_bias_m_s2", 0.0),
                             turn_on_bias_sigma=_get(imu, "accel_turn_on_bias_sigma", 0.0),
                             bias_rw=_get(imu, "accel_bias_random_walk", 0.0),
                             bias_tau_s=float(_get(imu, "accel_bias_correlation_time_s", 0.0)),
                             quant=_get(imu, "accel_quant_m_s2", 0.0))
        self.gyro = Channel("gyro", 3, rate, gyr_std, seeds["gyro"], latency_s=lat,
                            bias=_get(imu, "gyro_bias_rad_s", 0.0),
                            turn_on_bias_sigma=_get(imu, "gyro_turn_on_bias_sigma", 0.0),
                            bias_rw=_get(imu, "gyro_bias_random_walk", 0.0),
                            bias_tau_s=float(_get(imu, "gyro_bias_correlation_time_s", 0.0)),
                            quant=_get(imu, "gyro_quant_rad_s", 0.0))
        c = config.get("compass", {}) or {}
        self.compass = Channel("compass", 3, float(_get(c, "rate_hz", 50.0)), _get(c, "noise_gauss", 0.0),
                               seeds["compass"], bias=_get(c, "bias_gauss", 0.0),
                               quant=_get(c, "quant_gauss", 0.0), latency_s=float(_get(c, "latency_s", 0.0)))
        p = config.get("pressure", {}) or {}
        self.pressure = Channel("pressure", 1, float(_get(p, "rate_hz", 50.0)), _get(p, "noise_hpa", 0.0),
                                seeds["pressure"], bias=_get(p, "bias_hpa", 0.0),
                                quant=_get(p, "quant_hpa", 0.0), latency_s=float(_get(p, "latency_s", 0.0)))
        d = config.get("dvl", {}) or {}
        # The channel carries bias, latency, quantisation and the faults; the beams the noise (sitl/dvl.py).
        self.dvl = Channel("dvl", 3, float(_get(d, "rate_hz", 10.0)), 0.0, seeds["dvl"],
                           bias=_get(d, "bias_m_s", 0.0), turn_on_bias_sigma=_get(d, "turn_on_bias_sigma_m_s", 0.0),
                           quant=_get(d, "quant_m_s", 0.0), latency_s=float(_get(d, "latency_s", 0.0)))
        self.dvl_min_altitude_m = float(_get(d, "min_altitude_m", 0.3))
        self.dvl_max_altitude_m = float(_get(d, "max_altitude_m", 80.0))
        self.dvl_beams = JanusDvl(float(_get(d, "beam_angle_deg", 30.0)),
                                  tuple(_get(d, "beam_azimuths_deg", (45.0, 135.0, 225.0, 315.0))),
                                  self.dvl_min_altitude_m, self.dvl_max_altitude_m,
                                  float(_get(d, "max_incidence_deg", 60.0)), float(_get(d, "noise_m_s", 0.0)),
                                  float(_get(d, "noise_frac", 0.0)), float(_get(d, "range_noise_frac", 0.0)))
        self.dvl_rate_hz = self.dvl.rate_hz
        g = config.get("gps", {}) or {}
        white_h, white_v = float(_get(g, "noise_h_m", 1.5)), float(_get(g, "noise_v_m", 3.0))
        gm_h, gm_v = float(_get(g, "gm_h_m", 0.0)), float(_get(g, "gm_v_m", 0.0))
        # The receiver reports its whole error (eph, epv): white and correlated parts together.
        self.gps_h_std_m, self.gps_v_std_m = math.hypot(white_h, gm_h), math.hypot(white_v, gm_v)
        self.gps = Channel("gps", 3, float(_get(g, "rate_hz", 5.0)), [white_h, white_h, white_v], seeds["gps"],
                           gm_sigma=[gm_h, gm_h, gm_v], gm_tau_s=float(_get(g, "gm_tau_s", 0.0)),
                           latency_s=float(_get(g, "latency_s", 0.0)))
        self.gps_antenna_depth_m = float(_get(g, "max_depth_m", 0.3))
        self.channels = {"accel": self.accel, "gyro": self.gyro, "compass": self.compass,
                         "pressure": self.pressure, "dvl": self.dvl, "gps": self.gps}
        self.temperature_c = self.env.water_temperature_c
        self._dvl_velocity = [0.0, 0.0, 0.0]        # the last ping's solved velocity (the channel's truth)
        self._dvl_pings: dict[float, tuple] = {}     # delivery time -> (velocity ok, variance, altitude, ...)

    # -- the frame -----------------------------------------------------------
    def sample(self, t_s: float, x, nu_dot_fn) -> SensorFrame:
        """Sample every sensor that is due at t_s and collect what is delivered now.
        x is the true state (13 floats); nu_dot_fn() gives the body acceleration
        [u_dot .. r_dot] (called only when the accelerometer samples)."""
        env = self.env
        qw, qx, qy, qz = x[3], x[4], x[5], x[6]
        u, v, w, p, q, r = x[7], x[8], x[9], x[10], x[11], x[12]
        # third row of R (body -> NED) = NED down seen in body axes; R^T m for the compass.
        r20 = 2 * (qx * qz - qw * qy); r21 = 2 * (qy * qz + qw * qx); r22 = 1 - 2 * (qx * qx + qy * qy)
        depth = x[2]

        def accel_truth():
            nd = nu_dot_fn()
            g = env.gravity_m_s2
            # specific force at the CG = v_dot + w x v - g down_b (body axes)
            return [nd[0] + (q * w - r * v) - g * r20,
                    nd[1] + (r * u - p * w) - g * r21,
                    nd[2] + (p * v - q * u) - g * r22]

        def mag_truth():
            mn, me, md = env.magnetic_field_ned_gauss
            r00 = 1 - 2 * (qy * qy + qz * qz); r01 = 2 * (qx * qy - qw * qz); r02 = 2 * (qx * qz + qw * qy)
            r10 = 2 * (qx * qy + qw * qz); r11 = 1 - 2 * (qx * qx + qz * qz); r12 = 2 * (qy * qz - qw * qx)
            return [r00 * mn + r10 * me + r20 * md, r01 * mn + r11 * me + r21 * md, r02 * mn + r12 * me + r22 * md]

        self.accel.offer(t_s, accel_truth)
        self.gyro.offer(t_s, lambda: [p, q, r])
        self.compass.offer(t_s, mag_truth)
        self.pressure.offer(t_s, lambda: [env.pressure_pa(depth) / 100.0])
        dvl = self.dvl
        if t_s + 1e-9 >= dvl.next_sample_s and not dvl.dropout:
            self._dvl_pings[round(t_s + dvl.latency_s, 6)] = self._ping(x)
        dvl.offer(t_s, lambda: self._dvl_velocity)
        at_surface = depth < self.gps_antenna_depth_m and env.ice_draft_m(x[0], x[1]) <= 0.0   # no fix under ice
        self.gps.offer(t_s, lambda: [0.0, 0.0, 0.0])

        f = SensorFrame(temperature_c=self.temperature_c)
        f.accel_m_s2 = self.accel.take(t_s)
        f.gyro_rad_s = self.gyro.take(t_s)
        f.mag_gauss = self.compass.take(t_s)
        pr = self.pressure.take(t_s)
        f.abs_pressure_hpa = pr[0] if pr is not None else None
        dv = dvl.take(t_s)
        if dv is not None:
            f.dvl_new = True
            ping = None
            for k in [k for k in self._dvl_pings if k <= t_s + 1e-6]:
                ping = self._dvl_pings.pop(k)
            locked, variance, f.dvl_beams_locked, f.altitude_m, f.dvl_too_close = ping or _NO_PING
            f.dvl_bottom_lock = locked
            nan = float("nan")
            f.dvl_velocity_m_s = dv if locked else [nan, nan, nan]
            f.dvl_variance_m2_s2 = variance
        gp = self.gps.take(t_s)
        if gp is not None:
            f.gps_new = True
            f.gps_fix = at_surface
            f.gps_error_ned_m = gp
            f.gps_h_std_m = self.gps_h_std_m * self.gps.noise_scale
            f.gps_v_std_m = self.gps_v_std_m * self.gps.noise_scale
        return f

    def _ping(self, x) -> tuple:
        """One DVL ping at the true state x: the beams over the bottom, their noise drawn now. Sets the
        velocity the channel will take; returns (velocity ok, variance, beams locked, altitude, too close)."""
        qw, qx, qy, qz = x[3], x[4], x[5], x[6]
        r_nb = ((1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)),
                (2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)),
                (2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)))
        beams = self.dvl_beams
        ping = beams.ping(self.env, (x[0], x[1], x[2]), r_nb)
        noise = self.dvl.noise
        scale = self.dvl.noise_scale
        v_body = [x[7], x[8], x[9]]
        solved = beams.solve(ping, v_body, noise.take(beams.n_beams), scale)
        altitude = beams.noisy_altitude(ping, noise.take(beams.n_beams), scale) if beams.range_noise_frac \
            else ping.altitude_m
        self._dvl_velocity = v_body if solved is None else solved[0]
        too_close = ping.n_locked == 0 and self.env.bottom_depth_m(x[0], x[1]) - x[2] < self.dvl_min_altitude_m
        return (solved is not None, math.nan if solved is None else solved[1], ping.n_locked, altitude, too_close)
