"""The sim link server: the plant behind a MAVLink 2 UDP socket.

Lockstep (default): sitl is the clock. For each frame it sends the sensor
messages stamped with simulated time, waits for the HIL_ACTUATOR_CONTROLS
that answers that frame (same time_usec), then integrates the plant up to
the next frame. A reply that does not come within ``timeout_s`` of wall time
is counted and the frame is sent again, so a lost datagram costs a timeout,
never a hang. Real time: frames go out on the wall clock and the latest
actuator commands received are applied.

Ground truth (HIL_STATE_QUATERNION, and the true height above the seabed under
the vehicle as NAMED_VALUE_FLOAT "SIM_HGT_M") goes only to the monitor outputs
(tests, logs, a GCS), never to the autopilot, so the autopilot cannot use it.

The monitor socket also serves sitl's SIM_* parameters (sitl.params) with
the MAVLink parameter protocol: PARAM_REQUEST_LIST, PARAM_REQUEST_READ and
PARAM_SET, each answered with PARAM_VALUE (REAL32); a refused set is
answered with the unchanged value and a STATUSTEXT. Every change, whether
set over MAVLink or by the fault schedule, is logged to stderr and sent as
a STATUSTEXT on the monitor link.

Per frame the sim link carries one datagram: [under an ice canopy, the
upward sonar's DISTANCE_SENSOR and the transponder's LANDING_TARGET when
delivered (sitl/ice.py)][ODOMETRY + DISTANCE_SENSOR when a DVL sample is
delivered][HIL_GPS when a GPS sample is delivered] HIL_SENSOR (always, last:
it closes the frame), whose fields_updated has the bits of the sensors with a
new sample this frame only.
"""

from __future__ import annotations

import math
import select
import socket
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

import simwire

from .bathymetry import GridBottom, SlopedBottom
from .dynamics import Plant, quat_to_euler, settle
from .geodesy import Geodesy
from .ice import UnderIce
from .params import AXES, SENSOR_PREFIX, FaultEvent, SimParamError, SimParams, param_defs
from .sea import CurrentSettings, Sea
from .sensors import SensorSuite
from .thrusters import ThrusterBank

SITL_COMPONENT_ID = mavlink.MAV_COMP_ID_IMU      # 200: "the sensors"
# The monitor's turn: once a frame, and every MONITOR_TURN_S of wall time while a frame waits for the autopilot.
MONITOR_TURN_S = 0.02
MONITOR_RX_PER_TURN = 32       # monitor datagrams handled per turn; the rest wait in the socket
PARAM_LIST_PER_TURN = 10       # PARAM_VALUEs of a list request sent per turn
MONITOR_WIRE_MESSAGES = ("HIL_STATE_QUATERNION",)   # ground truth, 10 Hz: through simwire's codec too


@dataclass
class ServerStats:
    frames: int = 0
    lockstep_timeouts: int = 0
    bad_packets: int = 0
    send_errors: int = 0
    stale_replies: int = 0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    extra: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        d = {k: v for k, v in self.__dict__.items() if k != "extra"}
        d.update(self.extra)
        return d


class UdpPeerSocket:
    """One bound UDP socket, a MAVLink codec, and the peers it sends to."""

    def __init__(self, bind: tuple[str, int], peers: list[tuple[str, int]] = (), learn_peers: bool = True,
                 max_learned: int = 16, wire_messages=simwire.SIM_LINK_MESSAGES, reference_codec: bool = False):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind(bind)
        self.sock.setblocking(False)
        self.peers = list(peers)
        self.learn_peers = learn_peers
        self.max_peers = len(self.peers) + max_learned      # bounded: a flood from many ports adds no sends
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=SITL_COMPONENT_ID)
        self.mav.robust_parsing = True
        # wire_messages: encoded and decoded by simwire's codec, pymavlink's bytes at a fraction of its cost
        self.wire = simwire.Codec(self.mav, mavlink, wire_messages, reference=reference_codec)
        self.bad_packets = 0
        self.send_errors = 0          # datagrams a peer could not take (it went away)

    @property
    def address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def send(self, msg) -> bytes:
        data = msg.pack(self.mav)
        self.send_bytes(data)
        return data

    def send_bytes(self, data: bytes) -> None:
        for peer in self.peers:
            try:
                self.sock.sendto(data, peer)
            except OSError:                # a peer that went away must not stop the plant: count it, go on
                self.send_errors += 1

    def receive(self, max_datagrams: int | None = None) -> list:
        """Messages from the waiting datagrams, at most ``max_datagrams`` of them (the rest wait)."""
        out = []
        self.datagrams_read = 0
        while max_datagrams is None or self.datagrams_read < max_datagrams:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:
                return out                # e.g. ICMP port unreachable reported on a later call
            self.datagrams_read += 1
            if self.learn_peers and addr not in self.peers and len(self.peers) < self.max_peers:
                self.peers.append(addr)
            # A frame never spans datagrams: start each afresh, so a truncated one cannot eat the next.
            msgs = self.wire.parse(data)
            for m in msgs:
                if m.get_type() == "BAD_DATA":
                    self.bad_packets += 1
                else:
                    out.append(m)
        return out


