"""The sim link server: the plant behind a MAVLink 2 UDP socket.

Lockstep (default): sitl is the clock. For each frame it sends the sensor
messages stamped with simulated time, waits for the HIL_ACTUATOR_CONTROLS
that answers that frame (same time_usec), then integrates the plant up to
the next frame. A reply that does not come within ``timeout_s`` of wall time
is counted and the frame is sent again, so a lost datagram costs a timeout,
never a hang. Real time: frames go out on the wall clock and the latest
actuator commands received are applied.

Ground truth (HIL_STATE_QUATERNION) goes only to the monitor outputs (tests,
logs, a GCS), never to the autopilot, so the autopilot cannot use it.
"""

from __future__ import annotations

import math
import select
import socket
import time
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from .dynamics import Plant, quat_to_euler, quat_to_rotation, step
from .sensors import SensorSuite
from .thrusters import ThrusterBank

SITL_COMPONENT_ID = mavlink.MAV_COMP_ID_IMU      # 200: "the sensors"
EARTH_RADIUS_M = 6378137.0


@dataclass
class ServerStats:
    frames: int = 0
    lockstep_timeouts: int = 0
    bad_packets: int = 0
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

    def __init__(self, bind: tuple[str, int], peers: list[tuple[str, int]] = (), learn_peers: bool = True):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind(bind)
        self.sock.setblocking(False)
        self.peers = list(peers)
        self.learn_peers = learn_peers
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=SITL_COMPONENT_ID)
        self.mav.robust_parsing = True
        self.bad_packets = 0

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
            except OSError:
                pass                      # a peer that went away must not stop the plant

    def receive(self) -> list:
        out = []
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:
                return out                # e.g. ICMP port unreachable reported on a later call
            if self.learn_peers and addr not in self.peers:
                self.peers.append(addr)
            msgs = self.mav.parse_buffer(data) or []
            for m in msgs:
                if m.get_type() == "BAD_DATA":
                    self.bad_packets += 1
                else:
                    out.append(m)


