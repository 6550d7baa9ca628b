"""Control layer (seed 001 Fig. 5, bottom): one law per loop, then allocation.

Set-points and the navigation state go in; normalised thruster commands come
out. Heading and depth each run seed 001's supervisory switch (Fig. 8): the
fixed PID, the self-tuning PID and the predictive PID behind one Controller
interface, in the paper's control units, chosen from the adaptive layer's
validity judgement and capped by HDG_LAW / DEP_LAW. Surge speed and station
keeping run fixed PIDs in SI units; on a moving station-keeping target (GUIDED
trajectories) the PID damps the velocity error and the nominal model's force for
the target's velocity and acceleration is fed forward. The allocator turns the wrench into
thruster commands and reports saturation back as the ``limited`` flag of the
next update (anti-windup). A frame without heave force but with a pitch moment (seed 002's
torpedo) holds depth by pitch instead (``DepthByPitch``).
"""

from __future__ import annotations

import math

from ..adaptive.models import DEPTH_SCALE, HEADING_SCALE, NOMINAL_DEPTH, NOMINAL_HEADING
from ..params import ParamDef
from ..vehicle import steady_speed_m_s
from .allocation import Allocator
from .base import LoopState
from .dafnoc import Dafnoc, DafnocGains
from .hedge_algebra import HaGains, HedgeAlgebraController
from .pid import FixedPid, PidGains
from .predictive import PredictivePid
from .selftuning import SelfTuningPid
from .supervisor import FIXED, LAW_INDEX, PREDICTIVE, SELFTUNING, SupervisorySwitch

