"""The parameter and mission handlers against the real MAVSDK 4.x client, over loopback UDP.

A tiny vehicle loop (heartbeat, AUTOPILOT_VERSION with MISSION_INT, MISSION_CURRENT)
wraps ParamProtocol and MissionProtocol; the autopilot shell does the same for real.
Skipped when the optional ``mavsdk`` package is not installed.
"""

import asyncio
import math
import socket
import threading
import time

import pytest

mavsdk_asyncio = pytest.importorskip("mavsdk.asyncio")

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

import autopilot.guidance as guidance  # noqa: E402
from autopilot.links.param_protocol import ParamProtocol, ftp_nak_reply  # noqa: E402
from autopilot.mission import PARAMS as MIS_PARAMS  # noqa: E402
from autopilot.mission import MissionProtocol, MissionStore  # noqa: E402
from autopilot.params import ParamRegistry  # noqa: E402


class LoopbackVehicle(threading.Thread):
    def __init__(self, gcs_port, workdir):
        super().__init__(daemon=True)
        self.reg = ParamRegistry(MIS_PARAMS + guidance.PARAMS)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.005)
        self.peer = ("127.0.0.1", gcs_port)
        self.mav = mavlink.MAVLink(None, 1, 1)
        self.texts = []
        self.store = MissionStore(workdir / "mission.waypoints")
        self.params = ParamProtocol(self.reg, self.send, self.statustext)
        self.missions = MissionProtocol(self.store, self.send, params=self.reg, statustext=self.statustext)
        self.stop = threading.Event()
        self.lock = threading.Lock()

    def send(self, msg):
        with self.lock:
            data = msg.pack(self.mav)
        self.sock.sendto(data, self.peer)

    def statustext(self, severity, text):
        self.texts.append(text)
        self.send(mavlink.MAVLink_statustext_message(severity, text.encode()[:50]))

    def run(self):
        caps = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST)
        last_hb = 0.0
        parser = mavlink.MAVLink(None, 1, 1)
        while not self.stop.is_set():
            now = time.monotonic()
            if now - last_hb > 0.5:
                last_hb = now
                self.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_GENERIC,
                                                            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 19, 3, 3))
                self.send(self.missions.mission_current(mission_state=mavlink.MISSION_STATE_NOT_STARTED))
            try:
                data = self.sock.recv(4096)
            except TimeoutError:
                data = b""
            for m in (parser.parse_buffer(data) or []) if data else []:
                if self.params.handle(m, now) or self.missions.handle(m, now):
                    continue
                if m.get_type() == "FILE_TRANSFER_PROTOCOL":
                    reply = ftp_nak_reply(m)
                    if reply:
                        self.send(reply)
                elif m.get_type() == "COMMAND_LONG":
                    result = mavlink.MAV_RESULT_ACCEPTED
                    if m.command == mavlink.MAV_CMD_REQUEST_MESSAGE and int(m.param1) == 148:
                        self.send(mavlink.MAVLink_autopilot_version_message(
                            caps, 1, 0, 0, 0, bytes(8), bytes(8), bytes(8), 0, 0, 1))
                    elif m.command == mavlink.MAV_CMD_DO_SET_MISSION_CURRENT:
                        result = self.missions.do_set_mission_current(m.param1, m.param2)
                    elif m.command not in (mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAV_CMD_REQUEST_MESSAGE):
                        result = mavlink.MAV_RESULT_UNSUPPORTED
                    self.send(mavlink.MAVLink_command_ack_message(m.command, result, 0, 0,
                                                                  m.get_srcSystem(), m.get_srcComponent()))
            self.params.tick(now)
            self.missions.tick(now)


def free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_mavsdk_params_and_missions(tmp_path):
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.mission_raw.mission_raw import MissionRawAsync, MissionRawError
    from mavsdk.asyncio.plugins.param.param import ParamAsync, ParamError
    from mavsdk.plugins.mission_raw import MissionItem

    port = free_udp_port()
    vehicle = LoopbackVehicle(port, tmp_path)
    vehicle.start()

    def item(seq, depth_m, frame=6):
        return MissionItem(seq=seq, frame=frame, command=16, current=int(seq == 0), autocontinue=1,
                           param1=0.0, param2=2.0, param3=0.0, param4=math.nan,
                           x=int((59.9 + seq * 1e-4) * 1e7), y=int(10.7e7), z=-depth_m, mission_type=0)

    async def session():
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as sdk:
            await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await sdk.first_autopilot(timeout_s=10.0)
            assert system is not None
            param, mission = ParamAsync(system), MissionRawAsync(system)
            everything = await param.get_all_params()
            assert len(everything.float_params) == len(vehicle.reg) and not everything.int_params
            await param.set_param_float("WPNAV_SPEED", 1.7)
            assert vehicle.reg["WPNAV_SPEED"] == 1.7
            with pytest.raises(ParamError):
                await param.set_param_float("WPNAV_SPEED", 99.0)       # refused: echoed unchanged
            assert vehicle.reg["WPNAV_SPEED"] == 1.7
            items = [item(i, 5.0 + i) for i in range(4)]
            await mission.upload_mission(items)
            assert vehicle.store.count == 4 and not vehicle.store.has_home
            got = await mission.download_mission()
            assert [(g.x, g.y, g.z) for g in got] == [(i.x, i.y, i.z) for i in items]
            bad = [item(i, 5.0) for i in range(3)] + [item(3, -2.0)]          # last one above the surface
            with pytest.raises(MissionRawError):
                await mission.upload_mission(bad)
            assert vehicle.store.count == 4 and vehicle.store.items[3].depth_m == 8.0
            await mission.set_current_mission_item(2)
            assert vehicle.store.current_seq == 2
            assert await mission.download_geofence() == []
            await mission.clear_mission()
            assert vehicle.store.count == 0

    try:
        asyncio.run(asyncio.wait_for(session(), 60))
    finally:
        vehicle.stop.set()
        vehicle.join(2)
    assert any("INVALID_PARAM7" in t for t in vehicle.texts)