class SimServer:
    def __init__(
        self,
        plant: Plant,
        x0: np.ndarray,
        sim_bind: tuple[str, int],
        monitor_peers: list[tuple[str, int]] = (),
        frame_rate_hz: float = 50.0,
        physics_rate_hz: float = 100.0,
        lockstep: bool = True,
        duration_s: float | None = None,
        timeout_s: float = 0.5,
        truth_rate_hz: float = 10.0,
        seed: int = 0,
    ):
        substeps = physics_rate_hz / frame_rate_hz
        if substeps < 1 or abs(substeps - round(substeps)) > 1e-9:
            raise ValueError(f"physics rate {physics_rate_hz} Hz must be a whole multiple of the frame rate {frame_rate_hz} Hz")
        self.plant = plant
        self.x = [float(v) for v in x0]
        self.thrusters = ThrusterBank(plant.vehicle)
        self.sensors = SensorSuite(plant.vehicle.sensors, plant.env, seed)
        self.sim = UdpPeerSocket(sim_bind)
        self.monitor = UdpPeerSocket(("127.0.0.1", 0), monitor_peers, learn_peers=True)
        self.frame_us = int(round(1e6 / frame_rate_hz))
        self.substeps = int(round(substeps))
        self.dt_s = 1.0 / physics_rate_hz
        self.lockstep = lockstep
        self.duration_s = duration_s
        self.timeout_s = timeout_s
        self.truth_every = max(1, int(round(frame_rate_hz / truth_rate_hz)))
        self.dvl_every = max(1, int(round(frame_rate_hz / self.sensors.dvl_rate_hz)))
        self.gps_every = max(1, int(round(frame_rate_hz / 5.0)))
        self.commands = np.zeros(16)
        self.tau = [0.0] * 6
        self.time_us = 0
        self.stats = ServerStats()
        self._last_heartbeat_wall = 0.0

    # -- messages ---------------------------------------------------------
    def _send_sensors(self, frame: int) -> bytes:
        """Send this frame's sensor messages as one datagram, HIL_SENSOR last (it
        closes the frame for the autopilot); return it so a timeout can resend it."""
        mav = self.sim.mav
        x = np.asarray(self.x)
        parts = []
        if frame % self.dvl_every == 0:
            dvl = self.sensors.dvl(x)
            nan = float("nan")
            vel_cov = [dvl.variance_m2_s2 if dvl.bottom_lock else nan] + [nan] * 20
            v = dvl.velocity_body_m_s
            parts.append(mav.odometry_encode(
                self.time_us, mavlink.MAV_FRAME_LOCAL_FRD, mavlink.MAV_FRAME_BODY_FRD,
                nan, nan, nan, [nan] * 4, v[0], v[1], v[2], nan, nan, nan,
                [nan] * 21, vel_cov, 0, mavlink.MAV_ESTIMATOR_TYPE_UNKNOWN,
                100 if dvl.bottom_lock else 0).pack(mav))
            alt_cm = int(min(max(dvl.altitude_m, 0.0) * 100, 65535))
            parts.append(mav.distance_sensor_encode(
                self.time_us // 1000, 30, int(self.sensors.dvl_max_altitude_m * 100), alt_cm,
                mavlink.MAV_DISTANCE_SENSOR_ULTRASOUND, 0, mavlink.MAV_SENSOR_ROTATION_PITCH_270, 255).pack(mav))
        if frame % self.gps_every == 0:
            parts.append(self._gps_message().pack(mav))
        x_dot = np.asarray(self.plant.derivative(self.x, self.tau))
        imu = self.sensors.imu(x, x_dot)
        a, g, m = imu.accel_m_s2, imu.gyro_rad_s, imu.mag_gauss
        parts.append(mav.hil_sensor_encode(
            self.time_us, a[0], a[1], a[2], g[0], g[1], g[2], m[0], m[1], m[2],
            imu.abs_pressure_hpa, 0.0, float("nan"), imu.temperature_c,
            0x1FFF & ~(1 << 10 | 1 << 11), 0).pack(mav))
        datagram = b"".join(parts)
        self.sim.send_bytes(datagram)
        return datagram

    def _lat_lon_deg(self) -> tuple[float, float]:
        env = self.plant.env
        lat = env.origin_lat_deg + math.degrees(self.x[0] / EARTH_RADIUS_M)
        lon = env.origin_lon_deg + math.degrees(self.x[1] / (EARTH_RADIUS_M * math.cos(math.radians(env.origin_lat_deg))))
        return lat, lon

    def _gps_message(self):
        at_surface = self.x[2] < 0.3                  # the antenna is clear of the water
        lat, lon = self._lat_lon_deg()
        v_ned = self._velocity_ned()
        return self.sim.mav.hil_gps_encode(
            self.time_us, 3 if at_surface else 0, int(lat * 1e7), int(lon * 1e7), int(-self.x[2] * 1000),
            120 if at_surface else 65535, 200 if at_surface else 65535, 65535,
            int(v_ned[0] * 100), int(v_ned[1] * 100), int(v_ned[2] * 100), 65535,
            10 if at_surface else 0, 0, 0)

    def _velocity_ned(self) -> np.ndarray:
        return quat_to_rotation(np.asarray(self.x[3:7])) @ np.asarray(self.x[7:10])

    def _send_truth(self) -> None:
        lat, lon = self._lat_lon_deg()
        v_ned = self._velocity_ned()
        q = self.x[3:7]
        w = self.x[10:13]

        def i16(v):
            return int(max(-32767, min(32767, round(v))))

        self.monitor.send(self.monitor.mav.hil_state_quaternion_encode(
            self.time_us, [float(c) for c in q], w[0], w[1], w[2],
            int(lat * 1e7), int(lon * 1e7), int(-self.x[2] * 1000),
            i16(v_ned[0] * 100), i16(v_ned[1] * 100), i16(v_ned[2] * 100), 0, 0, 0, 0, 0))

    def _heartbeat(self, now_wall: float) -> None:
        if now_wall - self._last_heartbeat_wall >= 1.0:
            self._last_heartbeat_wall = now_wall
            hb = self.monitor.mav.heartbeat_encode(
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE)
            self.monitor.send(hb)

    # -- the loop ---------------------------------------------------------
    def _take_reply(self, expect_us: int | None) -> bool:
        """Read the sim socket; True when the reply for ``expect_us`` arrived."""
        answered = False
        for m in self.sim.receive():
            if m.get_type() != "HIL_ACTUATOR_CONTROLS":
                continue
            if expect_us is None or m.time_usec == expect_us:
                controls = np.asarray(m.controls, dtype=float)
                if np.all(np.isfinite(controls)):
                    self.commands = controls
                else:
                    self.stats.bad_packets += 1           # refuse non-finite commands, keep the last
                answered = True
            else:
                self.stats.stale_replies += 1
        self.monitor.receive()                            # keep the monitor socket drained
        return answered

    def _wait_for_autopilot(self) -> None:
        while not self.sim.peers:
            select.select([self.sim.sock], [], [], 0.5)
            self.sim.receive()

    def _advance(self) -> None:
        for _ in range(self.substeps):
            self.tau = self.thrusters.step(self.commands, self.dt_s).tolist()
            self.x = step(self.plant, self.x, self.tau, self.dt_s)
        self.time_us += self.frame_us

    def run(self) -> ServerStats:
        wall0 = time.monotonic()
        if self.lockstep:
            self._wait_for_autopilot()
            wall0 = time.monotonic()
        frame = 0
        next_wall = time.monotonic()
        while self.duration_s is None or self.time_us < self.duration_s * 1e6 - 1:
            now = time.monotonic()
            self._heartbeat(now)
            datagram = self._send_sensors(frame)
            if frame % self.truth_every == 0:
                self._send_truth()
            if self.lockstep:
                deadline = time.monotonic() + self.timeout_s
                while not self._take_reply(self.time_us):
                    remaining = deadline - time.monotonic()
                    if remaining <= 0:
                        self.stats.lockstep_timeouts += 1
                        self.sim.send_bytes(datagram)      # the same frame again; the autopilot answers duplicates
                        deadline = time.monotonic() + self.timeout_s
                        remaining = self.timeout_s
                    select.select([self.sim.sock], [], [], remaining)
            else:
                next_wall += self.frame_us / 1e6
                while True:
                    self._take_reply(None)
                    remaining = next_wall - time.monotonic()
                    if remaining <= 0:
                        break
                    select.select([self.sim.sock], [], [], remaining)
            self._advance()
            frame += 1
            self.stats.frames = frame
        self._send_truth()
        self.stats.sim_time_s = self.time_us / 1e6
        self.stats.wall_time_s = time.monotonic() - wall0
        self.stats.bad_packets += self.sim.bad_packets + self.monitor.bad_packets
        roll, pitch, yaw = quat_to_euler(np.asarray(self.x[3:7]))
        self.stats.extra = {"final_depth_m": float(self.x[2]), "final_yaw_deg": math.degrees(yaw)}
        return self.stats