PARAMS = [
    ParamDef("DEP_KP", 150.0, 0.0, 5000.0, "N/m", "depth loop proportional gain"),
    ParamDef("DEP_KI", 10.0, 0.0, 1000.0, "N/(m s)", "depth loop integral gain"),
    ParamDef("DEP_KD", 400.0, 0.0, 10000.0, "N/(m/s)", "depth loop damping on the measured depth rate"),
    ParamDef("DEP_IMAX", 60.0, 0.0, 500.0, "N", "depth loop integrator limit"),
    ParamDef("HDG_KP", 40.0, 0.0, 2000.0, "N m/rad", "heading loop proportional gain"),
    ParamDef("HDG_KI", 2.0, 0.0, 500.0, "N m/(rad s)", "heading loop integral gain"),
    ParamDef("HDG_KD", 90.0, 0.0, 5000.0, "N m/(rad/s)", "heading loop damping on the measured yaw rate"),
    ParamDef("HDG_IMAX", 10.0, 0.0, 200.0, "N m", "heading loop integrator limit"),
    ParamDef("HDG_IBAND_DEG", 5.0, 0.0, 180.0, "deg", "heading integral separation band (seed 001 eq. 49)"),
    ParamDef("DEP_IBAND_M", 1.0, 0.0, 100.0, "m", "depth integral separation band (seed 001 eq. 49)"),
    ParamDef("SPD_KP", 30.0, 0.0, 5000.0, "N/(m/s)", "surge speed loop proportional gain"),
    ParamDef("SPD_KI", 3.0, 0.0, 2000.0, "N/m", "surge speed loop integral gain"),
    ParamDef("SPD_IMAX", 60.0, 0.0, 1000.0, "N", "surge speed loop integrator limit"),
    ParamDef("SPD_FF_LIN", 60.7, 0.0, 1e4, "N/(m/s)",
             "surge feed-forward, linear drag (-X_u of params/frames/arctic.yaml)"),
    ParamDef("SPD_FF_QUAD", 215.0, 0.0, 1e5, "N/(m/s)^2", "surge feed-forward, quadratic drag (-X_uu)"),
    ParamDef("POS_KP", 20.0, 0.0, 1000.0, "N/m", "station-keeping proportional gain (surge and sway)"),
    ParamDef("POS_KI", 0.5, 0.0, 100.0, "N/(m s)", "station-keeping integral gain (holds against a current)"),
    ParamDef("POS_KD", 150.0, 0.0, 5000.0, "N/(m/s)", "station-keeping damping on the measured velocity"),
    ParamDef("POS_IMAX", 60.0, 0.0, 500.0, "N", "station-keeping integrator limit"),
    # On the predicted state the plant is (I_z - N_rdot) r' = N + N_r r without the dead time: 200 / 300
    # place its poles near wn 1.2 rad/s, zeta 1.0 (137 kg m^2, 41 N m s); 500 / 600 still flies the survey.
    ParamDef("WPNAV_HKP", 200.0, 0.0, 2000.0, "N m/rad",
             "path-following heading gain on the predicted state (no dead time left: stiffer than HDG_KP)"),
    ParamDef("WPNAV_HKD", 300.0, 0.0, 5000.0, "N m/(rad/s)",
             "path-following heading damping on the predicted yaw rate"),
    # Depth by pitch (a vehicle with a pitch moment and no heave force, seed 002's torpedo): the depth
    # error asks for a vertical speed, the speed through the water makes it a pitch, the pitch loop a
    # moment. The pitch gains place seed 002's torpedo (I_yy - M_qdot 181 kg m^2, M_q -140 N m s) near
    # wn 1.05 rad/s, zeta 0.76.
    ParamDef("DPP_W_KP", 0.3, 0.0, 10.0, "1/s", "depth by pitch: vertical speed asked per metre of depth error"),
    ParamDef("DPP_W_KI", 0.02, 0.0, 5.0, "1/s^2", "depth by pitch: integral gain (trims buoyancy and hull lift)"),
    ParamDef("DPP_W_IMAX", 0.2, 0.0, 5.0, "m/s", "depth by pitch: integrator limit"),
    ParamDef("DPP_W_MAX", 0.5, 0.01, 5.0, "m/s", "depth by pitch: the fastest dive or climb asked"),
    ParamDef("DPP_PITCH_MAX", 20.0, 1.0, 60.0, "deg", "depth by pitch: the largest pitch asked"),
    ParamDef("DPP_MIN_SPEED", 0.3, 0.05, 10.0, "m/s",
             "depth by pitch: below this speed the pitch for a vertical speed is taken at this speed"),
    ParamDef("DPP_SPEED", 1.0, 0.0, 10.0, "m/s",
             "depth by pitch: the speed held while depth is controlled and the mode sets none (headway)"),
    ParamDef("PIT_KP", 200.0, 0.0, 1e5, "N m/rad", "pitch loop (depth by pitch) proportional gain"),
    ParamDef("PIT_KD", 150.0, 0.0, 1e5, "N m/(rad/s)", "pitch loop damping on the measured pitch rate"),
    ParamDef("ORI_LAW", 0, 0, 2, "", "orientation law of a vehicle that dives by pitch (heading and pitch): "
             "0 PID, 1 seed 000's DAFNOC, 2 seed 000's hedge-algebra controller", is_int=True),
    ParamDef("HDG_LAW", 2, 0, 2, "", "heading law: 0 fixed PID only, 1 up to self-tuning, 2 up to predictive PID",
             is_int=True),
    ParamDef("DEP_LAW", 1, 0, 1, "", "depth law: 0 fixed PID only, 1 up to self-tuning (no delay: no predictor)",
             is_int=True),
]

_CAP = {0: FIXED, 1: SELFTUNING, 2: PREDICTIVE}


class InControlUnits:
    """A law in SI output units (N, N m) seen in the paper's control units."""

    def __init__(self, law, unit):
        self.law, self.unit, self.name = law, unit, law.name

    def reset(self, output: float = 0.0) -> None:
        self.law.reset(output * self.unit())

    def update(self, reference, state, dt_s, limited=False) -> float:
        return self.law.update(reference, state, dt_s, limited) / self.unit()

    def report(self) -> dict[str, float]:
        return self.law.report()