HIL_ACC = 0x7
HIL_GYRO = 0x7 << 3
HIL_MAG = 0x7 << 6
HIL_ABS_PRESSURE = 1 << 9
HIL_TEMPERATURE = 1 << 12


class SimServer:
    def __init__(
        self,
        plant: Plant,
        x0,
        sim_bind: tuple[str, int],
        monitor_peers: list[tuple[str, int]] = (),
        frame_rate_hz: float = 50.0,
        physics_rate_hz: float = 100.0,
        lockstep: bool = True,
        duration_s: float | None = None,
        timeout_s: float = 0.5,
        truth_rate_hz: float = 10.0,
        seed: int = 0,
        current: CurrentSettings | None = None,
        faults: list[FaultEvent] = (),
        log=None,
        settle_s: float = 60.0,
        hold_at_s: float | None = None,
        reference_codec: bool = False,
    ):
        substeps = physics_rate_hz / frame_rate_hz
        if substeps < 1 or abs(substeps - round(substeps)) > 1e-9:
            raise ValueError(f"physics rate {physics_rate_hz} Hz must be a whole multiple "
                             f"of the frame rate {frame_rate_hz} Hz")
        self.plant = plant
        self.x = plant.constrain(x0)
        self.dt_s = 1.0 / physics_rate_hz
        self.thrusters = ThrusterBank(plant.vehicle, self.dt_s)
        self.sensors = SensorSuite(plant.vehicle.sensors, plant.env, seed)
        if current is None:
            current = CurrentSettings(base_ned_m_s=tuple(float(c) for c in plant.env.current_ned_m_s))
        self.sea = Sea(current, self.sensors.sea_seed)
        self.plant.set_current(self.sea.current)
        self.x = settle(plant, self.x, settle_s)       # adrift at its draft, not dropped in at rest
        # reference_codec: pymavlink's encoder and parser instead of simwire's (the same bytes; for tests)
        self.sim = UdpPeerSocket(sim_bind, reference_codec=reference_codec)
        self.monitor = UdpPeerSocket(("127.0.0.1", 0), monitor_peers, learn_peers=True,
                                     wire_messages=MONITOR_WIRE_MESSAGES, reference_codec=reference_codec)
        self.frame_us = int(round(1e6 / frame_rate_hz))
        self.substeps = int(round(substeps))
        self.lockstep = lockstep
        self.speed = math.inf               # lockstep paced at this many times real time (--speed)
        self._pace_origin = None            # (wall s, sim us) the pacing counts from
        self.duration_s = duration_s
        self.timeout_s = timeout_s
        self.truth_every = max(1, int(round(frame_rate_hz / truth_rate_hz)))
        self.commands = [0.0] * 16
        self.tau = [0.0] * 6
        self.external_yaw_nm = 0.0          # SIM_EXT_MZ_NM
        self.disturbance = None             # --disturbance: t_s -> body wrench (sitl/disturbance.py)
        self.time_us = 0
        self.stats = ServerStats()
        self._last_heartbeat_wall = 0.0
        self._log = log or (lambda text: print(text, file=sys.stderr, flush=True))
        self._last = {"accel": [0.0, 0.0, -plant.env.gravity_m_s2], "gyro": [0.0] * 3, "mag": [0.0] * 3,
                      "pressure": plant.env.surface_pressure_pa / 100.0}
        self.params = SimParams(param_defs(isinstance(plant.env.bottom, GridBottom)))
        self._init_params(current)
        self.params.on_change = self._param_changed
        self.faults = sorted(faults, key=lambda e: e.time_s)
        self._next_fault = 0
        self.param_changes = 0
        self._last_gps = None
        # The monitor link (ground truth out, SIM_* parameters in) is served after the sim link and
        # within a per-frame budget, so no flood on it delays a physics step.
        self._monitor_left = MONITOR_RX_PER_TURN
        self._monitor_turn_wall = 0.0
        self._param_list: list[str] = []      # PARAM_VALUEs of a list request still to send, paced per turn
        self.stats.extra["monitor_deferred"] = 0
        self.stats.extra["param_lists_coalesced"] = 0
        self.geodesy = Geodesy(plant.env.origin_lat_deg, plant.env.origin_lon_deg)   # WGS-84 (sitl/geodesy.py)
        # Lockstep holds (MAV_CMD_DO_PAUSE_CONTINUE on the monitor link): the frame time to stop at.
        self.hold_at_us: int | None = None if hold_at_s is None else int(round(hold_at_s * 1e6))
        self._last_datagram: bytes | None = None
        self._held = False
        self.plant_draw = None              # sitl.perturb.Draw of a --perturb plant, announced on the monitor
        self._sim_socks, self._both_socks = [self.sim.sock], [self.sim.sock, self.monitor.sock]
        ice = plant.env.ice                 # under the ice (sitl/ice.py): the sonar, the transponder, contacts
        self.under_ice = None if ice is None else UnderIce(ice, 0.5 * plant.vehicle.height_m, seed)

    # -- parameters and faults -------------------------------------------
    def _init_params(self, c: CurrentSettings) -> None:
        v = self.params.values
        v["SIM_CUR_N"], v["SIM_CUR_E"], v["SIM_CUR_D"] = (float(a) for a in c.base_ned_m_s)
        v["SIM_CUR_STEP_T"] = float(c.step_time_s)
        v["SIM_CUR_STP_N"], v["SIM_CUR_STP_E"], v["SIM_CUR_STP_D"] = (float(a) for a in c.step_ned_m_s)
        v["SIM_CUR_GM_SPD"] = float(c.gm_speed_sigma_m_s)
        v["SIM_CUR_GM_DIR"] = math.degrees(c.gm_direction_sigma_rad)
        v["SIM_CUR_GM_TAU"] = float(c.gm_time_constant_s)
        v["SIM_CUR_TB_H"], v["SIM_CUR_TB_V"] = float(c.turb_h_sigma_m_s), float(c.turb_v_sigma_m_s)
        v["SIM_CUR_TB_TAU"] = float(c.turb_time_constant_s)
        env = self.plant.env
        v["SIM_FLOOR_M"] = float(env.seafloor_depth_m)
        if isinstance(env.bottom, SlopedBottom):
            b = env.bottom
            v["SIM_FLOOR_SLP"], v["SIM_FLOOR_SDIR"] = 100.0 * b.slope, b.slope_dir_deg
            v["SIM_FLOOR_RIP_A"], v["SIM_FLOOR_RIP_L"], v["SIM_FLOOR_RDIR"] = (b.ripple_m, b.wavelength_m,
                                                                              b.ripple_dir_deg)
        for i, a in enumerate(self.thrusters.actuators[:8]):
            v[f"SIM_THR{i + 1}_EFF"] = a.fault_efficiency

    def _param_changed(self, name: str, old: float, new: float, source: str) -> None:
        self.apply_param(name, new)
        self.param_changes += 1
        text = f"{name} {old:g} -> {new:g} at {self.time_us / 1e6:.2f} s ({source})"
        self._log(f"auv-sitl: {text}")
        self._statustext(text, mavlink.MAV_SEVERITY_NOTICE)

    def apply_param(self, name: str, value: float) -> None:
        """Make a SIM_* value take effect on the sensors, thrusters or sea."""
        parts = name.split("_")                      # SIM, PREFIX, FIELD
        prefix, fld = parts[1], "_".join(parts[2:])
        if prefix in SENSOR_PREFIX:
            ch = self.sensors.channels[SENSOR_PREFIX[prefix]]
            if fld == "DROP":
                ch.dropout = value >= 0.5
            elif fld == "STUCK":
                ch.stuck = value >= 0.5
            elif fld == "NOISE":
                ch.noise_scale = value
            elif fld == "BIAS":
                ch.bias_step = [value]
            elif fld.startswith("BIAS"):
                ch.bias_step[AXES[prefix].index(fld[-1])] = value
        elif prefix.startswith("THR"):
            i = int(prefix[3:]) - 1
            if i < self.thrusters.count:
                self.thrusters.set_fault_efficiency(i, value)
        elif prefix == "CUR":
            v = self.params.values
            s = self.sea.settings
            s.base_ned_m_s = (v["SIM_CUR_N"], v["SIM_CUR_E"], v["SIM_CUR_D"])
            s.step_time_s = v["SIM_CUR_STEP_T"]
            s.step_ned_m_s = (v["SIM_CUR_STP_N"], v["SIM_CUR_STP_E"], v["SIM_CUR_STP_D"])
            s.gm_speed_sigma_m_s = v["SIM_CUR_GM_SPD"]
            s.gm_direction_sigma_rad = math.radians(v["SIM_CUR_GM_DIR"])
            s.gm_time_constant_s = v["SIM_CUR_GM_TAU"]
            s.turb_h_sigma_m_s, s.turb_v_sigma_m_s = v["SIM_CUR_TB_H"], v["SIM_CUR_TB_V"]
            s.turb_time_constant_s = v["SIM_CUR_TB_TAU"]
        elif prefix == "FLOOR":
            env = self.plant.env
            if fld == "M":
                env.seafloor_depth_m = value
            else:                                            # the shape's figures (not offered with a grid)
                v = self.params.values
                env.bottom = SlopedBottom(v["SIM_FLOOR_SLP"] / 100.0, v["SIM_FLOOR_SDIR"], v["SIM_FLOOR_RIP_A"],
                                          v["SIM_FLOOR_RIP_L"], v["SIM_FLOOR_RDIR"])
        elif prefix == "EXT":
            self.external_yaw_nm = value

    def _apply_due_faults(self) -> None:
        t = self.time_us / 1e6
        while self._next_fault < len(self.faults) and self.faults[self._next_fault].time_s <= t + 1e-9:
            e = self.faults[self._next_fault]
            self._next_fault += 1
            self.params.set(e.param, e.value, source="fault schedule")

    def _param_value(self, name: str):
        return self.monitor.mav.param_value_encode(
            name.encode(), self.params.get(name), mavlink.MAV_PARAM_TYPE_REAL32, len(self.params),
            self.params.index(name))

    def _statustext(self, text: str, severity: int) -> None:
        self.monitor.send(self.monitor.mav.statustext_encode(severity, text[:50].encode()))

    def _for_me(self, m) -> bool:
        return m.target_system in (0, 1) and m.target_component in (0, SITL_COMPONENT_ID)

    def _handle_monitor(self, m) -> None:
        kind = m.get_type()
        if kind == "PARAM_REQUEST_LIST" and self._for_me(m):
            if self._param_list:                      # one list at a time: a repeat joins the one being sent
                self.stats.extra["param_lists_coalesced"] += 1
            else:
                self._param_list = [d.name for d in self.params.defs]
        elif kind == "PARAM_REQUEST_READ" and self._for_me(m):
            name = _param_id(m.param_id)
            if m.param_index >= 0:
                if m.param_index < len(self.params):
                    self.monitor.send(self._param_value(self.params.name_at(m.param_index)))
            elif name in self.params:
                self.monitor.send(self._param_value(name))
        elif kind == "COMMAND_LONG" and self._for_me(m) and m.command == mavlink.MAV_CMD_DO_PAUSE_CONTINUE:
            self._pause_command(m)
        elif kind == "PARAM_SET" and self._for_me(m):
            name = _param_id(m.param_id)
            if name not in self.params:
                self._statustext(f"unknown parameter {name}", mavlink.MAV_SEVERITY_WARNING)
                return
            try:
                self.params.set(name, m.param_value, source="PARAM_SET")
            except SimParamError as exc:
                self._log(f"auv-sitl: refused: {exc}")
                self._statustext(f"refused: {exc}", mavlink.MAV_SEVERITY_WARNING)
            self.monitor.send(self._param_value(name))      # the new value, or the unchanged one

    # -- holds: ground-station actions on simulated time -------------------
    def _pause_command(self, m) -> None:
        """param1 0: hold at simulated time param2 (s), acknowledged (ACCEPTED, result_param2 = the held
        time in ms) once the clock stands there; param1 1: continue, acknowledged at once. While held the
        autopilot sees no new frame, so what a ground station does meanwhile lands on the next one."""
        if m.param1 >= 0.5:
            self.hold_at_us = None
            self._ack_pause()
        elif math.isfinite(m.param2) and m.param2 >= 0 and self.lockstep:
            self.hold_at_us = int(round(m.param2 * 1e3)) * 1000
            if self.time_us >= self.hold_at_us and self._held:
                self._ack_pause()
        else:
            self.monitor.send(self.monitor.mav.command_ack_encode(
                mavlink.MAV_CMD_DO_PAUSE_CONTINUE, mavlink.MAV_RESULT_DENIED, 0, 0, 0, 0))

    def _ack_pause(self) -> None:
        self.monitor.send(self.monitor.mav.command_ack_encode(
            mavlink.MAV_CMD_DO_PAUSE_CONTINUE, mavlink.MAV_RESULT_ACCEPTED, 0, self.time_us // 1000, 0, 0))

    def _hold(self) -> None:
        """Stand still at this frame until released. The last frame goes out again every 0.2 s (the
        autopilot answers a repeat without running a cycle) so its sim link does not count as lost."""
        self._held = True
        self._ack_pause()
        last_keepalive = time.monotonic()
        while self.hold_at_us is not None and self.time_us >= self.hold_at_us:
            self._wait(0.1)
            self.sim.receive()                       # answers to the repeats: the commands are unchanged
            self._serve_monitor()                    # within the monitor's per-turn budget, as in flight
            now = time.monotonic()
            self._heartbeat(now)
            if now - last_keepalive >= 0.2 and self._last_datagram is not None:
                last_keepalive = now
                self.sim.send_bytes(self._last_datagram)
        self._held = False

    # -- messages ---------------------------------------------------------
    def _nu_dot(self) -> list[float]:
        return self.plant.derivative(self.x, self.tau)[7:13]

    def _send_sensors(self) -> bytes:
        """Send this frame's sensor messages as one datagram, HIL_SENSOR last (it
        closes the frame for the autopilot); return it so a timeout can resend it."""
        f = self.sensors.sample(self.time_us / 1e6, self.x, self._nu_dot)
        datagram = self._encode_frame(f)
        if self.under_ice is not None:                            # HIL_SENSOR stays last
            datagram = self.under_ice.messages(self.time_us, self.x, self.sim.wire.encode) + datagram
        self.sim.send_bytes(datagram)
        return datagram

    def _encode_frame(self, f) -> bytes:
        """The datagram of one frame's sensor samples ``f`` (sitl.sensors.SensorFrame)."""
        enc = self.sim.wire.encode
        nan = float("nan")
        parts = []
        if f.dvl_new:
            v = f.dvl_velocity_m_s
            vel_cov = [f.dvl_variance_m2_s2] + [nan] * 20
            parts.append(enc(
                "ODOMETRY", self.time_us, mavlink.MAV_FRAME_LOCAL_FRD, mavlink.MAV_FRAME_BODY_FRD,
                nan, nan, nan, [nan] * 4, v[0], v[1], v[2], nan, nan, nan,
                [nan] * 21, vel_cov, 0, mavlink.MAV_ESTIMATOR_TYPE_UNKNOWN,
                25 * f.dvl_beams_locked if f.dvl_bottom_lock else 0))     # quality: 25 per locked beam
            # The mean vertical range of the locked beams; none locked: beyond the range the altitude is
            # unknown (UINT16_MAX, MAVLink's "unknown"); closer than the minimum, at most min_distance.
            if math.isfinite(f.altitude_m):
                alt_cm = int(min(max(f.altitude_m, 0.0) * 100, 65534))
            elif f.dvl_too_close:
                alt_cm = int(self.sensors.dvl_min_altitude_m * 100)
            else:
                alt_cm = 65535
            parts.append(enc(
                "DISTANCE_SENSOR", self.time_us // 1000, int(self.sensors.dvl_min_altitude_m * 100),
                int(self.sensors.dvl_max_altitude_m * 100), alt_cm,
                mavlink.MAV_DISTANCE_SENSOR_ULTRASOUND, 0, mavlink.MAV_SENSOR_ROTATION_PITCH_270, 255))
        if f.gps_new:
            parts.append(enc("HIL_GPS", *self._gps_fields(f)))
        bits = 0
        last = self._last
        if f.accel_m_s2 is not None:
            last["accel"] = f.accel_m_s2
            bits |= HIL_ACC
        if f.gyro_rad_s is not None:
            last["gyro"] = f.gyro_rad_s
            bits |= HIL_GYRO
        if f.mag_gauss is not None:
            last["mag"] = f.mag_gauss
            bits |= HIL_MAG
        if f.abs_pressure_hpa is not None:
            last["pressure"] = f.abs_pressure_hpa
            bits |= HIL_ABS_PRESSURE | HIL_TEMPERATURE
        a, g, m = last["accel"], last["gyro"], last["mag"]
        parts.append(enc(
            "HIL_SENSOR", self.time_us, a[0], a[1], a[2], g[0], g[1], g[2], m[0], m[1], m[2],
            last["pressure"], 0.0, nan, f.temperature_c, bits, 0))
        return b"".join(parts)

    def _lat_lon_deg(self, dn_m: float = 0.0, de_m: float = 0.0) -> tuple[float, float]:
        return self.geodesy.lat_lon_deg(self.x[0] + dn_m, self.x[1] + de_m)

    def _gps_message(self, f):
        """HIL_GPS of the frame's GPS sample, as a pymavlink message."""
        return self.sim.mav.hil_gps_encode(*self._gps_fields(f))

    def _gps_fields(self, f) -> tuple:
        """The HIL_GPS fields (hil_gps_encode's arguments) of the frame's GPS sample."""
        err = f.gps_error_ned_m
        if self.sensors.gps.stuck and self._last_gps is not None:
            lat, lon, alt_m, v_ned = self._last_gps              # a stuck receiver repeats its last fix
        else:
            lat, lon = self._lat_lon_deg(err[0], err[1])
            alt_m, v_ned = -(self.x[2] + err[2]), self._velocity_ned()
            self._last_gps = (lat, lon, alt_m, v_ned)
        fix = f.gps_fix
        return (
            self.time_us, 3 if fix else 0, int(lat * 1e7), int(lon * 1e7), int(alt_m * 1000),
            int(min(f.gps_h_std_m * 100, 65534)) if fix else 65535,
            int(min(f.gps_v_std_m * 100, 65534)) if fix else 65535, 65535,
            int(v_ned[0] * 100), int(v_ned[1] * 100), int(v_ned[2] * 100), 65535,
            10 if fix else 0, 0, 0)

    def _velocity_ned(self) -> list[float]:
        d = self.plant.derivative(self.x, self.tau)
        return d[0:3]

    def _send_truth(self) -> None:
        lat, lon = self._lat_lon_deg()
        v_ned = self._velocity_ned()
        q = self.x[3:7]
        w = self.x[10:13]

        def i16(v):
            return int(max(-32767, min(32767, round(v))))

        self.monitor.send_bytes(self.monitor.wire.encode(
            "HIL_STATE_QUATERNION", self.time_us, [float(c) for c in q], w[0], w[1], w[2],
            int(lat * 1e7), int(lon * 1e7), int(-self.x[2] * 1000),
            i16(v_ned[0] * 100), i16(v_ned[1] * 100), i16(v_ned[2] * 100), 0, 0, 0, 0, 0))
        height_m = self.plant.env.bottom_depth_m(self.x[0], self.x[1]) - self.x[2]
        self.monitor.send(self.monitor.mav.named_value_float_encode(self.time_us // 1000, b"SIM_HGT_M", height_m))
        if self.disturbance is not None:             # the wrench injected now, for a judge of an estimate of it
            wrench = self.disturbance(self.time_us / 1e6)
            for name, k in (("SIM_DST_X", 0), ("SIM_DST_M", 4), ("SIM_DST_N", 5)):
                self.monitor.send(self.monitor.mav.named_value_float_encode(
                    self.time_us // 1000, name.encode(), float(wrench[k])))
        for name, value in self.under_ice.truth(self.x) if self.under_ice is not None else ():
            self.monitor.send(self.monitor.mav.named_value_float_encode(self.time_us // 1000, name, value))

    def _heartbeat(self, now_wall: float) -> None:
        if now_wall - self._last_heartbeat_wall >= 1.0:
            self._last_heartbeat_wall = now_wall
            hb = self.monitor.mav.heartbeat_encode(
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE)
            self.monitor.send(hb)

    def _announce_draw(self) -> None:
        """The --perturb plant into the monitor's log: a STATUSTEXT and one NAMED_VALUE_FLOAT per figure."""
        d = self.plant_draw
        if d is None:
            return
        ms = int(self.time_us // 1000)
        self._statustext(f"plant perturbed: seed {d.seed} scale {d.scale:g}", mavlink.MAV_SEVERITY_INFO)
        for name, value in d.values.items():
            self.monitor.send(self.monitor.mav.named_value_float_encode(ms, name.encode(), float(value)))

    # -- the loop ---------------------------------------------------------
    def _take_reply(self, expect_us: int | None, ready=None) -> bool:
        """Read the sim socket; True when the reply for ``expect_us`` arrived. ``ready``: the sockets
        select found readable (the others are not read: nothing waits there); None reads both."""
        answered = False
        sim_ready = ready is None or self.sim.sock in ready
        for m in self.sim.receive(max_datagrams=64) if sim_ready else ():
            if m.get_type() != "HIL_ACTUATOR_CONTROLS":
                continue
            if expect_us is None or m.time_usec == expect_us:
                controls = list(m.controls)
                if all(math.isfinite(c) for c in controls):
                    self.commands = controls
                else:
                    self.stats.bad_packets += 1           # refuse non-finite commands, keep the last
                answered = True
            else:
                self.stats.stale_replies += 1
        if ready is None or self.monitor.sock in ready:
            self._serve_monitor()
        return answered

    def _serve_monitor(self) -> None:
        """The monitor link's requests, within this turn's budget (the rest waits in the socket)."""
        if self._monitor_left > 0:
            msgs = self.monitor.receive(max_datagrams=self._monitor_left)
            self._monitor_left -= self.monitor.datagrams_read
            for m in msgs:
                self._handle_monitor(m)

    def _monitor_turn(self, now_wall: float, new_frame: bool = False) -> float:
        """A new monitor budget and the next values of a parameter list, once a frame and every
        MONITOR_TURN_S while waiting for the autopilot; returns how long a wait may block before the next."""
        if new_frame or now_wall - self._monitor_turn_wall >= MONITOR_TURN_S:
            if self._monitor_left <= 0:
                self.stats.extra["monitor_deferred"] += 1          # the budget ran out: input waited
            self._monitor_turn_wall = now_wall
            self._monitor_left = MONITOR_RX_PER_TURN
            for name in self._param_list[:PARAM_LIST_PER_TURN]:
                self.monitor.send(self._param_value(name))
            del self._param_list[:PARAM_LIST_PER_TURN]
        if self._monitor_left > 0 and not self._param_list:
            return math.inf
        return max(0.0, self._monitor_turn_wall + MONITOR_TURN_S - now_wall)

    def _wait(self, timeout_s: float) -> list:
        """Sleep until a datagram or ``timeout_s``; the monitor socket only while its budget lasts.
        Returns the sockets with a datagram waiting."""
        timeout_s = min(timeout_s, self._monitor_turn(time.monotonic()))
        socks = self._both_socks if self._monitor_left > 0 else self._sim_socks
        return select.select(socks, [], [], timeout_s)[0]

    def _wait_for_autopilot(self) -> None:
        while not self.sim.peers:
            self._wait(0.5)
            self._take_reply(None)

    def advance(self) -> None:
        """Integrate one frame: per physics step, the sea, the actuators, then the rigid body."""
        plant, dt = self.plant, self.dt_s
        t = self.time_us / 1e6
        for k in range(self.substeps):
            plant.set_current(self.sea.update(t + (k + 1) * dt, dt))
            if self.thrusters.fins:
                self.tau = self.thrusters.step(self.commands, flow=plant.flow(self.x))
            else:
                self.tau = self.thrusters.step(self.commands)
            if self.external_yaw_nm:
                self.tau = list(self.tau)
                self.tau[5] += self.external_yaw_nm
            if self.disturbance is not None:
                self.tau = [a + b for a, b in zip(self.tau, self.disturbance(t + k * dt), strict=True)]
            self.x = plant.step(self.x, self.tau, dt)
        self.time_us += self.frame_us

    def _pace(self, max_lag_s: float = 0.25) -> None:
        """Hold the next frame until it is due at ``speed`` x real time, serving the monitor link
        meanwhile; after a stall (lag over ``max_lag_s``) count again from now instead of rushing."""
        now = time.monotonic()
        if self._pace_origin is None:
            self._pace_origin = (now, self.time_us)
        due = self._pace_origin[0] + (self.time_us - self._pace_origin[1]) / 1e6 / self.speed
        if due < now - max_lag_s:
            self._pace_origin = (now, self.time_us)
        while (remaining := due - time.monotonic()) > 0:
            timeout_s = min(remaining, self._monitor_turn(time.monotonic()))
            select.select([self.monitor.sock] if self._monitor_left > 0 else [], [], [], timeout_s)
            self._serve_monitor()

    def run(self) -> ServerStats:
        wall0, cpu0 = time.monotonic(), time.process_time()
        if self.lockstep:
            self._wait_for_autopilot()
            wall0, cpu0 = time.monotonic(), time.process_time()
        self._announce_draw()
        frame = 0
        next_wall = time.monotonic()
        while self.duration_s is None or self.time_us < self.duration_s * 1e6 - 1:
            if self.hold_at_us is not None and self.time_us >= self.hold_at_us and self.lockstep:
                self._hold()
            now = time.monotonic()
            self._heartbeat(now)
            self._monitor_turn(now, new_frame=True)
            self._apply_due_faults()
            datagram = self._last_datagram = self._send_sensors()
            if frame % self.truth_every == 0:
                self._send_truth()
            if self.lockstep:
                # The reply cannot be there before we wait: sleep first, then read what select found.
                deadline = time.monotonic() + self.timeout_s
                while True:
                    remaining = deadline - time.monotonic()
                    if remaining <= 0:
                        self.stats.lockstep_timeouts += 1
                        self._heartbeat(time.monotonic())  # still alive while the autopilot is not
                        self.sim.send_bytes(datagram)      # the same frame again; the autopilot answers duplicates
                        deadline = time.monotonic() + self.timeout_s
                        remaining = self.timeout_s
                    if self._take_reply(self.time_us, self._wait(remaining)):
                        break
            else:
                next_wall += self.frame_us / 1e6
                while True:
                    self._take_reply(None)
                    remaining = next_wall - time.monotonic()
                    if remaining <= 0:
                        break
                    self._wait(remaining)
            self.advance()
            if self.under_ice is not None and (text := self.under_ice.check(self.time_us / 1e6, self.x)):
                self._statustext(text, mavlink.MAV_SEVERITY_CRITICAL)
            frame += 1
            self.stats.frames = frame
            if self.lockstep and self.speed != math.inf:
                self._pace()                        # the next frame waits until it is due
        self._send_truth()
        self._announce_draw()
        self.stats.sim_time_s = self.time_us / 1e6
        self.stats.wall_time_s = time.monotonic() - wall0
        self.stats.extra["cpu_s"] = time.process_time() - cpu0        # this process, user + system
        self.stats.bad_packets += self.sim.bad_packets + self.monitor.bad_packets
        self.stats.send_errors = self.sim.send_errors + self.monitor.send_errors
        roll, pitch, yaw = quat_to_euler(np.asarray(self.x[3:7]))
        self.stats.extra.update({"final_depth_m": float(self.x[2]), "final_yaw_deg": math.degrees(yaw),
                                 "param_changes": self.param_changes})
        if self.under_ice is not None:
            self.stats.extra.update(self.under_ice.figures())
        return self.stats


def _param_id(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.rstrip("\x00")
