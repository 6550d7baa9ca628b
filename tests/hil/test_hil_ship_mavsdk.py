"""MAVSDK-Python 4.x with the surface vessel (tools.harness.Rig, seed 003's ship): on a `--gcs-px4` output
MAVSDK reads a SURFACE_BOAT whose flight mode, armed state and position it can tell, uploads W1-W10
the PX4 way (seq 0 is the first waypoint), arms and starts the mission, judged on ground truth; its
hold() (PX4's AUTO.LOITER: the ship's HOLD, Rover's 4 on the plain output) stops the ship, and it
disarms."""

import json
import math

import pytest
from pymavlink.dialects.v20 import common as mavlink
from test_hil_clients_mavsdk import run, until

from autopilot.guidance.geo import LocalFrame
from tools.harness import Rig, RigOptions, free_udp_port
from tools.ship_hil import mission

pytest.importorskip("mavsdk.asyncio", reason="MAVSDK-Python 4.x is not installed (pip install mavsdk)")



def test_mavsdk_flies_the_ship_the_px4_way():
    from mavsdk.asyncio.plugins.action.action import ActionAsync
    from mavsdk.asyncio.plugins.mavlink_direct.mavlink_direct import MavlinkDirectAsync
    from mavsdk.asyncio.plugins.mission_raw.mission_raw import MissionItem, MissionRawAsync
    from mavsdk.asyncio.plugins.telemetry.telemetry import FlightMode, TelemetryAsync

    port = free_udp_port()
    truth = []
    # FS_THR_ACTION 1 as tools/ship_hil.py (the thruster check's model has no Munk moment)
    rig = Rig(RigOptions(vehicle="ship-seed003", autopilot_args=["--gcs-px4", f"127.0.0.1:{port}"],
                         params={"FS_THR_ACTION": 1}))
    rig.gcs.handlers.append(lambda m: truth.append((m.lat * 1e-7, m.lon * 1e-7, math.hypot(m.vx, m.vy) / 100.0))
                            if m.get_type() == "HIL_STATE_QUATERNION" else None)

    async def body(system):
        telemetry, action, mission_raw = TelemetryAsync(system), ActionAsync(system), MissionRawAsync(system)
        heartbeat = await MavlinkDirectAsync(system).subscribe_message("HEARTBEAT").__anext__()
        boat = json.loads(heartbeat.fields_json)
        await until(lambda: truth and any(t.startswith("Origin set") for t in rig.gcs.statustexts), 60, "the origin")
        frame = LocalFrame(*truth[0][:2])
        # PX4's convention: no home item, seq 0 is W1; W1-W10 at the surface as in tools/ship_hil.py
        items = [MissionItem(seq=i, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=16, current=int(i == 0),
                             autocontinue=1, param1=0.0, param2=0.0, param3=0.0, param4=math.nan,
                             x=round(it.x * 1e7), y=round(it.y * 1e7), z=0.0, mission_type=0)
                 for i, it in enumerate(mission(frame)[1:])]
        await mission_raw.upload_mission(items)
        down = await mission_raw.download_mission()
        position = await telemetry.position()
        t0 = rig.sim_time_s()
        await until(lambda: rig.sim_time_s() > t0 + 20.0, 60, "surface fixes")   # as tools/ship_hil.py
        manual = await telemetry.flight_mode()
        await action.arm()
        await until(lambda: rig.gcs.get("HEARTBEAT").base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, 10, "armed")
        armed = await telemetry.armed()
        await mission_raw.start_mission()                  # DO_SET_MODE(1, 4, 4): PX4 AUTO.MISSION
        await until(lambda: rig.gcs.get("HEARTBEAT").custom_mode == 10, 10, "AUTO (Rover's 10 on the plain output)")
        t_auto = rig.sim_time_s()
        await until(lambda: rig.sim_time_s() > t_auto + 25.0, 60, "25 s of AUTO")
        flying = await telemetry.flight_mode()
        start, end = frame.to_ned(*truth[0][:2]), frame.to_ned(*truth[-1][:2])
        speed_auto = truth[-1][2]
        # DO_SET_MODE(1, 4, 3), PX4's AUTO.LOITER: the ship's HOLD (motors stopped, it coasts to rest)
        await action.hold()
        await until(lambda: rig.gcs.get("HEARTBEAT").custom_mode == 4, 10, "HOLD (Rover's 4 on the plain output)")
        t_hold = rig.sim_time_s()
        await until(lambda: rig.sim_time_s() > t_hold + 40.0, 60, "40 s of HOLD")
        holding, speed_hold = await telemetry.flight_mode(), truth[-1][2]
        await action.disarm()
        await until(lambda: not rig.gcs.get("HEARTBEAT").base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, 10,
                    "disarmed")
        return boat, items, down, position, manual, armed, flying, start, end, holding, (speed_auto, speed_hold)

    rig.start()
    try:
        rig.gcs.wait_autopilot(60)
        boat, items, down, position, manual, armed, flying, start, end, holding, speeds = run(
            {"rig": rig, "port": port}, body, timeout_s=240.0)
    finally:
        rig.stop()
    assert boat["type"] == mavlink.MAV_TYPE_SURFACE_BOAT
    assert [(d.x, d.y, d.z) for d in down] == [(i.x, i.y, i.z) for i in items] and len(down) == 10
    assert position.latitude_deg == pytest.approx(truth[0][0], abs=1e-4)
    assert position.longitude_deg == pytest.approx(truth[0][1], abs=1e-4)
    assert (manual, armed, flying, holding) == (FlightMode.MANUAL, True, FlightMode.MISSION, FlightMode.HOLD)
    assert speeds[0] > 4.0 and speeds[1] < 0.3, f"speed in AUTO, then 40 s into HOLD: {speeds}"
    # W1 is 73 m north-east of the start: 25 s of AUTO at up to 10 m/s takes the ship past it
    assert math.hypot(end[0] - start[0], end[1] - start[1]) > 100.0
