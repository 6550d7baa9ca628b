"""The same code in one process: the fair peer of the two-process lockstep loop.

sitl's server (plant, sea, thrusters, sensors: ``SimServer.advance`` and its
sensor suite) and the autopilot (the real ``Autopilot`` object: its scheduler
runs navigation, coordination with the fault monitor, the adaptive layer,
control, services and telemetry at their rates) step in turn in one Python
process. Nothing crosses a socket and no sim-link message is encoded or
parsed: the sensor frame goes straight into the autopilot's inbox in the
sim link's units, and the commands straight back. What the two-process loop
costs over this is the wire: ``wire_ratio`` in ``auv bench loop``.

Ground-station telemetry is still encoded (the telemetry task is part of the
autopilot's cycle) but sent nowhere.
"""

from __future__ import annotations

import math
import time

from autopilot.app import Autopilot, all_param_defs
from autopilot.cli import FRAME_DIR, PARAMS_DIR
from autopilot.control.allocation import load_frame
from autopilot.coordination.modes import ALT_HOLD
from autopilot.links.udp import MavlinkUdp
from autopilot.params import ParamRegistry, load_yaml_defaults
from sitl.dynamics import Plant, initial_state
from sitl.environment import Environment
from sitl.server import SimServer
from sitl.vehicle import load_vehicle


class InProcessLoop:
    """sitl and the autopilot stepped in one process, frame by frame (50 Hz, physics 100 Hz)."""

    def __init__(self, vehicle: str = "arctic", seed: int = 0, params: dict | None = None,
                 start_depth_m: float = 0.0, heading_deg: float = 0.0):
        env = Environment()
        x0 = initial_state((0.0, 0.0, start_depth_m), (0.0, 0.0, math.radians(heading_deg)))
        self.sim = SimServer(Plant(load_vehicle(vehicle, env), env), x0, ("127.0.0.1", 0), seed=seed,
                             log=lambda text: None)
        registry = ParamRegistry(all_param_defs())
        load_yaml_defaults(registry, PARAMS_DIR / "autopilot.yaml")
        registry.set_defaults({k: str(v) for k, v in (params or {}).items()}, "bench")
        vehicle_file = FRAME_DIR / f"{vehicle}.yaml"          # the autopilot's own description, as on board
        # Sockets the autopilot's constructor wants; no peers, so nothing is ever sent.
        self.autopilot = Autopilot(registry, load_frame(vehicle_file), MavlinkUdp(("127.0.0.1", 0), []),
                                   MavlinkUdp(("127.0.0.1", 0), []), lockstep=True, vehicle_file=vehicle_file)
        self.frames = 0

    def sample(self):
        """This frame's sensor samples (sitl.sensors.SensorFrame)."""
        srv = self.sim
        return srv.sensors.sample(srv.time_us / 1e6, srv.x, srv._nu_dot)

    def _deliver(self, f=None) -> None:
        """This frame's sensor samples into the autopilot's inbox, as SensorInbox.take would store them."""
        srv, ib = self.sim, self.autopilot.inbox
        f = self.sample() if f is None else f
        ib.frame_time_usec, ib.time_s = srv.time_us, srv.time_us / 1e6
        if f.accel_m_s2 is not None or f.gyro_rad_s is not None:
            ib.accel_m_s2 = tuple(f.accel_m_s2 if f.accel_m_s2 is not None else ib.accel_m_s2)
            ib.gyro_rad_s = tuple(f.gyro_rad_s if f.gyro_rad_s is not None else ib.gyro_rad_s)
            ib.new_imu = True
        if f.mag_gauss is not None:
            ib.mag_gauss, ib.new_mag = tuple(f.mag_gauss), True
        if f.abs_pressure_hpa is not None:
            ib.abs_pressure_pa, ib.temperature_c, ib.new_pressure = f.abs_pressure_hpa * 100.0, f.temperature_c, True
        if f.dvl_new:
            ib.dvl_velocity_m_s = tuple(f.dvl_velocity_m_s)
            ib.dvl_variance_m2_s2 = f.dvl_variance_m2_s2
            ib.dvl_bottom_lock = f.dvl_bottom_lock and math.isfinite(f.dvl_velocity_m_s[0])
            ib.altitude_m, ib.new_dvl, ib.new_range = f.altitude_m, True, True
            if f.dvl_too_close:                   # the wire's DISTANCE_SENSOR gives min_distance then
                ib.altitude_m = srv.sensors.dvl_min_altitude_m
        if f.gps_new:
            msg = srv._gps_message(f)
            ib.gps_fix = msg.fix_type >= 3
            ib.gps_lat_deg, ib.gps_lon_deg = msg.lat * 1e-7, msg.lon * 1e-7
            ib.gps_h_std_m = msg.eph / 100.0 if msg.eph != 65535 else math.nan
            ib.new_gps = True
        ib.frames += 1

    def step(self) -> None:
        """One frame: sensors -> the autopilot's cycle -> commands -> two physics steps."""
        ap = self.autopilot
        self._deliver()
        ap.clock.advance_to(ap.inbox.time_s)
        ap.scheduler.tick(ap.clock.now())
        self.sim.commands = ap.commands()
        self.sim.advance()
        self.frames += 1

    def hold(self, depth_m: float, heading_deg: float, settle_frames: int = 5000) -> bool:
        """Arm and enter ALT_HOLD as soon as navigation allows (as the rig's ground station does)."""
        ap = self.autopilot
        ap.params.set("DH_DEPTH_M", depth_m)
        ap.params.set("DH_HEADING_DEG", heading_deg)
        for _ in range(settle_frames):
            self.step()
            if ap.nav_ok() and ap.modes.arm(True)[0] and ap.modes.set_mode(ALT_HOLD, ap.nav_state, True)[0]:
                return True
        return False

    @property
    def depth_m(self) -> float:
        return float(self.sim.x[2])


