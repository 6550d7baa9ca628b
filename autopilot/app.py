"""The autopilot program: the layers of seed 001 Fig. 5 on a fixed-rate task table.

One cycle, data flowing one way (seed 001 Fig. 6):

    sim link inbox -> navigation (preprocessing + EKF)
                   -> coordination (modes, arming, guidance events)
                   -> control layer (laws + allocation) -> sim link reply
    ground-station services and telemetry

In lockstep each sensor frame from sitl is one tick, stamped with the
frame's simulated time; in real time the tick comes from the wall clock and
uses the latest samples. Everything below the shell reads time only from the
tick.
"""

from __future__ import annotations

import math
import select
import sys
import time
import traceback
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

import simwire

from . import guidance
from .adaptive import all_params as adaptive_params
from .adaptive import layer as adaptive_layer
from .adaptive.layer import AdaptiveLayer
from .control import predictive, selftuning, supervisor
from .clock import LockstepClock, MonotonicClock, Pacer
from .control import layer as control_layer
from .control.allocation import Allocator
from .coordination import modes as modes_module
from .coordination import faults as faults_module
from .coordination import ship as ship_module
from .coordination.faults import Action, FaultInputs, FaultMonitor, load_nominal_model, sent_wrench
from .coordination.modes import AUTO, GUIDED, SURFACE, ModeManager
from .guidance.executor import CurrentChanged, ItemReached, MissionFinished
from .guidance.predictor import ManoeuvringPredictor
from .links import intake as intake_module
from .links.gcs import DEFAULT_STREAMS_HZ, STREAM_IDS, GroundStationLink
from .links.intake import Intake
from .links.param_protocol import ParamProtocol, ftp_nak_reply, preflight_storage
from .links.px4 import mode_from_px4
from .links.simlink import SensorInbox
from .links.udp import MavlinkUdp
from .mission import items as mission_items
from .mission.protocol import MissionProtocol
from .mission.store import MissionFileError, MissionStore
from .navigation import PARAMS as NAV_PARAMS
from .navigation import NavConfig, Navigator
from .navigation.health import ekf_status_report_fields, sys_status_sensor_bits
from .params import ParamDef, ParamError, ParamRegistry, ParamStore
from .scheduler import Scheduler, Task

VERSION = (0, 1, 0)

PARAMS = [
    ParamDef("SCHED_LOOP_RATE", 50, 10, 400, "Hz", "main loop rate (lockstep: the sim frame rate)",
             is_int=True, reboot_required=True),
    # Above sitl's default lockstep retry (0.5 s: one lost reply is not a lost link), and with the
    # idle loop's 0.1 s wake-up still within 1 s.
    ParamDef("SIM_LINK_TMO_S", 0.7, 0.05, 30.0, "s", "wall time without sensor frames before the sim link counts as lost"),
]

N_CONTROLS = 16
HEALTH_PERIOD_S = 0.1     # fault persistence is 0.5 s: a 0.1 s old health keeps detection within 1 s
# Lockstep frames are one period apart (a re-sent frame repeats its time). A frame stamped
# before the last answered one, or this far after it, is not from the plant's clock: refused.
MAX_FRAME_STEP_S = 5.0
SIM_RX_MAX = 64           # sim datagrams read per pass (sitl sends one a frame; the socket takes only sitl's)
CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)


def all_param_defs() -> list[ParamDef]:
    """Every parameter the autopilot declares, in a stable order (the MAVLink index)."""
    return [*PARAMS, *modes_module.PARAMS, *faults_module.PARAMS, *control_layer.PARAMS, *adaptive_layer.PARAMS, *adaptive_params(),
            *selftuning.PARAMS, *predictive.PARAMS, *supervisor.PARAMS, *NAV_PARAMS, *mission_items.PARAMS,
            *guidance.PARAMS, *intake_module.PARAMS, *ship_module.PARAMS]


