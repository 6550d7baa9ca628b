"""A small ground station for scripts and tests.

It binds one loopback UDP port that the autopilot (``--gcs``) and sitl's
monitor output (``--monitor``) both send to, tells them apart by component
id, keeps the latest message of each type per component, answers nothing on
its own except a 1 Hz GCS heartbeat, and writes every packet it sees to a
.tlog (8-byte big-endian microsecond timestamp + the raw MAVLink packet, the
format mavlogdump.py and MAVExplorer read).

It speaks no protocol of its own: commands, modes, parameters and missions
are tools.mavclient.VehicleClient's, over this socket (``client()``).
"""

from __future__ import annotations

import select
import socket
import struct
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from .mavclient import NoVehicle, RigLink, VehicleClient

AUTOPILOT_COMPONENT = mavlink.MAV_COMP_ID_AUTOPILOT1
SITL_COMPONENT = mavlink.MAV_COMP_ID_IMU

LinkTimeout = NoVehicle            # nothing answered in time: the client's exception, under the rig's older name


class GroundStation:
    def __init__(self, bind=("127.0.0.1", 0), tlog: str | Path | None = None, system_id: int = 255,
                 heartbeat: bool = True):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.sock.bind(bind)
        self.sock.setblocking(False)
        self.mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=mavlink.MAV_COMP_ID_MISSIONPLANNER)
        self.mav.robust_parsing = True
        self.peers: dict[int, tuple[str, int]] = {}       # component id -> address
        self.latest: dict[tuple[int, str], object] = {}
        self.statustexts: list[str] = []
        self.handlers = []                                # callables(msg), e.g. to record series
        self.watchdogs = []                               # callables() run at every poll; they raise to stop a wait
        self._tlog = open(tlog, "wb") if tlog else None
        self.heartbeat = heartbeat                        # send the 1 Hz GCS heartbeat (False: a lost ground station)
        self.last_heartbeat_s: float | None = None        # time.monotonic() of the last one sent

    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    def close(self) -> None:
        self.sock.close()
        if self._tlog:
            self._tlog.close()
            self._tlog = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- receiving --------------------------------------------------------
    def poll(self, timeout_s: float = 0.0) -> int:
        """Read what has arrived (waiting up to timeout_s for the first datagram); returns messages read."""
        n = 0
        for check in self.watchdogs:
            check()
        ready, _, _ = select.select([self.sock], [], [], timeout_s)
        if not ready:
            return 0
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except BlockingIOError:
                break
            stamp = struct.pack(">Q", int(time.time() * 1e6))
            for msg in self.mav.parse_buffer(data) or []:
                if msg.get_type() == "BAD_DATA":
                    continue
                if self._tlog:
                    self._tlog.write(stamp + msg.get_msgbuf())
                comp = msg.get_srcComponent()
                self.peers[comp] = addr
                self.latest[(comp, msg.get_type())] = msg
                if msg.get_type() == "STATUSTEXT":
                    self.statustexts.append(msg.text)
                for h in self.handlers:
                    h(msg)
                n += 1
        self._heartbeat()
        return n

    def _heartbeat(self) -> None:
        now = time.monotonic()
        if not self.heartbeat or AUTOPILOT_COMPONENT not in self.peers:
            return
        if self.last_heartbeat_s is None or now - self.last_heartbeat_s >= 1.0:
            self.last_heartbeat_s = now
            self.send(self.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))

    def get(self, msg_type: str, component: int = AUTOPILOT_COMPONENT):
        return self.latest.get((component, msg_type))

    def wait(self, predicate, timeout_s: float, what: str = "a condition"):
        """Poll until predicate() is truthy; return its value or raise LinkTimeout."""
        deadline = time.monotonic() + timeout_s
        while True:
            value = predicate()
            if value:
                return value
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise LinkTimeout(f"timed out after {timeout_s:g} s waiting for {what}")
            self.poll(min(remaining, 0.05))

    def wait_message(self, msg_type: str, timeout_s: float = 5.0, component: int = AUTOPILOT_COMPONENT,
                     condition=lambda m: True):
        """The next ``msg_type`` from ``component`` (arriving after this call) that meets ``condition``."""
        found = []

        def grab(m):
            if not found and m.get_type() == msg_type and m.get_srcComponent() == component and condition(m):
                found.append(m)

        self.handlers.append(grab)
        try:
            return self.wait(lambda: found[0] if found else None, timeout_s, msg_type)
        finally:
            self.handlers.remove(grab)

    # -- sending ----------------------------------------------------------
    def send(self, msg, component: int = AUTOPILOT_COMPONENT) -> None:
        addr = self.peers.get(component)
        if addr is None:
            raise LinkTimeout(f"no component {component} has been heard yet")
        self.sock.sendto(msg.pack(self.mav), addr)

    def client(self, timeout_s: float = 5.0) -> VehicleClient:
        """The ground-station client on this socket, talking to the autopilot (system 1); close it after use
        (``with gcs.client() as c: c.param_set(...)``) so it stops queueing what the rig reads."""
        return VehicleClient(RigLink(self), target_system=1, timeout_s=timeout_s)

    def command(self, command: int, *params: float, timeout_s: float = 3.0, retries: int = 3) -> int:
        """COMMAND_LONG, retried until its COMMAND_ACK; returns the MAV_RESULT (VehicleClient.command)."""
        with self.client() as c:
            return c.command(command, *params, timeout_s=timeout_s, retries=retries)

    def wait_autopilot(self, timeout_s: float = 30.0) -> None:
        self.wait(lambda: self.get("HEARTBEAT"), timeout_s, "the autopilot's heartbeat")

    def arm(self, timeout_s: float = 3.0) -> int:
        return self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=timeout_s)

    def set_mode(self, custom_mode: int, timeout_s: float = 3.0) -> int:
        return self.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode,
                            timeout_s=timeout_s)