class HeadingFixedLaw:
    """The heading switch's fixed law: the fixed PID on the measured heading, or, while guidance gives
    the state one thrust delay ahead (AUTO's path following, guidance/predictor.py, on the vehicle's
    nominal model), the path PID on that predicted state: a fixed-gain PID either way, and in AUTO
    already delay-compensated. In path following the switch is held on it (``LoopLaws.cap``)."""

    name = "fixed"

    def __init__(self, heading_pid: FixedPid, path_pid: FixedPid, unit):
        self.heading_pid, self.path_pid, self.unit = heading_pid, path_pid, unit
        self.ahead: tuple[float, float] | None = None   # (yaw_rad, yaw_rate_rad_s) one delay ahead, this cycle
        self.on_path = False
        self._last = 0.0                                 # control units

    def reset(self, output: float = 0.0) -> None:
        self._last = output
        (self.path_pid if self.on_path else self.heading_pid).reset(output * self.unit())

    def update(self, reference, state, dt_s, limited=False) -> float:
        on_path = self.ahead is not None
        if on_path != self.on_path:                      # bumpless either way
            self.on_path = on_path
            self.reset(self._last)
        if on_path:
            state = LoopState(self.ahead[0], self.ahead[1], state.time_s)
        pid = self.path_pid if on_path else self.heading_pid
        self._last = pid.update(reference, state, dt_s, limited) / self.unit()
        return self._last

    def report(self) -> dict[str, float]:
        return {**(self.path_pid if self.on_path else self.heading_pid).report(), "path": float(self.on_path)}


class LoopLaws:
    """One loop's supervisory switch with its cap (HDG_LAW / DEP_LAW) and the fixed-PID fallback flag."""

    def __init__(self, name: str, switch: SupervisorySwitch, cap_param: str, params):
        self.name, self.switch, self.cap_param, self.params = name, switch, cap_param, params
        self.fallback = False                  # a failsafe asked for the fixed PID
        self.path_following = False            # AUTO: the fixed law flies guidance's predicted state
        self.events: list = []
        switch.on_switch = self.events.append

    def cap(self) -> int:
        """The best law allowed: HDG_LAW / DEP_LAW; the fixed law under a failsafe and in path following."""
        return 0 if self.fallback or self.path_following else int(self.params[self.cap_param])

    def enforce_cap(self, time_s: float) -> None:
        if LAW_INDEX[self.switch.active] > self.cap():
            self.switch.force(_CAP[self.cap()], time_s, "path following" if self.path_following else "capped")

    def apply(self, estimate, time_s: float) -> None:
        """Route an identified model to the laws and let the switch choose under the cap."""
        self.enforce_cap(time_s)
        if estimate is None:
            return
        if estimate.valid:
            for law in (self.switch.laws.get(SELFTUNING), self.switch.laws.get(PREDICTIVE)):
                if law is not None:
                    law.set_model(estimate.K, estimate.tau_s, estimate.delay_s)
        pp = self.switch.laws.get(PREDICTIVE)
        cap = self.cap()
        ident_ok = estimate.valid and cap >= 1
        predictor_ok = ident_ok and cap >= 2 and bool(pp is not None and pp.predictor_valid)
        self.switch.select(ident_ok, predictor_ok, time_s)


def depth_by_pitch(capability) -> bool:
    """A frame with no heave force but a pitch moment holds depth by pitching with headway."""
    return capability[2] <= 0.0 and capability[4] > 0.0