class Autopilot:
    def __init__(self, params: ParamRegistry, frame, sim: MavlinkUdp, gcs: MavlinkUdp, lockstep: bool = True,
                 state_dir: Path | None = None, vehicle_file: Path | None = None, speed: float = math.inf):
        self.params = params
        self.lockstep = lockstep
        self.pacer = Pacer(speed)                    # --speed: a lockstep frame waits until it is due
        self.clock = LockstepClock() if lockstep else MonotonicClock()
        self.sim = sim
        sim.wire = simwire.Codec(sim.mav, mavlink)           # the sim link's messages: pymavlink's bytes, faster
        self.inbox = SensorInbox()
        self.nav = Navigator(NavConfig.from_params(params))
        self.nav_state = None
        self.mission_store = MissionStore(state_dir / "mission.waypoints" if state_dir else None)
        self.param_store = ParamStore(state_dir / "params.param", background=True) if state_dir else None
        self.modes = ModeManager(params, context=self)
        self.control = control_layer.ControlLayer(params, Allocator(frame))
        self.adaptive = AdaptiveLayer(params)
        model = None
        if vehicle_file is not None:
            try:
                model = load_nominal_model(vehicle_file)
            except ValueError as exc:
                print(f"auv-autopilot: thruster check off: {exc}", file=sys.stderr)
        self.faults = FaultMonitor(params, model)
        self.ship = ship_module.pilot_for(params, frame, model)     # a surface vessel: seed 003's AUTO
        # Guidance's view one thrust delay ahead (guidance/predictor.py); needs the vehicle's model.
        self.predictor = ManoeuvringPredictor.from_nominal(model) if model is not None and model.sway else None
        self._health = None                  # NavHealth, refreshed at HEALTH_PERIOD_S (it costs ~100 us)
        self._health_time_s = -1.0
        self._setpoints = None                       # the last cycle's guidance output (adaptive layer, telemetry)
        self.gcs = GroundStationLink(gcs, self)
        # Each cycle: the sim link first, then ground-station input within its budget (links/intake.py).
        self.gcs_intake = Intake(gcs, params)
        self._drop_mark = (0, 0)                     # (dropped, received) at the last SYS_STATUS
        self.param_service = ParamProtocol(params, gcs.send, self.gcs.refusal_text)
        self.mission_service = MissionProtocol(
            self.mission_store, gcs.send, mission_items.validator_from_params(params), params=params,
            statustext=self.gcs.refusal_text, on_mission_changed=self._mission_changed,
            on_set_current=self._mission_set_current, allow_reply=self.gcs.allow_reply)
        self.gcs.services = [self.param_service, self.mission_service]
        self.reboot_requested = False
        self.shutdown_requested = False
        self._commands = [0.0] * self.control.allocator.count
        self._sent_wrench = (0.0,) * 6
        self._last_reply: bytes | None = None
        self._last_answered_usec = -1
        self._last_frame_wall = time.monotonic()
        self.sim_link_timeouts = 0
        self.gcs_handler_errors = 0
        self.duplicate_frames = 0
        self.refused_frames = 0
        self._sim_link_lost = False
        loop_hz = params["SCHED_LOOP_RATE"]
        self.scheduler = Scheduler(loop_hz, [
            Task("navigation", self._navigate, loop_hz, 2000),
            Task("coordination", self._coordinate, loop_hz, 500),
            Task("adaptive", self._adapt, 1.0 / params["ID_SAMPLE_S"], 3000),
            Task("control", self._control, loop_hz, 1000),
            Task("services", self._services, loop_hz, 1000),
            Task("telemetry", self.gcs.send_streams, loop_hz, 2000),
        ], timer_us=lambda: time.perf_counter() * 1e6)
        self.scheduler.on_error = self._task_error

    def load_mission(self) -> None:
        """The mission saved by the last run, if any (a bad file is reported and left alone)."""
        try:
            n = self.mission_store.load(mission_items.validator_from_params(self.params))
        except MissionFileError as exc:
            print(f"auv-autopilot: saved mission not loaded: {exc}", file=sys.stderr)
            return
        if n:
            print(f"auv-autopilot: mission of {n} items loaded from {self.mission_store.path}", file=sys.stderr)

    def _task_error(self, task: str, exc: BaseException) -> None:
        traceback.print_exception(exc, file=sys.stderr)
        self.gcs.statustext(mavlink.MAV_SEVERITY_CRITICAL, f"Task {task} failed: {type(exc).__name__}")

    # -- the cycle --------------------------------------------------------
    def _navigate(self, now_s: float) -> None:
        ib = self.inbox
        nav = self.nav
        if ib.new_imu:
            nav.predict(ib.time_s, ib.gyro_rad_s, ib.accel_m_s2)
        if ib.new_mag:
            nav.update_magnetometer(ib.mag_gauss)
        if ib.new_pressure:
            nav.update_pressure(ib.abs_pressure_pa)
        if ib.new_dvl:
            nav.update_dvl(ib.dvl_velocity_m_s, ib.dvl_variance_m2_s2, ib.dvl_bottom_lock)
        if ib.new_gps and ib.gps_fix:
            had_origin = nav.origin is not None
            nav.update_gps(ib.gps_lat_deg, ib.gps_lon_deg, ib.gps_h_std_m)   # the first surface fix sets the origin
            if not had_origin and nav.origin is not None:
                self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, "Origin set from GPS")
        ib.clear_new()
        self.nav_state = nav.state if nav.initialised else None

    def nav_health(self, now_s: float | None = None):
        """The navigation health, at most HEALTH_PERIOD_S old (it is too costly for every cycle)."""
        now_s = self.clock.now() if now_s is None else now_s
        if self._health is None or not 0.0 <= now_s - self._health_time_s < HEALTH_PERIOD_S:
            self._health = self.nav.health
            self._health_time_s = now_s
        return self._health

    def nav_ok(self) -> bool:
        return self.nav_state is not None and self.nav.good_to_control

    def position_ok(self) -> bool:
        return self.nav.origin is not None

    def _coordinate(self, now_s: float) -> None:
        for event in self.modes.mode.events:
            if isinstance(event, ItemReached):
                self.gcs.send(self.mission_service.item_reached(event.seq))
                self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, f"Reached item {event.seq}")
            elif isinstance(event, CurrentChanged):
                self.mission_store.set_current(event.seq)
                self.gcs.send(self.mission_current_message())
            elif isinstance(event, MissionFinished):
                self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, "Mission complete")
        self.modes.mode.events.clear()
        self._diagnose(now_s)
        for event in self.modes.events:
            self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, event)
        self.modes.events.clear()

    def _diagnose(self, now_s: float) -> None:
        """Fault diagnosis and the failsafe actions (seed 001 Fig. 6: fault -> emergency response)."""
        nav = self.nav_state
        inputs = FaultInputs(
            time_s=now_s, wall_time_s=time.monotonic(),
            nav=self.nav_health(now_s) if self.nav.initialised else None,
            depth_m=nav.depth_m if nav else None, gcs_last_heartbeat_wall_s=self.gcs.last_heartbeat_s,
            sim_link_lost=self._sim_link_lost, armed=self.modes.armed,
            wrench=self._sent_wrench, wrench_limited=self.control.limited,
            velocity_body_m_s=nav.velocity_body_m_s if nav else None,
            body_rate_rad_s=nav.body_rate_rad_s if nav else None,
            roll_rad=nav.roll_rad if nav else 0.0, pitch_rad=nav.pitch_rad if nav else 0.0,
            frame_time_s=self.inbox.time_s if self.inbox.frames else None)
        for event in self.faults.update(inputs):
            severity = mavlink.MAV_SEVERITY_CRITICAL if event.onset and event.action >= Action.FIXED_PID \
                else mavlink.MAV_SEVERITY_WARNING
            self.gcs.statustext(severity, event.text)
            if event.onset and self.modes.armed:
                self._failsafe(event.action)
        fallback = any(self.faults.action_of(n) == Action.FIXED_PID for n in self.faults.active)
        self.control.heading.fallback = self.control.depth.fallback = fallback

    def _failsafe(self, action: Action) -> None:
        nav = self.nav_state
        if action == Action.HOLD and self.modes.failsafe_hold(nav):
            return
        if action in (Action.HOLD, Action.SURFACE):
            ok, _ = self.modes.set_mode(SURFACE, nav, nav is not None, self.position_ok())
            if ok:
                return
            action = Action.CUT_THRUST                # cannot hold or surface under control: float up
        if action == Action.CUT_THRUST:
            self.modes.disarm()
            self.gcs.statustext(mavlink.MAV_SEVERITY_EMERGENCY, "Thrust cut: floating up")

    def _control(self, now_s: float) -> None:
        if not self.modes.armed or self.nav_state is None:
            self._commands = [0.0] * self.control.allocator.count
            self.control.reset()
        else:
            setpoints = self.modes.run(self.nav_state)
            self._setpoints = setpoints
            self._commands = self.control.update(setpoints, self.nav_state, self.scheduler.period_s)
            if self.ship is not None and self.ship.active and self.modes.mode.number == AUTO:
                tau_u, tau_r = self.ship.update(self.nav_state, self.scheduler.period_s)
                self._commands, _ = self.control.allocator.allocate((tau_u, 0.0, 0.0, 0.0, 0.0, tau_r))
            self.adaptive.observe(self.control.u_heading, self.control.u_depth, self.scheduler.period_s)
        # What the thrusters were told, once a cycle: the thruster check (next cycle's diagnosis)
        # and the predictor's commands in flight, armed or not.
        self._sent_wrench = sent_wrench(self.control.allocator, self._commands)
        if self.predictor is not None:
            if self.nav_state is None:
                self.predictor.reset()
            else:   # on the navigation's clock, which the predictions run on (sim time, also in real time)
                X, Y, _, _, _, N = self._sent_wrench
                self.predictor.record(self.nav_state.time_s, X, Y, N)

    def _adapt(self, now_s: float) -> None:
        """Adaptive layer: identify, judge validity, retune and let the supervisors choose (seed 001 Fig. 6)."""
        if self.nav_state is None or not self.modes.armed:
            return
        depth_ref_m = self._setpoints.depth_m if self._setpoints is not None else None
        self.adaptive.update(now_s, self.nav_state, self.control.u_depth, depth_ref_m)
        for loop, estimate in ((self.control.heading, self.adaptive.heading_estimate),
                               (self.control.depth, self.adaptive.depth_estimate)):
            loop.apply(estimate, now_s)
            for event in loop.events:
                self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, event.text(loop.name))
            loop.events.clear()

    def _services(self, now_s: float) -> None:
        # The ground-station microservices talk to a peer that lives in real
        # time (a person, MAVProxy, MAVSDK): their timeouts, retries and pacing
        # run on the wall clock, also in lockstep.
        now_s = time.monotonic()
        self.gcs_intake.new_cycle()
        self.gcs.link.peer_expiry_s = self.params["GCS_PEER_TMO_S"]
        self.gcs.link.expire_peers(now_s)
        self.param_service.tick(now_s)
        self.mission_service.tick(now_s)
        if self.param_store is not None:
            backup = self.param_store.tick(now_s)
            if backup is not None:
                self.gcs.statustext(mavlink.MAV_SEVERITY_WARNING, f"Bad param file kept as {backup.name}")

    def _reply(self, time_usec: int) -> None:
        controls = [0.0] * N_CONTROLS
        controls[: len(self._commands)] = [float(c) for c in self._commands]
        mode_flags = mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.modes.armed else 0
        self._last_reply = self.sim.wire.encode("HIL_ACTUATOR_CONTROLS", time_usec, controls, mode_flags, 0)
        self.sim.send_bytes(self._last_reply)
        self._last_answered_usec = time_usec

    def on_frame(self) -> None:
        """A complete sensor frame arrived (lockstep: the tick)."""
        self._last_frame_wall = time.monotonic()
        if self._sim_link_lost:
            self._sim_link_lost = False
            self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, "Sim link restored")
        if self.lockstep:
            if self.inbox.frame_time_usec == self._last_answered_usec and self._last_reply is not None:
                self.duplicate_frames += 1                  # sitl re-sent a frame: answer it again, run nothing
                self.inbox.clear_new()                      # and forget its samples: they were used once already
                self.sim.send_bytes(self._last_reply)
                return
            if self._last_answered_usec >= 0 and not (
                    0 < self.inbox.frame_time_usec - self._last_answered_usec <= MAX_FRAME_STEP_S * 1e6):
                # One forged far-future stamp would otherwise stop the clock (and navigation,
                # telemetry) for good; a stamp in the past would run an extra control cycle.
                self.refused_frames += 1
                self.inbox.time_s = self._last_answered_usec * 1e-6
                self.inbox.frame_time_usec = self._last_answered_usec
                return
            wait_s = self.pacer.wait_s(self.inbox.time_s, time.monotonic())
            if wait_s > 0.0:
                time.sleep(wait_s)                          # --speed: not due yet (at most a frame period)
            self.clock.advance_to(self.inbox.time_s)
            self.scheduler.tick(self.clock.now())
            self._reply(self.inbox.frame_time_usec)

    # -- missions and GUIDED --------------------------------------------------
    def to_ned(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        n, e, _ = self.nav.geodetic_to_ned(lat_deg, lon_deg)
        return n, e

    def to_geo(self, north_m: float, east_m: float) -> tuple[float, float]:
        lat, lon, _ = self.nav.ned_to_geodetic(north_m, east_m)
        return lat, lon

    def _mission_changed(self) -> None:
        if self.modes.mode.number == AUTO:
            self.modes.set_mode(modes_module.POSHOLD, self.nav_state, self.nav_ok(), self.position_ok())
            self.gcs.statustext(mavlink.MAV_SEVERITY_WARNING, "Mission replaced: holding position")

    def _mission_set_current(self, seq: int, reset: bool) -> None:
        mode = self.modes.mode
        if mode.number == AUTO and self.nav_state is not None:
            mode.set_current(seq, self.nav_state, reset)
        self.gcs.send(self.mission_current_message())

    def guided_target_local(self, north_m: float, east_m: float, down_m: float) -> bool:
        if not self.position_ok() or down_m < 0:
            self.gcs.refused += 1
            return False
        lat, lon = self.to_geo(north_m, east_m)
        return self.guided_target_global(lat, lon, down_m)

    def guided_target_global(self, lat_deg: float, lon_deg: float, depth_m: float) -> bool:
        mode = self.modes.mode
        if mode.number != GUIDED or self.nav_state is None or not (
                math.isfinite(lat_deg) and math.isfinite(lon_deg) and 0.0 <= depth_m <= self.params["MIS_MAX_DEPTH"]
                and abs(lat_deg) <= 90 and abs(lon_deg) <= 180):
            self.gcs.refused += 1
            return False
        mode.set_target(self.nav_state, lat_deg, lon_deg, depth_m)
        return True

    # -- facts for the GCS link -------------------------------------------
    def statistics(self) -> dict:
        """The run's figures: scheduler tasks, cycle-time percentiles, link counters."""
        rep = self.scheduler.report()
        cycles = np.array(self.scheduler.cycle_us) if self.scheduler.cycle_us else np.zeros(1)
        rep.update({
            "cycle_median_us": float(np.median(cycles)),
            "cycle_p99_us": float(np.percentile(cycles, 99)),
            "duplicate_frames": self.duplicate_frames,
            "refused_frames": self.refused_frames,
            "sim_link_timeouts": self.sim_link_timeouts,
            "sim_bad_packets": self.sim.bad_packets,
            "gcs_bad_packets": self.gcs.link.bad_packets,
            "send_errors": self.sim.send_errors + self.gcs.link.send_errors,
            "gcs_refused": self.gcs.refused,
            "gcs_handler_errors": self.gcs_handler_errors,
            "gcs_rx": self.gcs_intake.stats(),
            "gcs_rx_dropped": self.gcs_intake.drops,
            "sim_rx_dropped": self.sim.kernel_drops,
            "gcs_peers": len(self.gcs.link.peers), "gcs_peers_expired": self.gcs.link.peers_expired,
            "gcs_peers_refused": self.gcs.link.peers_refused,
            "gcs_requests_unanswered": self.gcs.replies.refused, "gcs_texts_suppressed": self.gcs.texts.refused,
            "param_lists_coalesced": self.param_service.stats["lists_coalesced"],
            "armed": self.modes.armed,
            "mode": self.modes.mode.number,
            "faults": self.faults.report(),
        })
        return rep

    def failsafe_active(self) -> bool:
        return bool(self.faults.active)

    def load(self) -> float:
        return self.scheduler.load

    def dropped_packets(self) -> int:
        return (self.sim.bad_packets + self.gcs.link.bad_packets + self.refused_frames
                + self.sim.kernel_drops + self.gcs_intake.drops)

    def drop_rate_comm(self) -> int:
        """SYS_STATUS drop_rate_comm: the share of datagrams dropped since the last call, in c%."""
        dropped = self.dropped_packets()
        received = self.sim.received + self.gcs.link.received
        d_drop, d_recv = dropped - self._drop_mark[0], received - self._drop_mark[1]
        self._drop_mark = (dropped, received)
        return int(round(10000 * d_drop / (d_drop + d_recv))) if d_drop > 0 else 0

    def commands(self) -> list[float]:
        return [float(c) for c in self._commands]

    def throttle_pct(self) -> float:
        return 100.0 * max((abs(c) for c in self._commands), default=0.0)

    def lat_lon_deg(self) -> tuple[float, float]:
        if self.nav.origin is None:
            return 0.0, 0.0
        return self.to_geo(*self.nav_state.position_ned_m[:2])

    def sensor_bits(self) -> tuple[int, int, int]:
        present, enabled, health = sys_status_sensor_bits(self.nav_health())
        # MAVProxy prints "fence breach" unless the geofence bit is healthy; there is no fence.
        fence = mavlink.MAV_SYS_STATUS_GEOFENCE
        motors = mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        return present | fence | motors, enabled | fence | motors, health | fence | motors

    def ekf_status_fields(self) -> dict:
        return ekf_status_report_fields(self.nav_health(), self.nav.config)

    def named_values(self) -> dict[str, float]:
        c = self.control
        out = {"U_DEP": c.u_depth, "U_HDG": c.u_heading, "LOAD": self.scheduler.load,
               "LAW_H": float(supervisor.LAW_INDEX[c.heading.switch.active]),
               "LAW_D": float(supervisor.LAW_INDEX[c.depth.switch.active])}
        out.update(self.adaptive.named_values())
        sp = self._setpoints                                 # the set-points flown, for plots (tools/plot.py)
        if sp is not None and self.modes.armed:
            if sp.depth_m is not None:
                out["SP_DEP"] = sp.depth_m
            if sp.heading_rad is not None:
                out["SP_HDG"] = math.degrees(sp.heading_rad) % 360.0
        return out

    def nav_controller_message(self):
        """NAV_CONTROLLER_OUTPUT as ArduSub fills it: desired heading, the bearing and distance to the
        target, depth error as altitude error (target - current altitude) and the cross-track error."""
        sp, nav = self._setpoints, self.nav_state
        if sp is None or nav is None or not self.modes.armed:
            return None
        hdg_sp = sp.heading_rad if sp.heading_rad is not None else nav.yaw_rad
        nav_bearing = int(round(math.degrees(hdg_sp))) % 360
        target_bearing, wp_dist, xtrack = nav_bearing, 0, 0.0
        executor = getattr(self.modes.mode, "executor", None)
        target = executor.target_ne_m() if executor is not None else None
        if target is not None:
            n, e = nav.position_ned_m[0], nav.position_ned_m[1]
            target_bearing = int(round(math.degrees(math.atan2(target[1] - e, target[0] - n)))) % 360
            wp_dist = min(int(math.hypot(target[0] - n, target[1] - e)), 65535)
            xtrack = float(sp.cross_track_m)
        alt_error = nav.depth_m - sp.depth_m if sp.depth_m is not None else 0.0
        speed_error = sp.surge_speed_m_s - nav.velocity_body_m_s[0] if sp.surge_speed_m_s is not None else 0.0
        return self.gcs.link.mav.nav_controller_output_encode(
            math.degrees(nav.roll_rad), math.degrees(nav.pitch_rad), nav_bearing, target_bearing, wp_dist,
            alt_error, speed_error, xtrack)

    def mission_current_message(self):
        state = mavlink.MISSION_STATE_ACTIVE if self.modes.mode.number == AUTO else mavlink.MISSION_STATE_NOT_STARTED
        return self.mission_service.mission_current(state)

    def autopilot_version_message(self):
        major, minor, patch = VERSION
        sw = (major << 24) | (minor << 16) | (patch << 8)
        return self.gcs.link.mav.autopilot_version_encode(CAPABILITIES, sw, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                          0, 0, 0, [0] * 18)

    def home_position_message(self):
        if self.nav.origin is None:
            return None
        lat, lon = self.to_geo(0.0, 0.0)
        return self.gcs.link.mav.home_position_encode(int(lat * 1e7), int(lon * 1e7), 0, 0.0, 0.0, 0.0,
                                                      [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, int(self.clock.now() * 1e6))

    def ftp_reply(self, msg):
        return ftp_nak_reply(msg)

    # -- commands ---------------------------------------------------------------
    def set_mode(self, number: int) -> int:
        if self.ship is not None:
            mode = self.modes.modes.get(number)
            if number != AUTO and mode is not None and mode.needs_depth:   # a surface vessel: no depth loop
                self.gcs.statustext(mavlink.MAV_SEVERITY_WARNING, f"{mode.name}: no depth on a surface vessel")
                return mavlink.MAV_RESULT_DENIED
            self.ship.stop()
            if number == AUTO and self.nav_ok() and self.position_ok():
                why = self.ship.start(self.ship.mission_waypoints(self.mission_store.items, self.to_ned),
                                      self.nav_state.yaw_rad)
                if why is not None:
                    self.gcs.statustext(mavlink.MAV_SEVERITY_WARNING, why)
                    return mavlink.MAV_RESULT_DENIED
        ok, why = self.modes.set_mode(number, self.nav_state, self.nav_ok(), self.position_ok())
        if not ok:
            self.gcs.refusal_text(mavlink.MAV_SEVERITY_WARNING, why)
            return mavlink.MAV_RESULT_DENIED
        return mavlink.MAV_RESULT_ACCEPTED

    def command(self, command: int, p: tuple, frame: int | None) -> int:
        """Run one MAV_CMD (from COMMAND_LONG or COMMAND_INT); returns the MAV_RESULT for its COMMAND_ACK."""
        handler = self._COMMANDS.get(command)
        if handler is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if command == mavlink.MAV_CMD_DO_REPOSITION:
            return handler(self, p, frame)                # DO_REPOSITION uses NaN for "unchanged"
        # MAVSDK fills the parameters a command does not use with NaN: those
        # read as 0 ("unset"). NaN in a parameter the command reads, or an
        # infinity anywhere in param1-4, is refused.
        reads = self._READS.get(command, (0, 1, 2, 3))
        if any(not math.isfinite(p[i]) for i in reads) or any(math.isinf(v) for v in p[:4]):
            return mavlink.MAV_RESULT_DENIED
        p = tuple(0.0 if math.isnan(v) else v for v in p[:4]) + tuple(p[4:])
        return handler(self, p, frame)

    def _cmd_arm(self, p, frame) -> int:
        if p[0] == 1.0:
            ok, why = self.modes.arm(self.nav_ok())
            if not ok:
                self.gcs.refusal_text(mavlink.MAV_SEVERITY_CRITICAL, why)
                return mavlink.MAV_RESULT_DENIED
            return mavlink.MAV_RESULT_ACCEPTED
        if p[0] == 0.0:
            self.modes.disarm()
            return mavlink.MAV_RESULT_ACCEPTED
        return mavlink.MAV_RESULT_DENIED

    def _cmd_set_mode(self, p, frame) -> int:
        if not (int(p[0]) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
            return mavlink.MAV_RESULT_DENIED
        custom, sub = int(p[1]), int(p[2])
        if self.ship is not None:                     # a surface vessel speaks Rover's mode numbers
            number = None if sub else self.ship.mode_from_rover(custom)
            return mavlink.MAV_RESULT_DENIED if number is None else self.set_mode(number)
        if sub:
            # MAVSDK (PX4 numbering) puts a sub-mode in param3; ArduSub never does.
            number = mode_from_px4(custom, sub)
            if number is None:
                return mavlink.MAV_RESULT_DENIED
            return self.set_mode(number)
        return self.set_mode(custom)

    def _cmd_mission_start(self, p, frame) -> int:
        first = int(p[0])
        if first > 0 and not self.mission_store.set_current(first):
            return mavlink.MAV_RESULT_DENIED
        return self.set_mode(AUTO)

    def _cmd_set_mission_current(self, p, frame) -> int:
        return self.mission_service.do_set_mission_current(p[0], p[1])

    def _cmd_change_speed(self, p, frame) -> int:
        speed = p[1]
        if speed < 0 or speed > self.params["MIS_MAX_SPEED"]:
            return mavlink.MAV_RESULT_DENIED
        for mode in self.modes.modes.values():
            executor = getattr(mode, "executor", None)
            if executor is not None:
                executor.set_speed(speed)
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_request_message(self, p, frame) -> int:
        name = {mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION: "AUTOPILOT_VERSION"}.get(int(p[0])) or STREAM_IDS.get(int(p[0]))
        if name is None or not self.gcs.send_message(name, self.clock.now()):
            return mavlink.MAV_RESULT_DENIED
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_capabilities(self, p, frame) -> int:
        self.gcs.send_message("AUTOPILOT_VERSION", self.clock.now())
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_home(self, p, frame) -> int:
        return mavlink.MAV_RESULT_ACCEPTED if self.gcs.send_message("HOME_POSITION", self.clock.now()) \
            else mavlink.MAV_RESULT_TEMPORARILY_REJECTED

    def _cmd_message_interval(self, p, frame) -> int:
        name = STREAM_IDS.get(int(p[0]))
        if name is None:
            return mavlink.MAV_RESULT_DENIED
        interval_us = p[1]
        if interval_us == 0:
            self.gcs.set_interval(name, 1.0 / DEFAULT_STREAMS_HZ[name])
        else:
            self.gcs.set_interval(name, interval_us * 1e-6 if interval_us > 0 else 0.0)
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_storage(self, p, frame) -> int:
        result = preflight_storage(p[0], self.params, self.param_store)
        if result == mavlink.MAV_RESULT_ACCEPTED and int(p[1]) == 0 and self.mission_store.path is not None:
            self.load_mission()
        return result

    def _cmd_reboot(self, p, frame) -> int:
        if self.modes.armed:
            self.gcs.refusal_text(mavlink.MAV_SEVERITY_WARNING, "Reboot refused: disarm first")
            return mavlink.MAV_RESULT_DENIED
        if p[0] == 1.0:
            self.reboot_requested = True
        elif p[0] == 2.0:
            self.shutdown_requested = True
        elif p[0] != 0.0:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if self.param_store is not None:
            self.param_store.save(self.params)
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_reposition(self, p, frame) -> int:
        if p[1] and int(p[1]) & mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE and self.modes.mode.number != GUIDED:
            if self.set_mode(GUIDED) != mavlink.MAV_RESULT_ACCEPTED:
                return mavlink.MAV_RESULT_DENIED
        if self.modes.mode.number != GUIDED or frame is None:
            return mavlink.MAV_RESULT_DENIED
        lat, lon, alt = p[4], p[5], p[6]
        depth = self.nav_state.depth_m if not math.isfinite(alt) else -alt
        ok = self.guided_target_global(lat, lon, depth)
        return mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_DENIED

    # The parameters (0-based) each command reads; any others may be NaN.
    _READS = {
        mavlink.MAV_CMD_COMPONENT_ARM_DISARM: (0,),
        mavlink.MAV_CMD_DO_SET_MODE: (0, 1),
        mavlink.MAV_CMD_MISSION_START: (),
        mavlink.MAV_CMD_DO_SET_MISSION_CURRENT: (0,),
        mavlink.MAV_CMD_DO_CHANGE_SPEED: (1,),
        mavlink.MAV_CMD_REQUEST_MESSAGE: (0,),
        mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: (),
        mavlink.MAV_CMD_GET_HOME_POSITION: (),
        mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: (0, 1),
        mavlink.MAV_CMD_PREFLIGHT_STORAGE: (0,),
        mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: (0,),
    }

    _COMMANDS = {
        mavlink.MAV_CMD_COMPONENT_ARM_DISARM: _cmd_arm,
        mavlink.MAV_CMD_DO_SET_MODE: _cmd_set_mode,
        mavlink.MAV_CMD_MISSION_START: _cmd_mission_start,
        mavlink.MAV_CMD_DO_SET_MISSION_CURRENT: _cmd_set_mission_current,
        mavlink.MAV_CMD_DO_CHANGE_SPEED: _cmd_change_speed,
        mavlink.MAV_CMD_REQUEST_MESSAGE: _cmd_request_message,
        mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _cmd_capabilities,
        mavlink.MAV_CMD_GET_HOME_POSITION: _cmd_home,
        mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: _cmd_message_interval,
        mavlink.MAV_CMD_PREFLIGHT_STORAGE: _cmd_storage,
        mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: _cmd_reboot,
        mavlink.MAV_CMD_DO_REPOSITION: _cmd_reposition,
    }

    # -- the shell loop ---------------------------------------------------
    def _service_links(self) -> None:
        """The sim link first; then ground-station input within this cycle's budget."""
        now = time.monotonic()                    # see _services: the GCS side lives on the wall clock
        for msg in self.sim.receive(max_datagrams=SIM_RX_MAX):
            if self.inbox.take(msg):
                self.on_frame()
        if not self.gcs_intake.exhausted:
            self.gcs_intake.service(self._gcs_message, now_s=now)

    def _gcs_message(self, msg) -> None:
        try:
            self.gcs.handle(msg, time.monotonic())
        except Exception as exc:       # a handler bug must not take the vehicle down: count, report once
            self.gcs_handler_errors += 1
            if self.gcs_handler_errors == 1:
                traceback.print_exception(exc, file=sys.stderr)
                self.gcs.statustext(mavlink.MAV_SEVERITY_CRITICAL, f"GCS {msg.get_type()} failed: {type(exc).__name__}")

    def run(self, stop=lambda: False) -> None:
        """Serve both links until ``stop()`` is true or a reboot / shutdown is asked for."""
        period = self.scheduler.period_s
        next_tick = time.monotonic()
        last_hello = 0.0
        last_idle_heartbeat = 0.0
        sim_only, both = [self.sim.sock], [self.sim.sock, self.gcs.link.sock]
        while not (stop() or self.reboot_requested or self.shutdown_requested):
            now_wall = time.monotonic()
            if now_wall - last_hello >= 1.0:
                # The sim link's heartbeat tells sitl where we are.
                last_hello = now_wall
                self.sim.send(self.sim.mav.heartbeat_encode(mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_GENERIC,
                                                            0, 0, mavlink.MAV_STATE_ACTIVE))
            timeout = 0.1 if self.lockstep else max(0.0, next_tick - now_wall)   # 0.1: sim link loss seen in time
            # A spent ground-station budget leaves its input in the socket until the next cycle.
            select.select(sim_only if self.gcs_intake.exhausted else both, [], [], timeout)
            self._service_links()
            silent_s = now_wall - self._last_frame_wall
            if self.inbox.frames and silent_s > self.params["SIM_LINK_TMO_S"] and not self._sim_link_lost:
                self._sim_link_lost = True
                self.sim_link_timeouts += 1
                self.gcs.statustext(mavlink.MAV_SEVERITY_CRITICAL, "Sim link lost")
            if self.lockstep:
                # With no frames the clock stands still: keep the heartbeat and the services going.
                if silent_s > 0.1:
                    self._services(now_wall)
                    if now_wall - last_idle_heartbeat >= 1.0:
                        last_idle_heartbeat = now_wall
                        self.gcs.send_heartbeat()
                continue
            if time.monotonic() >= next_tick:
                next_tick += period
                if next_tick < time.monotonic():
                    next_tick = time.monotonic() + period
                self.scheduler.tick(self.clock.now())
                if self.inbox.frame_time_usec >= 0:
                    self._reply(self.inbox.frame_time_usec)
        if self.param_store is not None:
            if self.param_store.dirty:
                self.param_store.save(self.params)
            self.param_store.flush()
