"""Coordination and management layer, part two: fault diagnosis (seed 001 section 5, Fig. 5-6).

"The coordination and management layer monitors the status of the system at
all times, performs fault diagnosis procedures" from current and historical
data. ``FaultMonitor.update`` is called once per cycle with a ``FaultInputs``
snapshot; each fault is a condition evaluated on that snapshot, debounced
(it must hold ``FS_PERSIST_S`` before onset, be absent ``FS_CLEAR_S`` before
it clears) and mapped to one configured ``Action`` (ArduSub's FS_* idea, one
action parameter per fault). The shell applies the actions (docs/FAULTS.md).

The thruster check is model based: a nominal 1-DOF model per axis,
(m - X_udot) v' = tau - (linear + quadratic damping) v + coupling + restoring
(seed 001 eq. 1-5, 10; Fossen's notation, numbers from the autopilot's own vehicle description,
params/frames/, parsed by autopilot/vehicle.py: moment actuators count on the moment axes),
predicts the force that explains the measured velocity change; the
unexplained part, normalised by the commanded force, is the residual.

Pure logic: time comes in the inputs, nothing here reads a clock.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import IntEnum

from ..params import ParamDef
from ..vehicle import NominalModel, load_nominal_model

__all__ = ["Action", "FaultEvent", "FaultInputs", "FaultMonitor", "load_nominal_model", "sent_wrench"]


class Action(IntEnum):
    """Failsafe actions, in increasing severity (worst_action is the max)."""

    DISABLED = 0      # the fault is not checked
    WARN = 1          # STATUSTEXT only
    FIXED_PID = 2     # the control layer falls back to its fixed PID laws
    HOLD = 3          # POSHOLD if a position is known, else ALT_HOLD at the current depth
    SURFACE = 4       # SURFACE mode
    CUT_THRUST = 5    # disarm: float up on the positive buoyancy (last resort)
    ICE_RETURN = 6    # under ice: hold below it, return along the track, surface in open water (ice.py)


_ACTIONS = tuple(Action)
ACTION_TEXT = {0: "off", 1: "warn", 2: "fixed PID", 3: "hold", 4: "surface", 5: "cut thrust", 6: "ice return"}

_ACT = dict(min=0, max=6, units="", is_int=True)
PARAMS = [
    ParamDef("FS_GCS_ENABLE", 1, description="GCS heartbeat lost (armed, after a first one): 0 off 1 warn 2 fixed PID "
             "3 hold 4 surface 5 cut thrust 6 ice return", **_ACT),
    ParamDef("FS_GCS_TIMEOUT", 5.0, 0.5, 600.0, "s", "GCS heartbeat older than this (wall clock) = lost"),
    ParamDef("FS_EKF_ACTION", 4, description="navigation no longer good to control: action (as FS_GCS_ENABLE)",
             **_ACT),
    ParamDef("FS_DEPTH_ACTION", 5, description="depth (pressure) sensor unhealthy or stuck: action", **_ACT),
    ParamDef("FS_COMPASS_ACT", 1, description="compass unhealthy or stuck: action", **_ACT),
    ParamDef("FS_DVL_ACTION", 1, description="DVL lost (was healthy, now unhealthy / no bottom lock): action", **_ACT),
    ParamDef("FS_IMU_ACTION", 5, description="gyro or accelerometer unhealthy or stuck: action", **_ACT),
    ParamDef("FS_THR_ACTION", 4, description="thrust does not match the command (model residual): action", **_ACT),
    ParamDef("FS_DMAX_ACTION", 4, description="deeper than FS_DEPTH_MAX: action", **_ACT),
    ParamDef("FS_SIM_ACTION", 1, description="sim link lost (no sensor frames): action", **_ACT),
    ParamDef("FS_PILOT_INPUT", 1, description="pilot input lost in a piloted mode (sticks seen since arming, then "
             "none for FS_PILOT_TIMEOUT): action; the sticks go neutral whatever it is", **_ACT),
    ParamDef("FS_PILOT_TIMEOUT", 3.0, 0.1, 60.0, "s", "no pilot input for this long (wall clock) = lost"),
    ParamDef("FS_SPIKE_ACT", 1, description="IMU spike (a sample preprocessing refused as impossible): action", **_ACT),
    ParamDef("FS_PERSIST_S", 0.5, 0.0, 10.0, "s",
             "an instantaneous fault condition (EKF, depth limit, thrust residual) must hold this long before onset; "
             "sensor timeouts and stuck sensors, GCS and sim link are timed already and are not debounced again"),
    ParamDef("FS_CLEAR_S", 2.0, 0.0, 60.0, "s", "a fault clears after its condition is absent this long"),
    ParamDef("FS_DEPTH_MAX", 100.0, 1.0, 11000.0, "m", "depth limit (Arctic AUV operating depth, seed 001 sec. 2)"),
    ParamDef("FS_THR_THRESH", 0.3, 0.05, 2.0, "", "thruster fault when |unexplained / commanded force| exceeds this"),
    ParamDef("FS_THR_MIN", 0.2, 0.01, 1.0, "",
             "thruster check only while the commanded axis force exceeds this share of the axis capability"),
    ParamDef("FS_THR_TAU_S", 0.15, 0.02, 5.0, "s", "time constant of each of the two residual low-pass stages"),
    ParamDef("FS_THR_CURR", 0.1, 0.0, 3.0, "m/s",
             "largest water current assumed: bounds the model error of using velocity over ground"),
    ParamDef("FS_THR_CURR_V", 0.0, 0.0, 1.0, "m/s",
             "largest vertical water velocity assumed (turbulence, internal waves); 0 for calm water"),
    ParamDef("FS_THR_AXES", 6, 0, 7, "", "thruster check axes bitmask: 1 surge, 2 heave, 4 yaw", is_int=True),
    ParamDef("FS_THR_DLY_S", 0.5, 0.0, 2.0, "s",
             "uncertainty of the described thrust dead time (axes that have one): bounds the model error of "
             "a command delivered that much earlier or later"),
]

# fault name -> (action parameter, clock, STATUSTEXT label)
FAULTS = {
    "depth_sensor": ("FS_DEPTH_ACTION", "sim", "depth sensor"),
    "imu": ("FS_IMU_ACTION", "sim", "IMU"),
    "compass": ("FS_COMPASS_ACT", "sim", "compass"),
    "dvl": ("FS_DVL_ACTION", "sim", "DVL lost"),
    "ekf": ("FS_EKF_ACTION", "sim", "EKF not good"),
    "depth_limit": ("FS_DMAX_ACTION", "sim", "depth limit"),
    "thruster": ("FS_THR_ACTION", "sim", "thruster"),
    "gcs": ("FS_GCS_ENABLE", "wall", "GCS lost"),
    "sim_link": ("FS_SIM_ACTION", "wall", "sim link lost"),
    "pilot": ("FS_PILOT_INPUT", "wall", "pilot input lost"),
    "imu_spike": ("FS_SPIKE_ACT", "sim", "IMU spike"),
}
# Conditions that are time-based where they are decided (navigation's per-sensor timeouts and
# stuck-value windows, NAV_TOUT_*, NAV_FRZ_*; FS_GCS_TIMEOUT; SIM_LINK_TMO_S; FS_PILOT_TIMEOUT) or a discrete event
# (an IMU sample refused as a spike): FS_PERSIST_S on top would only delay the detection.
_TIMED = frozenset(("depth_sensor", "imu", "compass", "dvl", "gcs", "sim_link", "imu_spike", "pilot"))
# Navigation time (the last IMU sample) this far behind the last sensor frame: no IMU sample is
# arriving at all (0.1 s of health snapshot age + NAV_TOUT_IMU's 0.2 s).
_NAV_STALL_S = 0.3

_SURFACE_BAND_M = 1.0   # the hull is 0.7 m tall: above this depth the hydrostatics are not the model's
_MAX_GAP_S = 0.25       # a longer gap between cycles restarts the residual filters
_VEL_SD_MAX_M_S = 0.02  # without the DVL, trust the velocity only this tight (DVL-aided is tighter)
# Navigation velocity error in the residual bound, in standard deviations of the EKF's per-axis
# velocity (vel_sd / sqrt 3, which matches the true error in closed loop). It enters through the
# damping slope, which on heave is steep (seed 001's depth model): without it, hard depth steps
# raised false heave faults (docs/EXPERIMENTS.md, thruster check).
_NAV_SIGMAS = 2.0


def sent_wrench(allocator, commands) -> tuple:
    """The body wrench (X Y Z K M N) that normalised ``commands`` stand for: what ``FaultInputs.wrench`` holds."""
    return allocator.wrench(commands)


class _DelayLine:
    """Each axis's command as the thrusters deliver it now: the one sent ``delays_s[j]`` ago.

    The newest entry sent at or before t - delay, found by one cursor per axis that only moves
    forward (time does): O(1) per cycle instead of a scan of the history.
    """

    def __init__(self, delays_s: tuple):
        self.delays = tuple(delays_s)
        self._longest = max(self.delays, default=0.0)
        self._hist: deque = deque()           # (time_s, command tuple), oldest first
        self._base = 0                        # absolute index of _hist[0]
        self._cursor = [-1] * len(self.delays)   # absolute index of each axis's answer (-1: none yet)
        self._last_t = -math.inf

    def __call__(self, t: float, cmd: tuple) -> tuple:
        hist = self._hist
        if not hist or t > hist[-1][0]:
            hist.append((t, cmd))
        while len(hist) > 1 and hist[1][0] <= t - self._longest - 1e-9:
            hist.popleft()
            self._base += 1
        if t < self._last_t:                  # time went back: look again from the oldest
            self._cursor = [-1] * len(self.delays)
        self._last_t = t
        end = self._base + len(hist)
        out = []
        for j, delay in enumerate(self.delays):
            k = max(self._cursor[j], self._base - 1)
            limit = t - delay + 1e-9
            while k + 1 < end and hist[k + 1 - self._base][0] <= limit:
                k += 1
            if k >= self._base and hist[k - self._base][0] > limit:
                k = self._base - 1            # only after a step back in time
            self._cursor[j] = k
            out.append(hist[k - self._base][1][j] if k >= self._base else math.nan)
        return tuple(out)


# --------------------------------------------------------------------------- inputs and events

@dataclass(frozen=True)
class FaultInputs:
    """What the shell knows this cycle (SI units, body FRD)."""

    time_s: float                                  # autopilot (simulated) time of the cycle
    wall_time_s: float                             # monotonic wall clock (GCS and sim-link faults)
    nav: object | None                             # NavHealth, None before navigation is initialised
    depth_m: float | None = None                   # navigation depth
    gcs_last_heartbeat_wall_s: float | None = None  # wall time of the last GCS HEARTBEAT, None if never
    sim_link_lost: bool = False
    pilot_lost: bool = False                       # armed, in a piloted mode, sticks seen and then none (pilot.py)
    armed: bool = False
    wrench: tuple = (0.0,) * 6                     # previous cycle's wrench as sent (sent_wrench)
    wrench_limited: bool = False                   # allocation scaled that cycle's demand
    velocity_body_m_s: tuple | None = None         # navigation (u, v, w)
    body_rate_rad_s: tuple | None = None           # navigation (p, q, r)
    roll_rad: float = 0.0                          # navigation attitude (projects the current on heave)
    pitch_rad: float = 0.0
    frame_time_s: float | None = None              # stamp of the last sensor frame (the sensors' clock)


@dataclass(frozen=True)
class FaultEvent:
    fault: str
    onset: bool            # True: fault declared; False: cleared
    action: Action         # the configured action (at onset: what the shell must do)
    time_s: float          # autopilot time of the cycle that decided
    latency_s: float       # onset: condition first seen -> onset; clear: absent -> cleared (fault's clock)
    text: str              # STATUSTEXT, <= 50 characters


@dataclass
class _Debounce:
    cond_since: float | None = None
    absent_since: float | None = None
    active: bool = False
    last_t: float | None = None

    def step(self, cond: bool | None, t: float, persist_s: float, clear_s: float) -> str | None:
        last_t, self.last_t = self.last_t, t
        if cond is None:
            # Not decidable this cycle: the state stands and the clocks stop, so persistence
            # and hysteresis count only cycles that were actually judged.
            if last_t is not None:
                if self.cond_since is not None:
                    self.cond_since += t - last_t
                if self.absent_since is not None:
                    self.absent_since += t - last_t
            return None
        if not self.active:
            if not cond:
                self.cond_since = None
                return None
            if self.cond_since is None:
                self.cond_since = t
            if t - self.cond_since >= persist_s:
                self.active, self.absent_since = True, None
                return "onset"
            return None
        if cond:
            self.absent_since = None
            return None
        if self.absent_since is None:
            self.absent_since = t
        if t - self.absent_since >= clear_s:
            self.active, self.cond_since = False, None
            return "clear"
        return None


class _LowPass2:
    """Two first-order stages, exact discretisation (a critically damped second-order low-pass)."""

    __slots__ = ("a", "b")

    def __init__(self) -> None:
        self.a = self.b = 0.0

    def step(self, x: float, alpha: float) -> float:
        self.a += alpha * (x - self.a)
        self.b += alpha * (self.a - self.b)
        return self.b


# --------------------------------------------------------------------------- the monitor

class FaultMonitor:
    def __init__(self, params, model: NominalModel | None = None, surface_vessel: bool = False,
                 fin_axes: frozenset = frozenset()):
        self.params = params
        self.model = model
        # A surface vessel flies no depth: its pressure sensor and the depth limit decide nothing.
        self.surface_vessel = surface_vessel
        # Axes (wrench indices) a fin drives: its moment depends on the flow's angle at the fin, which
        # the nominal model does not have, so the thruster check does not judge them.
        self.fin_axes = fin_axes
        self._deb = {name: _Debounce() for name in FAULTS}
        self.active: dict[str, float] = {}           # fault -> time_s of onset
        self.counts = {name: 0 for name in FAULTS}
        self.latency_s: dict[str, float] = {}
        self._ekf_was_good = False
        self._dvl_was_healthy = False
        self._prev: tuple | None = None               # (time_s, nu (6), rotor-lagged X, Z, N)
        self._delayed = _DelayLine(model.delays_s) if model else None   # (X, Z, N) as the thrusters deliver it
        self._dly_tol: float | None = None            # FS_THR_DLY_S the early and late lines were built for
        self._early = self._late = None
        # the added masses in the Coriolis terms (zero where the frame leaves them out)
        self._ca = (model.added if model.added_mass_coriolis else (0.0,) * 6) if model else None
        self._filters = [_LowPass2() for _ in range(9)]   # per axis: residual, commanded force, error bound
        self.ratio: dict[str, float] = {}             # normalised residual per axis, last judged (telemetry)
        self._axis = {ax.name: _Debounce() for ax in model.axes} if model else {}   # per-axis verdicts
        self.limited_cycles = 0
        self._realigns: tuple | None = None
        self._axis_judged = False
        self._thr_latency = 0.0
        self._imu_refused: int | None = None          # gyro + accel samples refused as spikes / out of range

    # -- conditions (True: fault present, False: absent, None: cannot tell) --
    def _conditions(self, x: FaultInputs) -> dict[str, bool | None]:
        p, h = self.params, x.nav
        c: dict[str, bool | None] = {}
        if h is not None and h.initialised:
            c["depth_sensor"] = not h.pressure.healthy or h.pressure.frozen
            # Sensor frames arrive but neither gyro nor accel in them: navigation's time (its last
            # IMU sample) stops, and with it every sensor timeout. Both times are the sensors' own
            # stamps, so a sim link that stops altogether is the sim_link fault, not this.
            stalled = x.frame_time_s is not None and x.frame_time_s - h.time_s > _NAV_STALL_S
            c["imu"] = not (h.gyro.healthy and h.accel.healthy) or h.gyro.frozen or h.accel.frozen or stalled
            refused = sum(h.preprocess.get(s, {}).get(k, 0) for s in ("gyro", "accel") for k in ("spike", "range"))
            c["imu_spike"] = self._imu_refused is not None and refused > self._imu_refused
            self._imu_refused = refused
            c["compass"] = not h.mag.healthy or h.mag.frozen
            self._dvl_was_healthy |= h.dvl.healthy
            c["dvl"] = self._dvl_was_healthy and not h.dvl.healthy
            self._ekf_was_good |= h.good_to_control
            c["ekf"] = self._ekf_was_good and not h.good_to_control
        else:
            c.update(depth_sensor=False, imu=False, compass=False, dvl=False, ekf=False, imu_spike=False)
        c["depth_limit"] = x.depth_m is not None and x.depth_m > p["FS_DEPTH_MAX"]
        if self.surface_vessel:
            c["depth_sensor"] = c["depth_limit"] = False
        hb = x.gcs_last_heartbeat_wall_s
        c["gcs"] = x.armed and hb is not None and x.wall_time_s - hb > p["FS_GCS_TIMEOUT"]   # ArduSub's rule
        c["sim_link"] = bool(x.sim_link_lost)
        c["pilot"] = x.armed and bool(x.pilot_lost)
        if p["FS_THR_ACTION"]:
            c["thruster"] = self._thruster_condition(x)
        else:
            c["thruster"] = False
            self._axis = {name: _Debounce() for name in self._axis}   # start afresh when re-enabled
        return c

    def _delay_spread(self, t: float, sent: tuple, cmd: tuple) -> tuple:
        """Per axis, how far the command the thrusters deliver could be from ``cmd`` if the plant's dead
        time were FS_THR_DLY_S shorter or longer than the described one: a bound, like the current's,
        on the model error (a drawn plant's dead time is 3.0 +/- 0.5 s where the frame says 3.0)."""
        tol = self.params["FS_THR_DLY_S"]
        if tol != self._dly_tol:                 # (re)built when the parameter changes
            self._dly_tol = tol
            self._early = _DelayLine(tuple(max(d - tol, 0.0) if d > 0.0 else 0.0 for d in self.model.delays_s))
            self._late = _DelayLine(tuple(d + tol if d > 0.0 else 0.0 for d in self.model.delays_s))
        out = []
        for c, a, b in zip(cmd, self._early(t, sent), self._late(t, sent), strict=True):
            # before the first command sent, the thrusters delivered nothing (an unjudged c: no bound needed)
            a, b = (a if math.isfinite(a) else 0.0), (b if math.isfinite(b) else 0.0)
            out.append(max(abs(a - c), abs(b - c)) if math.isfinite(c) else 0.0)
        return tuple(out)

    def _thruster_condition(self, x: FaultInputs) -> bool | None:
        m = self.model
        if m is None or x.velocity_body_m_s is None or x.body_rate_rad_s is None:
            return None
        t, wr, prev, h = x.time_s, x.wrench, self._prev, x.nav
        nu = (*x.velocity_body_m_s[:3], *x.body_rate_rad_s[:3])
        sent = (wr[0], wr[2], wr[5])                      # surge, heave, yaw: the axes of m.axes
        cmd = self._delayed(t, sent)
        spread = self._delay_spread(t, sent, cmd)
        if prev is not None and t == prev[0]:
            return None                                   # no new cycle (idle call in lockstep)
        # The velocities must be trustworthy and continuous: navigation good to control, velocity
        # aided by the DVL (or still tight), and no realignment (a DVL or GPS reset steps the
        # velocity) since the last cycle.
        nav_ok = h is not None and h.good_to_control and (h.dvl.healthy or h.vel_sd_m_s <= _VEL_SD_MAX_M_S)
        realigns = (h.dvl_realigns, h.gps_realigns) if h is not None else None
        jumped, self._realigns = realigns != self._realigns, realigns
        if (prev is None or not nav_ok or jumped or not 0.0 < t - prev[0] <= _MAX_GAP_S
                or not all(map(math.isfinite, (*nu, *cmd)))):
            # A start from non-finite values (no delayed command yet: the first delay_s after start)
            # would carry them into the rotor lag and the filters for good: start from the next cycle.
            self._prev = (t, nu, cmd) if all(map(math.isfinite, (*nu, *cmd))) else None
            for f in self._filters:
                f.a = f.b = 0.0
            for d in self._axis.values():
                d.step(None, t, 0.0, 0.0)                 # unjudged time does not count
            return any(d.active for d in self._axis.values()) if self._axis_judged else None
        if x.wrench_limited:
            self.limited_cycles += 1
        p = self.params
        dt, nu0, lag = t - prev[0], prev[1], prev[2]
        # Rotor lag over the cycle (exact first order); the force is taken as the interval's mean.
        k = 1.0 - math.exp(-dt / m.thruster_tau_s) if m.thruster_tau_s > 0.0 else 1.0
        end = (lag[0] + k * (cmd[0] - lag[0]), lag[1] + k * (cmd[1] - lag[1]), lag[2] + k * (cmd[2] - lag[2]))
        self._prev = (t, nu, end)
        u, v, w, pr, q, r = [0.5 * (a + b) for a, b in zip(nu0, nu, strict=True)]
        mass, ad, (ix, iy, _) = m.mass_kg, m.added, m.inertia_kg_m2
        # Coriolis and centripetal terms, diagonal, origin at the CG (Fossen 2021 eq. 6.43 and 6.46,
        # the right-hand side of seed 001 eq. 1): rigid body, and added mass where the frame trusts
        # its added masses for them (hydrodynamics.added_mass_coriolis, as the manoeuvring predictor).
        ca = self._ca
        coupling = ((mass + ca[1]) * r * v - (mass + ca[2]) * q * w,
                    (mass + ca[0]) * q * u - (mass + ca[1]) * pr * v,
                    -(ca[1] - ca[0]) * u * v - (iy - ix + ca[4] - ca[3]) * pr * q)
        # Navigation gives velocity over the ground; damping and the added-mass terms act on
        # the velocity through the water (nu_r = nu - current). A horizontal current up to
        # FS_THR_CURR changes nu_r by at most c on the body x and y axes and c |sin tilt| on z, a
        # vertical one up to FS_THR_CURR_V by c_v |sin pitch| on x and c_v |cos pitch cos roll|
        # on z: bound the resulting model error (an adaptive threshold, as in model-based fault
        # detection).
        c, c_v = p["FS_THR_CURR"], p["FS_THR_CURR_V"]
        sd_v = _NAV_SIGMAS * h.vel_sd_m_s / math.sqrt(3.0) if math.isfinite(h.vel_sd_m_s) else 0.0
        sp, cp = math.sin(x.pitch_rad), math.cos(x.pitch_rad)
        dx = c + c_v * abs(sp)
        dz = c * math.sqrt(sp * sp + (cp * math.sin(x.roll_rad)) ** 2) + c_v * abs(cp * math.cos(x.roll_rad))
        dv = (dx, dz, 0.0)
        bound_c = (ad[1] * abs(r) * c + ad[2] * abs(q) * dz,
                   ad[0] * abs(q) * dx + ad[1] * abs(pr) * c,
                   (ad[1] - ad[0]) * (c * math.sqrt(u * u + v * v) + 0.5 * c * c      # |u_r v_r - u v|
                                      + (dx - c) * (abs(v) + c)))
        alpha = 1.0 - math.exp(-dt / p["FS_THR_TAU_S"])
        mask, thresh, fmin = int(p["FS_THR_AXES"]), p["FS_THR_THRESH"], p["FS_THR_MIN"]
        persist, clear = p["FS_PERSIST_S"], p["FS_CLEAR_S"]
        fl = self._filters
        for j, ax in enumerate(m.axes):
            i = ax.index
            vm = 0.5 * (nu0[i] + nu[i])
            force = 0.5 * (lag[j] + end[j])
            modelled = ax.linear * vm + ax.quadratic * abs(vm) * vm + ax.restoring + coupling[j]
            # unexplained force = inertia x measured acceleration - (commanded + modelled forces)
            res = fl[3 * j].step(ax.inertia * (nu[i] - nu0[i]) / dt - force - modelled, alpha)
            ref = fl[3 * j + 1].step(force, alpha)
            d = dv[j]
            # the same (positive) filter on the bound keeps it a bound on the filtered error; the
            # navigation's velocity error acts through the damping slope (linear axes; the gyro's
            # rate error is negligible against N_r)
            slope = -ax.linear - 2.0 * ax.quadratic * abs(vm)
            nav_err = slope * sd_v if i < 3 else 0.0
            unc = fl[3 * j + 2].step(-ax.linear * d - ax.quadratic * (2.0 * abs(vm) * d + d * d) + bound_c[j]
                                     + nav_err + spread[j], alpha)
            verdict = None
            deb = self._axis[ax.name]
            if not mask & (1 << j) or i in self.fin_axes:
                deb.active, deb.cond_since = False, None
                continue
            if ref and abs(ref) >= fmin * ax.capability and (   # a ship has no heave: ref 0, capability 0
                    ax.name != "heave" or (x.depth_m is not None and x.depth_m >= _SURFACE_BAND_M)):
                # else too little commanded, or at the surface: no verdict. A verdict either way
                # must hold for every current up to the bound; in between, the last one stands.
                self.ratio[ax.name] = res / ref
                limit = thresh * abs(ref)
                if abs(res) - unc > limit:
                    verdict = True
                elif abs(res) + unc < limit:
                    verdict = False
            started = deb.cond_since
            if deb.step(verdict, t, persist, clear) == "onset":   # each axis debounced on judged cycles
                self._thr_latency = t - started if started is not None else 0.0
            self._axis_judged |= verdict is not None
        return any(d.active for d in self._axis.values()) if self._axis_judged else None

    # -- the cycle ------------------------------------------------------------
    def update(self, x: FaultInputs) -> list[FaultEvent]:
        """Evaluate every fault on this cycle's inputs; return onset and clear events."""
        p = self.params
        persist, clear = p["FS_PERSIST_S"], p["FS_CLEAR_S"]
        events = []
        for name, cond in self._conditions(x).items():
            pname, clock, label = FAULTS[name]
            action = _ACTIONS[int(p[pname])]
            deb = self._deb[name]
            t = x.wall_time_s if clock == "wall" else x.time_s
            if name == "thruster":
                persist_s, clear_s = 0.0, 0.0              # per axis already
            else:
                persist_s, clear_s = (0.0 if name in _TIMED else persist), clear
            if action == Action.DISABLED:
                cond, clear_s = False, 0.0                 # a disabled fault clears at once
            started = deb.cond_since
            absent = deb.absent_since
            change = deb.step(cond, t, persist_s, clear_s)
            if change == "onset":
                self.active[name] = x.time_s
                self.counts[name] += 1
                self.latency_s[name] = self._thr_latency if name == "thruster" else (
                    t - started if started is not None else 0.0)
                events.append(FaultEvent(name, True, action, x.time_s, self.latency_s[name],
                                         self._text(name, label, action, x)))
            elif change == "clear":
                self.active.pop(name, None)
                events.append(FaultEvent(name, False, action, x.time_s, t - absent if absent is not None else 0.0,
                                         f"Cleared: {label}"[:50]))
        return events

    def _text(self, name: str, label: str, action: Action, x: FaultInputs) -> str:
        detail = ""
        bad = [a for a, d in self._axis.items() if d.active and a in self.ratio]
        if name == "thruster" and bad:
            axis = max(bad, key=lambda a: abs(self.ratio[a]))
            detail = f" {axis} {100 * self.ratio[axis]:+.0f}%"
        elif name == "depth_limit" and x.depth_m is not None:
            detail = f" {x.depth_m:.1f}m"
        return f"Failsafe: {label}{detail} ({ACTION_TEXT[int(action)]})"[:50]

    def action_of(self, name: str) -> Action:
        """The configured action of an active fault (read live: a changed FS_* param applies)."""
        return Action(int(self.params[FAULTS[name][0]]))

    def worst_action(self) -> Action:
        """The most severe action among the active faults (DISABLED when none)."""
        return max((self.action_of(n) for n in self.active), default=Action.DISABLED)

    def report(self) -> dict:
        return {"counts": dict(self.counts), "latency_s": dict(self.latency_s),
                "active": {n: {"since_s": t, "action": int(self.action_of(n))} for n, t in self.active.items()},
                "thr_ratio": dict(self.ratio), "thr_limited_cycles": self.limited_cycles}
