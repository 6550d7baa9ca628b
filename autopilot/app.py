"""The autopilot program: the layers of seed 001 Fig. 5 on a fixed-rate task table.

One cycle, data flowing one way (seed 001 Fig. 6; the picture in docs/ARCHITECTURE.md):

    sim link inbox -> navigation (preprocessing + EKF) -> NavState
                   -> coordination (the modes' events, fault diagnosis -> FailsafeDecision)
                   -> adaptive layer (identification, the law switch)
                   -> control (mode set-points -> laws + allocation) -> sim link reply
    ground-station services; telemetry from a VehicleSnapshot

In lockstep each sensor frame from sitl is one tick, stamped with the
frame's simulated time; in real time the tick comes from the wall clock and
uses the latest samples. Everything below the shell reads time only from the
tick.
"""

from __future__ import annotations

import math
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
from .clock import LockstepClock, MonotonicClock, Pacer
from .control import dafnoc, hedge_algebra, predefined_time, predictive, selftuning, supervisor
from .control import layer as control_layer
from .control.allocation import Allocator
from .coordination import failsafe
from .coordination import faults as faults_module
from .coordination import ice as ice_module
from .coordination import modes as modes_module
from .coordination import pilot as pilot_module
from .coordination import ship as ship_module
from .coordination import trajectory as trajectory_module
from .coordination.context import VehicleContext
from .coordination.faults import FaultInputs, FaultMonitor, load_nominal_model, sent_wrench
from .coordination.modes import AUTO, GUIDED, ICE_RETURN, MODE_CLASSES, POSHOLD, ModeManager, controllable
from .guidance import offboard
from .guidance.executor import CurrentChanged, ItemReached, MissionFinished
from .guidance.offboard import StreamLost, StreamResumed
from .guidance.predictor import ManoeuvringPredictor
from .guidance.terrain import RangeLost, RangeRestored
from .links import intake as intake_module
from .links import telemetry
from .links.commands import CommandDispatcher
from .links.gcs import GroundStationLink
from .links.intake import Intake
from .links.param_protocol import ParamProtocol
from .links.simlink import Frame, SensorInbox, SimEndpoint
from .links.telemetry import VehicleSnapshot
from .links.udp import MavlinkUdp
from .mission import items as mission_items
from .mission.protocol import MissionProtocol
from .mission.store import MissionFileError, MissionStore
from .navigation import PARAMS as NAV_PARAMS
from .navigation import NavConfig, Navigator
from .navigation.health import ekf_status_report_fields, sys_status_sensor_bits
from .params import ParamDef, ParamRegistry, ParamStore
from .scheduler import Scheduler, Task

PARAMS = [
    ParamDef("SCHED_LOOP_RATE", 50, 10, 400, "Hz", "main loop rate (lockstep: the sim frame rate)",
             is_int=True, reboot_required=True),
    # Above sitl's default lockstep retry (0.5 s: one lost reply is not a lost link), and with the
    # idle loop's 0.1 s wake-up still within 1 s.
    ParamDef("SIM_LINK_TMO_S", 0.7, 0.05, 30.0, "s",
             "wall time without sensor frames before the sim link counts as lost"),
]

HEALTH_PERIOD_S = 0.1     # fault persistence is 0.5 s: a 0.1 s old health keeps detection within 1 s


def all_param_defs() -> list[ParamDef]:
    """Every parameter the autopilot declares, in a stable order (the MAVLink index)."""
    return [*PARAMS, *modes_module.PARAMS, *pilot_module.PARAMS, *faults_module.PARAMS, *control_layer.PARAMS,
            *adaptive_layer.PARAMS, *adaptive_params(), *selftuning.PARAMS, *predictive.PARAMS, *supervisor.PARAMS,
            *NAV_PARAMS, *mission_items.PARAMS, *guidance.PARAMS, *offboard.PARAMS, *intake_module.PARAMS,
            *ship_module.PARAMS, *dafnoc.PARAMS, *hedge_algebra.PARAMS, *predefined_time.PARAMS, *ice_module.PARAMS]


