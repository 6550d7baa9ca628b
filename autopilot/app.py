"""The autopilot program: the layers of seed 001 Fig. 5 on a fixed-rate task table.

One cycle, data flowing one way (seed 001 Fig. 6):

    sim link inbox -> navigation (preprocessing + EKF)
                   -> coordination (modes, arming)
                   -> control layer (laws + allocation) -> sim link reply
    ground-station telemetry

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

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from .clock import LockstepClock, MonotonicClock
from .control import layer as control_layer
from .control.allocation import Allocator
from .coordination import modes as modes_module
from .coordination.modes import ModeManager
from .links.gcs import GroundStationLink
from .links.simlink import SensorInbox
from .links.udp import MavlinkUdp
from .navigation import PARAMS as NAV_PARAMS
from .navigation import NavConfig, Navigator
from .navigation.health import sys_status_sensor_bits
from .params import ParamDef, ParamRegistry
from .scheduler import Scheduler, Task

PARAMS = [
    ParamDef("SCHED_LOOP_RATE", 50, 10, 400, "Hz", "main loop rate (lockstep: the sim frame rate)",
             is_int=True, reboot_required=True),
    ParamDef("SIM_LINK_TMO_S", 1.0, 0.05, 30.0, "s", "wall time without sensor frames before the sim link counts as lost"),
]

N_CONTROLS = 16
# Lockstep frames are one period apart (a re-sent frame repeats its time). A frame stamped
# before the last answered one, or this far after it, is not from the plant's clock: refused.
MAX_FRAME_STEP_S = 5.0


def all_param_defs() -> list[ParamDef]:
    """Every parameter the autopilot declares, in a stable order (the MAVLink index)."""
    return [*PARAMS, *modes_module.PARAMS, *control_layer.PARAMS, *NAV_PARAMS]


class Autopilot:
    def __init__(self, params: ParamRegistry, frame, sim: MavlinkUdp, gcs: MavlinkUdp, lockstep: bool = True):
        self.params = params
        self.lockstep = lockstep
        self.clock = LockstepClock() if lockstep else MonotonicClock()
        self.sim = sim
        self.inbox = SensorInbox()
        self.nav = Navigator(NavConfig.from_params(params))
        self.nav_state = None
        self.modes = ModeManager(params)
        self.control = control_layer.ControlLayer(params, Allocator(frame))
        self.gcs = GroundStationLink(gcs, self)
        self._commands = [0.0] * self.control.allocator.count
        self._last_reply: bytes | None = None
        self._last_answered_usec = -1
        self._last_frame_wall = time.monotonic()
        self.sim_link_timeouts = 0
        self.duplicate_frames = 0
        self.refused_frames = 0
        self._sim_link_lost = False
        loop_hz = params["SCHED_LOOP_RATE"]
        self.scheduler = Scheduler(loop_hz, [
            Task("navigation", self._navigate, loop_hz, 2000),
            Task("coordination", self._coordinate, loop_hz, 300),
            Task("control", self._control, loop_hz, 500),
            Task("telemetry", self.gcs.send_streams, loop_hz, 2000),
        ], timer_us=lambda: time.perf_counter() * 1e6)
        self.scheduler.on_error = self._task_error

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
            nav.update_gps(ib.gps_lat_deg, ib.gps_lon_deg, ib.gps_h_std_m)
        ib.clear_new()
        self.nav_state = nav.state if nav.initialised else None

    def nav_ok(self) -> bool:
        return self.nav_state is not None and self.nav.health.good_to_control

    def _coordinate(self, now_s: float) -> None:
        for event in self.modes.events:
            self.gcs.statustext(mavlink.MAV_SEVERITY_INFO, event)
        self.modes.events.clear()

    def _control(self, now_s: float) -> None:
        if not self.modes.armed or self.nav_state is None:
            self._commands = [0.0] * self.control.allocator.count
            self.control.reset()
            return
        setpoints = self.modes.run(self.nav_state)
        self._commands = self.control.update(setpoints, self.nav_state, self.scheduler.period_s)

    def _reply(self, time_usec: int) -> None:
        controls = [0.0] * N_CONTROLS
        controls[: len(self._commands)] = [float(c) for c in self._commands]
        mode_flags = mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.modes.armed else 0
        self._last_reply = self.sim.send(self.sim.mav.hil_actuator_controls_encode(time_usec, controls, mode_flags, 0))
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
            self.clock.advance_to(self.inbox.time_s)
            self.scheduler.tick(self.clock.now())
            self._reply(self.inbox.frame_time_usec)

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
        })
        return rep

    # -- facts for the GCS link -------------------------------------------
    def load(self) -> float:
        return self.scheduler.load

    def dropped_packets(self) -> int:
        return self.sim.bad_packets + self.gcs.link.bad_packets + self.refused_frames

    def commands(self) -> list[float]:
        return [float(c) for c in self._commands]

    def throttle_pct(self) -> float:
        return 100.0 * max((abs(c) for c in self._commands), default=0.0)

    def lat_lon_deg(self) -> tuple[float, float]:
        if self.nav.origin is None:
            return 0.0, 0.0
        n, e, _ = self.nav_state.position_ned_m
        lat, lon, _ = self.nav.ned_to_geodetic(n, e)
        return lat, lon

    def sensor_bits(self) -> tuple[int, int, int]:
        return sys_status_sensor_bits(self.nav.health)

    def named_values(self) -> dict[str, float]:
        w = self.control.wrench
        return {"U_DEP": float(w[2]), "U_HDG": float(w[5]), "LOAD": self.scheduler.load}

    def command(self, command: int, p: tuple) -> int:
        """Run one MAV_CMD; returns the MAV_RESULT for its COMMAND_ACK."""
        if command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] == 1.0:
                ok, why = self.modes.arm(self.nav_ok())
                if not ok:
                    self.gcs.statustext(mavlink.MAV_SEVERITY_CRITICAL, why)
                    return mavlink.MAV_RESULT_DENIED
                return mavlink.MAV_RESULT_ACCEPTED
            if p[0] == 0.0:
                self.modes.disarm()
                return mavlink.MAV_RESULT_ACCEPTED
            return mavlink.MAV_RESULT_DENIED
        if command == mavlink.MAV_CMD_DO_SET_MODE:
            if not (math.isfinite(p[0]) and math.isfinite(p[1])):
                return mavlink.MAV_RESULT_DENIED            # int(NaN) would raise out of the link loop
            if not (int(p[0]) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
                return mavlink.MAV_RESULT_DENIED
            ok, why = self.modes.set_mode(int(p[1]), self.nav_state, self.nav_ok())
            if not ok:
                self.gcs.statustext(mavlink.MAV_SEVERITY_WARNING, why)
                return mavlink.MAV_RESULT_DENIED
            return mavlink.MAV_RESULT_ACCEPTED
        return mavlink.MAV_RESULT_UNSUPPORTED

    # -- the shell loop ---------------------------------------------------
    def _service_links(self) -> None:
        now = self.clock.now()
        for msg in self.gcs.link.receive():
            self.gcs.handle(msg, now)
        for msg in self.sim.receive():
            if self.inbox.take(msg):
                self.on_frame()

    def run(self, stop=lambda: False) -> None:
        """Serve both links until ``stop()`` is true."""
        period = self.scheduler.period_s
        next_tick = time.monotonic()
        last_hello = 0.0
        last_idle_heartbeat = 0.0
        socks = [self.sim.sock, self.gcs.link.sock]
        while not stop():
            now_wall = time.monotonic()
            if now_wall - last_hello >= 1.0:
                # The sim link's heartbeat tells sitl where we are.
                last_hello = now_wall
                self.sim.send(self.sim.mav.heartbeat_encode(mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_GENERIC,
                                                            0, 0, mavlink.MAV_STATE_ACTIVE))
            if self.lockstep:
                timeout = 0.25
            else:
                timeout = max(0.0, next_tick - now_wall)
            ready, _, _ = select.select(socks, [], [], timeout)
            if ready:
                self._service_links()
            silent_s = now_wall - self._last_frame_wall
            if self.inbox.frames and silent_s > self.params["SIM_LINK_TMO_S"] and not self._sim_link_lost:
                self._sim_link_lost = True
                self.sim_link_timeouts += 1
                self.gcs.statustext(mavlink.MAV_SEVERITY_CRITICAL, "Sim link lost")
            if self.lockstep:
                # With no frames the clock stands still: keep the heartbeat going on the wall clock.
                if silent_s > 1.0 and now_wall - last_idle_heartbeat >= 1.0:
                    last_idle_heartbeat = now_wall
                    self.gcs.send_heartbeat()
                continue
            if time.monotonic() >= next_tick:
                next_tick += period
                if next_tick < time.monotonic():
                    next_tick = time.monotonic() + period
                self.clock.advance_to(self.clock.now())
                self.scheduler.tick(self.clock.now())
                if self.inbox.frame_time_usec >= 0:
                    self._reply(self.inbox.frame_time_usec)