def run(duration_s: float) -> dict:
    """Fly ALT_HOLD (5 m, heading 90 deg) for ``duration_s`` simulated seconds; time the frames."""
    loop = InProcessLoop()
    if not loop.hold(5.0, 90.0):
        raise RuntimeError("in-process loop: navigation never allowed arming")
    frames = int(round(duration_s * 50.0))
    t0 = time.perf_counter()
    for _ in range(frames):
        loop.step()
    wall = time.perf_counter() - t0
    return {"frames_per_s": frames / wall, "realtime_factor": duration_s / wall, "final_depth_m": loop.depth_m,
            "task_errors": sum(t["errors"] for t in loop.autopilot.scheduler.report()["tasks"].values())}


def cpu_s() -> float:
    """This process's CPU seconds: unlike the wall clock, not inflated by the time other
    programs hold the CPU (the stage table is measured on a shared machine)."""
    return time.process_time()


class _Timer:
    """CPU seconds spent in named stages; ``wrap`` times an object's method in place (bench only)."""

    def __init__(self):
        self.s: dict[str, float] = {}

    def add(self, stage: str, seconds: float) -> None:
        self.s[stage] = self.s.get(stage, 0.0) + seconds

    def wrap(self, obj, method: str, stage: str) -> None:
        inner = getattr(obj, method)

        def timed(*args, **kwargs):
            t0 = cpu_s()
            try:
                return inner(*args, **kwargs)
            finally:
                self.add(stage, cpu_s() - t0)

        setattr(obj, method, timed)


def _both_codecs(timer: _Timer, codec, stage: str, call) -> object:
    """Time ``call()`` through simwire's codec and through pymavlink's path (the reference), same input,
    in alternating order (whichever goes second finds the caches warm)."""
    out = None
    timer.turn = not getattr(timer, "turn", False)
    order = ((False, ""), (True, " [pymavlink]"))
    for reference, label in order if timer.turn else order[::-1]:
        codec.reference = reference
        t0 = cpu_s()
        out = call()
        timer.add(stage + label, cpu_s() - t0)
    codec.reference = False
    return out