class Autopilot:
    """The wiring of one autopilot and the bodies of its scheduler's tasks (seed 001 Fig. 6).

    The jobs around them are other modules': commands (links/commands.py), telemetry encoding
    (links/telemetry.py, from ``snapshot()``), the failsafe decision (coordination/failsafe.py),
    the lockstep protocol (links/simlink.py) and the select loop (shell.py).
    """

    def __init__(self, params: ParamRegistry, frame, sim: MavlinkUdp, gcs: MavlinkUdp, lockstep: bool = True,
                 state_dir: Path | None = None, vehicle_file: Path | None = None, speed: float = math.inf):
        self.params = params
        self.lockstep = lockstep
        self.pacer = Pacer(speed)                    # --speed: a lockstep frame waits until it is due
        self.clock = LockstepClock() if lockstep else MonotonicClock()
        self.sim = sim
        sim.wire = simwire.Codec(sim.mav, mavlink)           # the sim link's messages: pymavlink's bytes, faster
        self.sim_link = SimEndpoint(sim, time.monotonic())
        self.inbox = SensorInbox()
        self.nav = Navigator(NavConfig.from_params(params))
        self.mission_store = MissionStore(state_dir / "mission.waypoints" if state_dir else None)
        self.param_store = ParamStore(state_dir / "params.param", background=True) if state_dir else None
        model = None
        if vehicle_file is not None:
            try:
                model = load_nominal_model(vehicle_file)
            except ValueError as exc:
                print(f"auv-autopilot: thruster check off: {exc}", file=sys.stderr)
        # Guidance's view one thrust delay ahead (guidance/predictor.py); needs the vehicle's model.
        predictor = ManoeuvringPredictor.from_nominal(model) if model is not None and model.sway else None
        self._described_delay_s = predictor.delay_s if predictor is not None else 0.0
        if predictor is not None:
            predictor.history_s = params["ID_TD_MAX_S"]   # commands kept for any delay the scan may find
        self.vehicle = VehicleContext(self.nav, self.mission_store, predictor)
        self.vehicle.ice = ice_module.IceState(params)
        allocator = Allocator(frame)
        surface_vessel = ship_module.is_surface_vessel(frame)          # decided once, from the frame
        self.ship = ship_module.pilot_for(params, frame, model) if surface_vessel else None  # seed 003's AUTO
        # Modes that need thrust on an axis the frame lacks are refused (a ship's AUTO is its own pilot's).
        axes = None if surface_vessel else controllable(allocator.capability)
        self.modes = ModeManager(params, context=self.vehicle, axes=axes,
                                 mode_classes=(*MODE_CLASSES, ice_module.IceReturnMode))
        # Seed 002's trajectory laws in GUIDED, on a surge/pitch/yaw frame (coordination/trajectory.py).
        flies = trajectory_module.can_fly(allocator.capability) and model is not None and model.pitch is not None
        self.trajectory = trajectory_module.TrajectoryPilot(params, model) if flies else None
        params.add_check("TRJ_LAW", self._check_trajectory_law)
        self.modes.modes[GUIDED].trajectory_law = lambda: self.trajectory is not None and params["TRJ_LAW"] > 0
        self.control = control_layer.ControlLayer(params, allocator, model)
        self.adaptive = AdaptiveLayer(params)
        fin_axes = frozenset(i for t in frame if t.kind == "fin" for i, c in enumerate(t.column) if c)
        self.faults = FaultMonitor(params, model, surface_vessel=surface_vessel, fin_axes=fin_axes)
        self._health = None                  # NavHealth, refreshed at HEALTH_PERIOD_S (it costs ~100 us)
        self._health_time_s = -1.0
        self._setpoints = None                       # the last cycle's guidance output (adaptive layer, telemetry)
        self.gcs = GroundStationLink(gcs, params, self.snapshot)
        # Each cycle: the sim link first, then ground-station input within its budget (links/intake.py).
        self.gcs_intake = Intake(gcs, params)
        self.param_service = ParamProtocol(params, gcs.send, self.gcs.refusal_text)
        self.mission_service = MissionProtocol(
            self.mission_store, gcs.send, mission_items.validator_from_params(params), params=params,
            statustext=self.gcs.refusal_text, on_mission_changed=self._mission_changed,
            on_set_current=self._mission_set_current, allow_reply=self.gcs.allow_reply)
        self.dispatcher = CommandDispatcher(params, self.modes, self.vehicle, self.mission_service, self.gcs,
                                            self.clock.now, self.param_store, self.ship, self.load_mission)
        self.gcs.services = [self.param_service, self.mission_service]
        self.gcs.commands = self.dispatcher
        self.gcs.mission_current = self.mission_service.mission_current
        self._commands = [0.0] * self.control.allocator.count
        self._sent_wrench = (0.0,) * 6
        loop_hz = params["SCHED_LOOP_RATE"]
        self.scheduler = Scheduler(loop_hz, [
            Task("navigation", self._navigate, loop_hz, 2000),
            Task("coordination", self._coordinate, loop_hz, 500),
            Task("adaptive", self._adapt, 1.0 / params["ID_SAMPLE_S"], 3000),
            Task("control", self._control, loop_hz, 1000),
            Task("services", self.services, loop_hz, 1000),
            Task("telemetry", self.gcs.send_streams, loop_hz, 2000),
        ], timer_us=lambda: time.perf_counter() * 1e6)
        self.scheduler.on_error = self._task_error

    def _check_trajectory_law(self, law: float) -> str | None:
        if law > 0 and self.trajectory is None:
            return "TRJ_LAW: not a surge/pitch/yaw frame"
        if law == 0 and self.trajectory is not None and self.modes.mode.number == GUIDED:
            return "TRJ_LAW: GUIDED flies by it here"
        return None

    # For whoever steps the autopilot in process (tools/bench/inprocess.py): the vehicle context's.
    @property
    def nav_state(self):
        return self.vehicle.state

    def nav_ok(self) -> bool:
        return self.vehicle.nav_ok()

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
            self.vehicle.ice.observe_fix(ib.time_s)
            had_origin = nav.origin is not None
            nav.update_gps(ib.gps_lat_deg, ib.gps_lon_deg, ib.gps_h_std_m)   # the first surface fix sets the origin
            if not had_origin and nav.origin is not None:
                self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, "Origin set from GPS")
        new_range, new_up, new_target = ib.new_range, ib.new_up_range, ib.new_target
        ib.clear_new()
        self.vehicle.state = state = nav.state if nav.initialised else None
        if state is None:
            return
        if new_range:                 # the bottom's depth: the range from the depth it was taken at
            self.vehicle.bottom.update(ib.time_s, ib.altitude_m, state.depth_m, ib.altitude_max_m)
        ice = self.vehicle.ice
        if new_up:                    # the ice's (or the surface's) depth above
            ice.observe_range(ib.time_s, ib.up_range_m, state.depth_m, ib.up_range_max_m)
        if new_target and ice.enabled and nav.origin is not None:
            p = self.params
            if nav.update_transponder(ib.target_range_m, ib.target_bearing_rad, ib.time_s - ib.target_time_s,
                                      (p["ICE_TP_N_M"], p["ICE_TP_E_M"], p["ICE_TP_D_M"]), p["ICE_TP_RNG_SD"],
                                      math.radians(p["ICE_TP_BRG_SD"])):
                self.vehicle.state = state = nav.state
        ice.observe_track(state, self.modes.armed, self.modes.mode.number == ICE_RETURN)

    def nav_health(self, now_s: float | None = None):
        """The navigation health, at most HEALTH_PERIOD_S old (it is too costly for every cycle)."""
        now_s = self.clock.now() if now_s is None else now_s
        if self._health is None or not 0.0 <= now_s - self._health_time_s < HEALTH_PERIOD_S:
            self._health = self.nav.health
            self._health_time_s = now_s
        return self._health

    def _coordinate(self, now_s: float) -> None:
        for event in self.modes.take_guidance_events():
            if isinstance(event, ItemReached):
                self.gcs.send(self.mission_service.item_reached(event.seq))
                self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, f"Reached item {event.seq}")
            elif isinstance(event, CurrentChanged):
                self.mission_store.set_current(event.seq)
                self.gcs.send(self._mission_current())
            elif isinstance(event, MissionFinished):
                self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, "Mission complete")
            elif isinstance(event, (StreamLost, RangeLost, ice_module.IceNotice)):
                self.gcs.statustext(mavlink.MAV_SEVERITY_WARNING, event.text)
            elif isinstance(event, (StreamResumed, RangeRestored)):
                self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, event.text)
        self.vehicle.sticks = self.vehicle.pilot.current(time.monotonic(), self.params["FS_PILOT_TIMEOUT"])
        self._diagnose(now_s)
        for text in self.modes.take_texts():
            self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, text)

    def _diagnose(self, now_s: float) -> None:
        """Fault diagnosis and the failsafe responses (seed 001 Fig. 6: fault -> emergency response)."""
        nav = self.vehicle.state
        wall_s = time.monotonic()
        inputs = FaultInputs(
            time_s=now_s, wall_time_s=wall_s,
            nav=self.nav_health(now_s) if self.nav.initialised else None,
            depth_m=nav.depth_m if nav else None, gcs_last_heartbeat_wall_s=self.gcs.last_heartbeat_s,
            sim_link_lost=self.sim_link.lost, armed=self.modes.armed,
            pilot_lost=self.modes.mode.piloted and self.vehicle.pilot.lost(wall_s, self.params["FS_PILOT_TIMEOUT"]),
            wrench=self._sent_wrench, wrench_limited=self.control.limited,
            velocity_body_m_s=nav.velocity_body_m_s if nav else None,
            body_rate_rad_s=nav.body_rate_rad_s if nav else None,
            roll_rad=nav.roll_rad if nav else 0.0, pitch_rad=nav.pitch_rad if nav else 0.0,
            frame_time_s=self.inbox.time_s if self.inbox.frames else None)
        events = self.faults.update(inputs)
        self.vehicle.thrust_fault = "thruster" in self.faults.active
        decision = failsafe.decide(events, (self.faults.action_of(n) for n in self.faults.active),
                                   self.vehicle.ice.under_ice(self.inbox.time_s))    # on the sensors' clock
        for report in decision.reports:
            self.gcs.statustext(mavlink.MAV_SEVERITY_CRITICAL if report.critical else mavlink.MAV_SEVERITY_WARNING,
                                report.text)
            if report.response is not None and self.modes.failsafe(report.response, nav, self.vehicle.position_ok()):
                self.gcs.statustext(mavlink.MAV_SEVERITY_EMERGENCY, "Thrust cut: floating up")
        self.control.apply_failsafe(decision)

    def _control(self, now_s: float) -> None:
        nav = self.vehicle.state
        if not self.modes.armed or nav is None:
            self._commands = [0.0] * self.control.allocator.count
            self.control.reset()
        else:
            setpoints, notice = self.vehicle.ice.guard(self.modes.run(nav), nav)
            if notice is not None:
                self.gcs.statustext(mavlink.MAV_SEVERITY_WARNING, notice.text)
            self._setpoints = setpoints
            self._commands = self.control.update(setpoints, nav, self.scheduler.period_s)
            # the ship's AUTO, HOLD and GUIDED fly its own pilot (coordination/ship.py)
            tau = None if self.ship is None else self.ship.update(self.modes.mode.number, nav, self.scheduler.period_s)
            if tau is not None:
                self._commands, _ = self.control.allocator.allocate((tau[0], 0.0, 0.0, 0.0, 0.0, tau[1]))
            if self.trajectory is not None:
                if setpoints.trajectory is not None and self.params["TRJ_LAW"] > 0:
                    wrench = self.trajectory.update(nav, setpoints.trajectory, self.scheduler.period_s)
                    self._commands, _ = self.control.allocator.allocate(wrench)
                    self.trajectory.applied(sent_wrench(self.control.allocator, self._commands))
                else:
                    self.trajectory.stop()
        # What the thrusters were told, once a cycle: the thruster check (next cycle's diagnosis),
        # the thrust-delay scan and the predictor's commands in flight, armed or not.
        self._sent_wrench = sent_wrench(self.control.allocator, self._commands)
        if self.modes.armed and nav is not None:
            self.adaptive.observe(self.control.u_heading, self.control.u_depth, self.scheduler.period_s,
                                  nav.time_s, self._sent_wrench[5])
        predictor = self.vehicle.predictor
        if predictor is not None:
            if nav is None:
                predictor.reset()
            else:   # on the navigation's clock, which the predictions run on (sim time, also in real time)
                X, Y, _, _, _, N = self._sent_wrench
                predictor.record(nav.time_s, X, Y, N)

    def _adapt(self, now_s: float) -> None:
        """Adaptive layer: identify, judge validity, retune and let the supervisors choose (seed 001 Fig. 6)."""
        nav = self.vehicle.state
        if nav is None or not self.modes.armed:
            return
        depth_ref_m = self._setpoints.depth_m if self._setpoints is not None else None
        self.adaptive.update(now_s, nav, self.control.u_depth, depth_ref_m)
        delay = self.adaptive.thrust_delay_estimate
        predictor = self.vehicle.predictor
        if predictor is not None:
            if not self.params["ID_TD_ENABLE"]:
                predictor.set_delay(self._described_delay_s)
            elif delay is not None and delay.confident:
                predictor.set_delay(delay.delay_s)     # the dead time this vehicle shows, not the frame file's
        for loop, estimate in ((self.control.heading, self.adaptive.heading_estimate),
                               (self.control.depth, self.adaptive.depth_estimate)):
            loop.apply(estimate, now_s)
            for event in loop.events:
                self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, event.text(loop.name))
            loop.events.clear()

    def services(self, now_s: float) -> None:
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

    def reply(self) -> None:
        """Answer the latest frame with this cycle's thruster commands."""
        self.sim_link.reply(self.inbox.frame_time_usec, self._commands, self.modes.armed)

    def on_frame(self) -> None:
        """A complete sensor frame arrived (lockstep: the tick)."""
        if self.sim_link.arrived(time.monotonic()):
            self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, "Sim link restored")
        if not self.lockstep:
            return
        verdict = self.sim_link.classify(self.inbox)
        if verdict is Frame.REPEAT:
            self.sim_link.resend()                      # sitl re-sent a frame: answer it again, run nothing
        if verdict is not Frame.NEW:
            return
        wait_s = self.pacer.wait_s(self.inbox.time_s, time.monotonic())
        if wait_s > 0.0:
            time.sleep(wait_s)                          # --speed: not due yet (at most a frame period)
        self.clock.advance_to(self.inbox.time_s)
        self.scheduler.tick(self.clock.now())
        self.reply()

    # -- missions ---------------------------------------------------------------
    def _mission_current(self):
        return self.mission_service.mission_current(telemetry.mission_state(self.modes.mode.number, AUTO))

    def _mission_changed(self) -> None:
        if self.modes.mode.number == AUTO:
            v = self.vehicle
            self.modes.set_mode(POSHOLD, v.state, v.nav_ok(), v.position_ok())
            self.gcs.statustext(mavlink.MAV_SEVERITY_WARNING, "Mission replaced: holding position")

    def _mission_set_current(self, seq: int, reset: bool) -> None:
        self.modes.set_current(seq, self.vehicle.state, reset)
        self.gcs.send(self._mission_current())

    # -- what the outside reads ---------------------------------------------------
    def snapshot(self, health: bool = True) -> VehicleSnapshot:
        """The vehicle as telemetry sees it now (links/telemetry.py); the navigation health if ``health``."""
        v, nav, c = self.vehicle, self.vehicle.state, self.control
        origin = v.position_ok()
        nav_health = self.nav_health() if health else None
        named = {"U_DEP": c.u_depth, "U_HDG": c.u_heading, "LOAD": self.scheduler.load,
                 "LAW_H": float(supervisor.LAW_INDEX[c.heading.switch.active]),
                 "LAW_D": float(supervisor.LAW_INDEX[c.depth.switch.active])}
        named.update(self.adaptive.named_values())
        if self.trajectory is not None:
            named.update(self.trajectory.named_values())
        sp = self._setpoints                                 # the set-points flown, for plots (tools/plot.py)
        if sp is not None and self.modes.armed:
            if sp.depth_m is not None:
                named["SP_DEP"] = sp.depth_m
            if sp.heading_rad is not None:
                named["SP_HDG"] = math.degrees(sp.heading_rad) % 360.0
            if sp.depth_m is not None and c.by_pitch is not None:
                named["SP_PIT"] = math.degrees(c.by_pitch.pitch_d_rad)      # depth by pitch: the pitch asked
        number = self.modes.mode.number
        return VehicleSnapshot(
            armed=self.modes.armed, mode_number=number,
            rover_mode_number=self.ship.rover_number(number) if self.ship is not None else None,
            failsafe=bool(self.faults.active), nav=nav,
            lat_lon_deg=v.to_geo(*nav.position_ned_m[:2]) if origin and nav is not None else (0.0, 0.0),
            home_lat_lon_deg=v.to_geo(0.0, 0.0) if origin else None,
            sensor_bits=sys_status_sensor_bits(nav_health) if health else None,
            ekf=ekf_status_report_fields(nav_health, self.nav.config) if health else None,
            load=self.scheduler.load, dropped_packets=self._dropped_packets(),
            received_packets=self.sim.received + self.gcs.link.received,
            commands=tuple(float(x) for x in self._commands), named_values=tuple(named.items()),
            setpoints=sp, target_ne_m=self.modes.mode.target_ne_m(), surfaced_depth_m=self.params["SURF_DEPTH_M"],
            mission_state=telemetry.mission_state(number, AUTO))

    def _dropped_packets(self) -> int:
        return (self.sim.bad_packets + self.gcs.link.bad_packets + self.sim_link.refused_frames
                + self.sim.kernel_drops + self.gcs_intake.drops)

    def commands(self) -> list[float]:
        return [float(c) for c in self._commands]

    def statistics(self) -> dict:
        """The run's figures: scheduler tasks, cycle-time percentiles, link counters."""
        rep = self.scheduler.report()
        cycles = np.array(self.scheduler.cycle_us) if self.scheduler.cycle_us else np.zeros(1)
        rep.update({
            "cycle_median_us": float(np.median(cycles)),
            "cycle_p99_us": float(np.percentile(cycles, 99)),
            "duplicate_frames": self.sim_link.duplicate_frames,
            "refused_frames": self.sim_link.refused_frames,
            "sim_link_timeouts": self.sim_link.timeouts,
            "sim_bad_packets": self.sim.bad_packets,
            "gcs_bad_packets": self.gcs.link.bad_packets,
            "send_errors": self.sim.send_errors + self.gcs.link.send_errors,
            "gcs_refused": self.gcs.refused + self.dispatcher.refused,
            "guided_setpoints_ignored": dict(self.dispatcher.setpoints_ignored),
            "guided_setpoints_accepted": self.modes.modes[GUIDED].stream.accepted,
            "guided_stream_losses": self.modes.modes[GUIDED].stream.losses,
            "pilot_input": dict(self.vehicle.pilot.counts),
            "gcs_handler_errors": self.gcs.handler_errors,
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
            "transponder": self.nav.transponder_counts,
        })
        return rep