class DepthByPitch:
    """Depth on a vehicle that has no heave force: vertical speed from the depth error, the pitch that
    makes it at the present speed (z' = -u sin(theta) at small angle of attack, Fossen 2021 eq. 2.19),
    and a pitch moment from the pitch error. The integral trims what the kinematics leave out."""

    def __init__(self, params):
        self.params = params
        self.vertical = FixedPid("dpp_vertical_pid", self._vertical_gains())
        self.pitch = FixedPid("pitch_pid", self._pitch_gains())
        self.pitch_d_rad = 0.0

    def _vertical_gains(self) -> PidGains:
        p = self.params
        return PidGains(kp=p["DPP_W_KP"], ki=p["DPP_W_KI"], i_max=p["DPP_W_IMAX"], out_max=p["DPP_W_MAX"],
                        i_band=p["DEP_IBAND_M"])

    def _pitch_gains(self) -> PidGains:
        return PidGains(kp=self.params["PIT_KP"], kd=self.params["PIT_KD"])

    def retune(self) -> None:
        self.vertical.gains, self.pitch.gains = self._vertical_gains(), self._pitch_gains()

    def reset(self) -> None:
        self.vertical.reset()
        self.pitch.reset()
        self.pitch_d_rad = 0.0

    def update(self, depth_m: float, depth_rate_m_s: float, nav, dt_s: float, limited: bool,
               orientation: OrientationLaws | None = None, moment_nm: float = 0.0,
               speed_m_s: float | None = None) -> float:
        """Pitch moment (N m) that takes the vehicle to ``depth_m`` (moving at ``depth_rate_m_s``); the
        pitch channel is seed 000's ``orientation`` law (its command times ``moment_nm``) when one is on.
        ``speed_m_s``: the surge through the water the pitch acts with (None: the surge over the ground)."""
        p = self.params
        w_d = depth_rate_m_s + self.vertical.update(depth_m, LoopState(nav.depth_m, 0.0, nav.time_s), dt_s, limited)
        u = max(nav.velocity_body_m_s[0] if speed_m_s is None else speed_m_s, p["DPP_MIN_SPEED"])
        limit = math.radians(p["DPP_PITCH_MAX"])
        self.pitch_d_rad = min(max(-math.atan2(w_d, u), -limit), limit)     # nose down to go deeper
        if orientation is not None and orientation.active:
            return moment_nm * orientation.command("pitch", self.pitch_d_rad, nav.pitch_rad, nav.body_rate_rad_s[1],
                                                   dt_s, limited)
        return self.pitch.update(self.pitch_d_rad, LoopState(nav.pitch_rad, nav.body_rate_rad_s[1], nav.time_s),
                                 dt_s, limited)


def _orientation_needs_pitch(law: float) -> str | None:
    return "ORI_LAW: seed 000's laws fly a vehicle that dives by pitch" if law != 0 else None


class OrientationLaws:
    """Seed 000's orientation channels for a vehicle that dives by pitch: heading and pitch each by
    DAFNOC or the hedge-algebra controller (``ORI_LAW``), a command in [-1, 1] of the axis's moment."""

    def __init__(self, params):
        self.params = params
        self.retune()

    def retune(self) -> None:
        d, h = DafnocGains.from_params(self.params), HaGains.from_params(self.params)
        self.dafnoc = {"heading": Dafnoc(d), "pitch": Dafnoc(d)}
        self.hedge = {"heading": HedgeAlgebraController(h), "pitch": HedgeAlgebraController(h)}

    def reset(self) -> None:
        for law in (*self.dafnoc.values(), *self.hedge.values()):
            law.reset()

    @property
    def active(self) -> bool:
        return int(self.params["ORI_LAW"]) != 0

    def command(self, channel: str, reference: float, measured: float, rate: float, dt_s: float,
                limited: bool = False) -> float:
        if int(self.params["ORI_LAW"]) == 1:
            return self.dafnoc[channel].update(reference, measured, dt_s, limited)
        return self.hedge[channel].update(reference, measured, rate, dt_s)