def stages(frames: int = 1500) -> dict:
    """Where a frame's time goes, CPU us per frame (mean over ``frames`` of ALT_HOLD after arming), in one
    process: sitl's sensors and plant, both sides' sim-link encode and decode (simwire and pymavlink on
    the same messages), the EKF, the fault monitor, the adaptive layer, control, the scheduler's own cost."""
    loop = InProcessLoop()
    if not loop.hold(5.0, 90.0):
        raise RuntimeError("in-process loop: navigation never allowed arming")
    ap, srv = loop.autopilot, loop.sim
    timer = _Timer()
    ekf = ap.nav.ekf
    fast, reference = ekf.predict, ekf.predict_reference
    calls = {"": 0, " [reference]": 0}

    def alternating_predict(*args):
        """Every other prediction through the untouched reference (bit-equal: the flight is unchanged)."""
        label = "" if calls[""] <= calls[" [reference]"] else " [reference]"
        calls[label] += 1
        t0 = cpu_s()
        (fast if label == "" else reference)(*args)
        timer.add("autopilot: EKF predict" + label, cpu_s() - t0)

    ekf.predict = alternating_predict
    timer.wrap(ap.nav.ekf, "fuse_scalar", "autopilot: EKF updates")
    timer.wrap(ap.nav.ekf, "fuse", "autopilot: EKF updates")
    timer.wrap(ap.faults, "update", "autopilot: fault monitor")
    sitl_codec, ap_codec = srv.sim.wire, ap.sim.wire
    for t in ap.scheduler.tasks:
        t.runs, t.total_us = 0, 0.0
        timer.wrap(t, "run", f"task {t.name}")
    tick_s = 0.0
    for _ in range(frames):
        t0 = cpu_s()
        f = loop.sample()
        timer.add("sitl: sensors", cpu_s() - t0)
        datagram = _both_codecs(timer, sitl_codec, "sitl: encode frame", lambda f=f: srv._encode_frame(f))
        _both_codecs(timer, ap_codec, "autopilot: decode frame",
                     lambda d=datagram: [ap.inbox.take(m) for m in ap.sim.parse(d, srv.sim.address)])
        loop._deliver(f)                                  # the same samples, as the inbox holds them
        ap.clock.advance_to(ap.inbox.time_s)
        t0 = cpu_s()
        ap.scheduler.tick(ap.clock.now())
        tick_s += cpu_s() - t0
        srv.commands = ap.commands()
        controls = ([float(c) for c in srv.commands] + [0.0] * 16)[:16]
        reply = _both_codecs(timer, ap_codec, "autopilot: encode reply",
                             lambda c=controls: ap_codec.encode("HIL_ACTUATOR_CONTROLS", srv.time_us, c, 128, 0))
        _both_codecs(timer, sitl_codec, "sitl: decode reply", lambda r=reply: sitl_codec.parse(r))
        t0 = cpu_s()
        srv.advance()
        timer.add("sitl: plant (sea, thrusters, RK4 x2)", cpu_s() - t0)
    us = {k: 1e6 * v / frames for k, v in timer.s.items()}
    for label, n in calls.items():          # each path's cost per call, times the calls of a frame
        us["autopilot: EKF predict" + label] *= sum(calls.values()) / max(1, n)
    tasks = {t.name: us.pop(f"task {t.name}") for t in ap.scheduler.tasks}
    predict_as_run = 1e6 * (timer.s["autopilot: EKF predict"] + timer.s["autopilot: EKF predict [reference]"]) / frames
    us["autopilot: navigation task, besides the EKF"] = (tasks["navigation"] - predict_as_run
                                                         - us.get("autopilot: EKF updates", 0.0))
    us["autopilot: coordination task, besides the fault monitor"] = (tasks["coordination"]
                                                                     - us["autopilot: fault monitor"])
    for name in ("adaptive", "control", "services", "telemetry"):
        us[f"autopilot: {name} task"] = tasks[name]
    us["autopilot: scheduler (tick less its tasks)"] = 1e6 * tick_s / frames - sum(tasks.values())
    adaptive = next(t for t in ap.scheduler.tasks if t.name == "adaptive")
    return {"frames": frames, "us_per_frame": us, "clock": "process CPU time",
            "adaptive_run_us": tasks["adaptive"] * frames / max(1, adaptive.runs)}