class ControlLayer:
    def __init__(self, params, allocator: Allocator, model=None):
        """``model``: the vehicle's nominal model (coordination/faults.NominalModel), for the force
        feed-forward of a moving station-keeping target; None: velocity damping only."""
        self.params = params
        self.allocator = allocator
        self.model = model
        self.by_pitch = DepthByPitch(params) if depth_by_pitch(allocator.capability) else None
        self.orientation = OrientationLaws(params) if self.by_pitch is not None else None
        if self.by_pitch is None:
            params.add_check("ORI_LAW", _orientation_needs_pitch)
        self.depth_pid = FixedPid("depth_pid", self._depth_gains())
        self.heading_pid = FixedPid("heading_pid", self._heading_gains(), angle=True)
        # Path following closes the heading loop on the state one thrust delay ahead (guidance/predictor.py):
        # a Smith predictor, so a delay-free design; it is the heading switch's fixed law in AUTO.
        self.path_heading_pid = FixedPid("path_heading_pid", self._path_heading_gains(), angle=True)
        self.heading_fixed = HeadingFixedLaw(self.heading_pid, self.path_heading_pid, lambda: params["CU_MOMENT_NM"])
        sv_dwell = params["SV_DWELL_S"]
        self.heading = LoopLaws("heading", SupervisorySwitch(
            self.heading_fixed,
            SelfTuningPid.from_params(params, NOMINAL_HEADING, scale=HEADING_SCALE, angular=True),
            PredictivePid.from_params(params, NOMINAL_HEADING, loop="heading", scale=HEADING_SCALE, angular=True),
            dwell_s=sv_dwell), "HDG_LAW", params)
        self.depth = LoopLaws("depth", SupervisorySwitch(
            InControlUnits(self.depth_pid, lambda: params["CU_FORCE_N"]),
            # No predictor on depth: seed 001 identified no delay there (Table 4, d = 0).
            SelfTuningPid.from_params(params, NOMINAL_DEPTH, scale=DEPTH_SCALE, name="selftuning", loop="depth"),
            dwell_s=sv_dwell), "DEP_LAW", params)
        self.u_heading = 0.0                 # control units, for the adaptive layer and telemetry
        self.u_depth = 0.0
        self.speed = FixedPid("speed_pid", self._speed_gains())
        self.north = FixedPid("north_pid", self._position_gains())
        self.east = FixedPid("east_pid", self._position_gains())
        self.limited = False
        self.wrench = (0.0,) * 6
        self.commands = [0.0] * allocator.count
        params.on_change(self._on_param)

    def _depth_gains(self) -> PidGains:
        p = self.params
        return PidGains(kp=p["DEP_KP"], ki=p["DEP_KI"], kd=p["DEP_KD"], i_max=p["DEP_IMAX"], i_band=p["DEP_IBAND_M"])

    def _heading_gains(self) -> PidGains:
        p = self.params
        return PidGains(kp=p["HDG_KP"], ki=p["HDG_KI"], kd=p["HDG_KD"], i_max=p["HDG_IMAX"],
                        i_band=math.radians(p["HDG_IBAND_DEG"]))

    def _path_heading_gains(self) -> PidGains:
        p = self.params
        return PidGains(kp=p["WPNAV_HKP"], ki=p["HDG_KI"], kd=p["WPNAV_HKD"], i_max=p["HDG_IMAX"],
                        i_band=math.radians(p["HDG_IBAND_DEG"]))

    def _speed_gains(self) -> PidGains:
        p = self.params
        return PidGains(kp=p["SPD_KP"], ki=p["SPD_KI"], i_max=p["SPD_IMAX"])

    def _position_gains(self) -> PidGains:
        p = self.params
        return PidGains(kp=p["POS_KP"], ki=p["POS_KI"], kd=p["POS_KD"], i_max=p["POS_IMAX"])

    def _on_param(self, name: str, value: float) -> None:
        if name.startswith("DEP_"):
            self.depth_pid.gains = self._depth_gains()
            if self.by_pitch is not None:
                self.by_pitch.retune()                 # DEP_IBAND_M is its integral band too
        elif name.startswith(("HDG_", "WPNAV_H")):
            self.heading_pid.gains = self._heading_gains()
            self.path_heading_pid.gains = self._path_heading_gains()
        elif name.startswith("SPD_"):
            self.speed.gains = self._speed_gains()
        elif name.startswith("POS_"):
            self.north.gains = self.east.gains = self._position_gains()
        elif name.startswith(("DPP_", "PIT_")) and self.by_pitch is not None:
            self.by_pitch.retune()
        elif name.startswith(("DAF_", "HA_")) and self.orientation is not None:
            self.orientation.retune()
        elif name in ("ST_WN", "ST_ZETA", "ST_D_WN", "ST_D_ZETA", "PP_WN", "PP_ZETA"):
            # the adaptive laws' designs, retuned on the model they hold (bumpless)
            p = self.params
            self.heading.switch.laws[SELFTUNING].set_design(p["ST_WN"], p["ST_ZETA"])
            self.depth.switch.laws[SELFTUNING].set_design(p["ST_D_WN"], p["ST_D_ZETA"])
            self.heading.switch.laws[PREDICTIVE].set_design(p["PP_WN"], p["PP_ZETA"])

    def reset(self) -> None:
        for law in (self.depth.switch, self.heading.switch, self.speed, self.north, self.east):
            law.reset()
        if self.by_pitch is not None:
            self.by_pitch.reset()
            self.orientation.reset()
        self.u_heading = self.u_depth = 0.0
        self.limited = False

    def apply_failsafe(self, decision) -> None:
        """Coordination's FailsafeDecision (coordination/failsafe.py): fly the fixed PID laws or not."""
        self.heading.fallback = self.depth.fallback = decision.fixed_pid

    def update(self, setpoints, nav, dt_s: float) -> list[float]:
        """Thruster commands in [-1, 1] for this cycle."""
        p = self.params
        water_speed_m_s = self._water_speed_m_s(nav)      # of last cycle's commands: once a cycle
        heave = setpoints.heave_n
        self.u_depth = heave / p["CU_FORCE_N"]
        pitch_moment = 0.0
        if setpoints.depth_m is not None and self.by_pitch is not None:
            pitch_moment = self.by_pitch.update(setpoints.depth_m, setpoints.depth_rate_m_s, nav, dt_s, self.limited,
                                                self.orientation, self.allocator.capability[4],
                                                water_speed_m_s)
        elif setpoints.depth_m is not None:
            # Damping on the depth rate's error: a depth set-point moving at depth_rate_m_s is not damped away.
            self.u_depth = self.depth.switch.update(
                setpoints.depth_m, LoopState(nav.depth_m, nav.depth_rate_m_s - setpoints.depth_rate_m_s, nav.time_s),
                dt_s, self.limited)
            heave = self.u_depth * p["CU_FORCE_N"]
        yaw_moment = 0.0
        self.u_heading = 0.0
        if setpoints.heading_rad is not None:
            yaw_moment = self._heading(setpoints, nav, dt_s)
            self.u_heading = yaw_moment / p["CU_MOMENT_NM"]
        surge, sway = setpoints.surge_n, setpoints.sway_n
        surge_speed = setpoints.surge_speed_m_s
        if (surge_speed is None and self.by_pitch is not None and setpoints.depth_m is not None
                and setpoints.hold_ne_m is None and setpoints.pilot_share[0] == 0.0):
            surge_speed = p["DPP_SPEED"]               # no depth by pitch without headway
        if setpoints.hold_ne_m is not None:
            surge, sway = self._station_keep(setpoints.hold_ne_m, nav, dt_s, setpoints.hold_velocity_ne_m_s)
            surge_ff, sway_ff = self._trajectory_feed_forward(
                setpoints.hold_ff_velocity_ne_m_s, setpoints.hold_ff_accel_ne_m_s2, nav.yaw_rad)
            surge, sway = surge + surge_ff, sway + sway_ff
        elif surge_speed is not None:
            # A finned vehicle holds its speed through the water (its fins' lift needs it; in a current
            # the speed over the ground is not it): on the nominal model's speed for its thrust.
            u, u_d = water_speed_m_s, surge_speed
            # Feed-forward of the drag at the set speed: with the 3 s thrust delay of the
            # horizontal thrusters a PI alone would have to be slow or would oscillate.
            surge += p["SPD_FF_LIN"] * u_d + p["SPD_FF_QUAD"] * u_d * abs(u_d)
            surge += self.speed.update(u_d, LoopState(u, 0.0, nav.time_s), dt_s, self.limited)
        share = setpoints.pilot_share
        if share != (0.0, 0.0, 0.0, 0.0):
            # The pilot's sticks on the axes no loop holds (the modes zero the others).
            cap = self.allocator.capability
            surge += share[0] * cap[0]
            sway += share[1] * cap[1]
            if setpoints.depth_m is None:
                heave -= share[2] * cap[2]                 # stick up, body z down: a negative Z force
            if setpoints.heading_rad is None:
                yaw_moment += share[3] * cap[5]
        # Heave and yaw are demanded in the earth-level sense; at small roll and
        # pitch (passively stable frame) body axes are close enough.
        wrench = (surge, sway, heave, 0.0, pitch_moment, yaw_moment)
        if not all(map(math.isfinite, wrench)):
            wrench = (0.0,) * 6
        self.wrench = wrench
        self.commands, self.limited = self.allocator.allocate(wrench, water_speed_m_s)
        return self.commands

    def _water_speed_m_s(self, nav) -> float:
        """The speed through the water a fin's lift needs: the steady speed of the surge force sent last
        cycle on the nominal model's drag (the autopilot measures only the speed over the ground, which
        a current makes wrong by the current's speed); without a model, the speed over the ground."""
        m = self.model
        if m is None or not self.allocator.has_fins:
            return nav.velocity_body_m_s[0]
        surge = self.allocator.wrench(self.commands)[0]
        axis = m.axes[0]
        return steady_speed_m_s(max(surge, 0.0), -axis.linear, -axis.quadratic)

    def _heading(self, setpoints, nav, dt_s: float) -> float:
        """Yaw moment (N m) from seed 001's switch; in AUTO its fixed law, on the predicted state; on a
        vehicle that dives by pitch, seed 000's law when ORI_LAW selects one."""
        if self.orientation is not None and self.orientation.active:
            u = self.orientation.command("heading", setpoints.heading_rad, nav.yaw_rad,
                                         nav.body_rate_rad_s[2] - setpoints.yaw_rate_ff_rad_s, dt_s, self.limited)
            return u * self.allocator.capability[5]
        ff = setpoints.yaw_rate_ff_rad_s
        # Velocity feedback on (rate - feed-forward rate): a commanded turn is not damped away.
        measured = LoopState(nav.yaw_rad, nav.body_rate_rad_s[2] - ff, nav.time_s)
        ahead = setpoints.heading_ahead if not self.heading.fallback else None
        self.heading_fixed.ahead = None if ahead is None else (ahead[0], ahead[1] - ff)
        # In path following the fixed law is the compensated one (docs/ADAPTIVE.md: the predictive
        # PID, when the switch chose it there, flew the survey worse), so the switch is held on it;
        # the other laws keep tracking and judging themselves.
        self.heading.path_following = ahead is not None
        self.heading.enforce_cap(nav.time_s)
        u = self.heading.switch.update(setpoints.heading_rad, measured, dt_s, self.limited)
        return u * self.params["CU_MOMENT_NM"]

    def _station_keep(self, target_ne_m, nav, dt_s: float, velocity_ne_m_s=(0.0, 0.0)) -> tuple[float, float]:
        """North/east PID on position with damping on the velocity error (the target may move at
        ``velocity_ne_m_s``), rotated into body surge/sway."""
        n, e, _ = nav.position_ned_m
        vn, ve, _ = nav.velocity_ned_m_s
        f_n = self.north.update(target_ne_m[0], LoopState(n, vn - velocity_ne_m_s[0], nav.time_s), dt_s, self.limited)
        f_e = self.east.update(target_ne_m[1], LoopState(e, ve - velocity_ne_m_s[1], nav.time_s), dt_s, self.limited)
        c, s = math.cos(nav.yaw_rad), math.sin(nav.yaw_rad)
        return c * f_n + s * f_e, -s * f_n + c * f_e

    def _trajectory_feed_forward(self, velocity_ne_m_s, accel_ne_m_s2, yaw_rad: float) -> tuple[float, float]:
        """Surge and sway force (N) that move the vehicle at ``velocity_ne_m_s`` accelerating at
        ``accel_ne_m_s2`` on the nominal model: (m - X_udot) u' - X_u u - X_uu |u| u, the same in
        sway (Fossen 2021 eq. 6.2 one axis at a time, Coriolis left out as in seed 001 eq. 6)."""
        m = self.model
        if m is None or m.sway is None or (velocity_ne_m_s == (0.0, 0.0) and accel_ne_m_s2 == (0.0, 0.0)):
            return 0.0, 0.0
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        (vn, ve), (an, ae) = velocity_ne_m_s, accel_ne_m_s2
        out = []
        for axis, v, a in ((m.axes[0], c * vn + s * ve, c * an + s * ae), (m.sway, -s * vn + c * ve, -s * an + c * ae)):
            out.append(axis.inertia * a - axis.linear * v - axis.quadratic * abs(v) * v)
        return out[0], out[1]

    def report(self) -> dict[str, float]:
        out = {f"dep_{k}": v for k, v in self.depth.switch.report().items()}
        out.update({f"hdg_{k}": v for k, v in self.heading.switch.report().items()})
        out["limited"] = float(self.limited)
        return out

