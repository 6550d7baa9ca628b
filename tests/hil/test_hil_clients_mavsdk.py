"""MAVSDK-Python 4.x against the real autopilot and sitl (tools.harness.Rig), on loopback.

MAVSDK 4 is a native library in the wheel (no server process): it listens on
udpin://127.0.0.1:PORT, where one of the autopilot's --gcs outputs goes. It
reads custom modes the PX4 way, so start_mission and hold arrive as
DO_SET_MODE with a PX4 sub-mode in param3, and it fills unused command
parameters with NaN (docs/CLIENTS.md).
"""

import asyncio
import math
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

pytest.importorskip("mavsdk.asyncio", reason="MAVSDK-Python 4.x is not installed (pip install mavsdk)")

from tools.harness import Rig, RigOptions, free_udp_port  # noqa: E402
from tools.mavclient import RigLink, VehicleClient  # noqa: E402

AUTO, POSHOLD = 3, 16

# The same survey as tests/hil/test_hil_clients_mavproxy.py: home on seq 0, then two waypoints at 3 m.
WPL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t63.44\t10.4\t0\t1
1\t0\t3\t16\t0\t2\t0\t0\t63.4401\t10.4\t-3\t1
2\t0\t3\t16\t0\t2\t0\t0\t63.4401\t10.4002\t-3\t1
"""


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    port = free_udp_port()
    reached = []
    rig = Rig(RigOptions(autopilot_args=["--gcs", f"127.0.0.1:{port}"]))
    rig.gcs.handlers.append(lambda m: reached.append(m.seq) if m.get_type() == "MISSION_ITEM_REACHED" else None)
    rig.start()
    try:
        rig.gcs.wait_autopilot(60)
        yield {"rig": rig, "port": port, "reached": reached, "dir": tmp_path_factory.mktemp("mavsdk"),
               "client": VehicleClient(RigLink(rig.gcs), target_system=1)}
    finally:
        rig.stop()


def run(session, body, timeout_s=300.0):
    """Run ``body(system)`` in one MAVSDK session while the Rig's ground station keeps reading."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

    rig = session["rig"]

    async def pump():
        while True:
            rig.gcs.poll(0.0)
            await asyncio.sleep(0.02)

    async def main():
        pumping = asyncio.create_task(pump())
        try:
            config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
            async with Mavsdk(config) as sdk:
                await sdk.add_any_connection(f"udpin://127.0.0.1:{session['port']}")
                system = await sdk.first_autopilot(timeout_s=15.0)
                assert system is not None and await system.is_connected()
                return await body(system)
        finally:
            pumping.cancel()

    return asyncio.run(asyncio.wait_for(main(), timeout_s))


async def until(predicate, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(0.05)


def test_params_get_all_get_set_and_refusal(session):
    from mavsdk.asyncio.plugins.param.param import ParamAsync, ParamError

    count = len(session["client"].param_list())

    async def body(system):
        param = ParamAsync(system)
        everything = await param.get_all_params()
        # Every parameter exactly once, all REAL32 on the wire (docs/PARAMETERS.md).
        assert len(everything.float_params) == count and not everything.int_params
        await param.set_param_float("WPNAV_RADIUS", 2.5)
        assert await param.get_param_float("WPNAV_RADIUS") == pytest.approx(2.5)
        with pytest.raises(ParamError):
            await param.set_param_float("WPNAV_RADIUS", 500.0)          # outside [0.1, 100]: unchanged echo
        return await param.get_param_float("WPNAV_RADIUS")

    assert run(session, body) == pytest.approx(2.5)
    assert session["client"].param_get("WPNAV_RADIUS") == pytest.approx(2.5)


def test_mission_file_means_the_same_through_mavsdk(session):
    """MAVSDK's own QGC WPL import keeps the home line: the vehicle stores and flies what MAVProxy's `wp load` gives."""
    from mavsdk.asyncio.plugins.mission_raw.mission_raw import MissionRawAsync

    path = session["dir"] / "survey.waypoints"
    path.write_text(WPL)

    async def body(system):
        mission = MissionRawAsync(system)
        imported = await mission.import_mission_planner_mission(str(path))
        await mission.upload_mission(imported.mission_items)
        down = await mission.download_mission()
        return imported.mission_items, down

    imported, down = run(session, body)
    assert [(i.seq, i.frame, i.command) for i in imported] == [(0, 0, 16), (1, 3, 16), (2, 3, 16)]
    assert [(d.x, d.y, d.z) for d in down] == [(i.x, i.y, i.z) for i in imported]
    # The vehicle took seq 0 as home: MISSION_CURRENT points at the first waypoint and counts 2 to fly.
    current = session["rig"].gcs.wait_message("MISSION_CURRENT", 5, condition=lambda m: m.total in (2, 3))
    assert current.seq == 1 and current.total == 2


def test_px4_style_mission_arm_start_hold_and_telemetry(session):
    from mavsdk.asyncio.plugins.action.action import ActionAsync
    from mavsdk.asyncio.plugins.mission_raw.mission_raw import MissionItem, MissionRawAsync
    from mavsdk.asyncio.plugins.telemetry.telemetry import TelemetryAsync

    rig, reached = session["rig"], session["reached"]
    rig.gcs.wait(lambda: any(t.startswith("Origin set") for t in rig.gcs.statustexts), 60, "the origin")
    # PX4 convention: seq 0 is the first item to fly (GLOBAL_RELATIVE_ALT_INT), the same two waypoints.
    items = [MissionItem(seq=i, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=16, current=int(i == 0),
                         autocontinue=1, param1=0.0, param2=2.0, param3=0.0, param4=math.nan,
                         x=634401000, y=y, z=-3.0, mission_type=0)
             for i, y in enumerate((104000000, 104002000))]

    async def body(system):
        mission, action, telemetry = MissionRawAsync(system), ActionAsync(system), TelemetryAsync(system)
        await mission.upload_mission(items)
        assert [(d.x, d.y, d.z) for d in await mission.download_mission()] == [(i.x, i.y, i.z) for i in items]
        position = await telemetry.position()
        for _ in range(100):                                 # NaN until the first GLOBAL_POSITION_INT
            if math.isfinite(position.latitude_deg):
                break
            await asyncio.sleep(0.05)
            position = await telemetry.position()
        assert position.latitude_deg == pytest.approx(63.44, abs=1e-4)
        assert position.longitude_deg == pytest.approx(10.40, abs=1e-4)
        assert await telemetry.armed() is False
        await action.arm()                                   # NaN in the unused parameters
        await until(lambda: rig.gcs.get("HEARTBEAT").base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, 5, "armed")
        armed = None
        for _ in range(40):
            armed = await telemetry.armed()
            if armed:
                break
            await asyncio.sleep(0.05)
        assert armed is True
        await mission.start_mission()                        # DO_SET_MODE(1, 4, 4): PX4 AUTO.MISSION
        await until(lambda: rig.gcs.get("HEARTBEAT").custom_mode == AUTO, 5, "AUTO")
        t_auto = rig.sim_time_s()
        await until(lambda: len(reached) >= 2 or rig.sim_time_s() > t_auto + 240, 180, "both waypoints reached")
        assert reached[:2] == [0, 1], (reached, rig.gcs.statustexts[-4:])
        await action.hold()                                  # DO_SET_MODE(1, 4, 3): PX4 AUTO.LOITER
        await until(lambda: rig.gcs.get("HEARTBEAT").custom_mode == POSHOLD, 5, "POSHOLD")
        depth_m = -(await telemetry.position()).relative_altitude_m
        await action.disarm()
        await until(lambda: not rig.gcs.get("HEARTBEAT").base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, 5,
                    "disarmed")
        return depth_m

    depth_m = run(session, body)
    # Seq 0 flown first this time: no home entry in a PX4-style list.
    assert reached[:2] == [0, 1]
    assert depth_m == pytest.approx(3.0, abs=0.6)


def test_flight_mode_and_landed_state_through_mavsdk():
    """With --gcs-px4, MAVSDK's telemetry.flight_mode names our modes (PX4's numbering on that output only:
    the rig's plain --gcs output keeps ArduSub's), and EXTENDED_SYS_STATE gives landed_state: surfaced is
    ON_GROUND, submerged IN_AIR, rising in SURFACE mode LANDING."""
    from mavsdk.asyncio.plugins.telemetry.telemetry import FlightMode, LandedState, TelemetryAsync

    port = free_udp_port()
    rig = Rig(RigOptions(autopilot_args=["--gcs-px4", f"127.0.0.1:{port}"], params={"DH_DEPTH_M": 2.0}))
    depth = []
    rig.gcs.handlers.append(lambda m: depth.append(-m.alt / 1000.0) if m.get_type() == "HIL_STATE_QUATERNION" else None)
    seen = []

    async def body(system):
        telemetry = TelemetryAsync(system)

        async def wait_for(read, wanted, timeout_s, what):
            deadline = time.monotonic() + timeout_s
            while (value := await read()) != wanted:
                if time.monotonic() > deadline:
                    raise AssertionError(f"{what}: {value!r}, not {wanted!r}")
                await asyncio.sleep(0.05)
            seen.append((what, value))

        await wait_for(telemetry.landed_state, LandedState.ON_GROUND, 20, "at the surface")
        rig.arm_when_ready()
        assert rig.gcs.set_mode(2) == mavlink.MAV_RESULT_ACCEPTED                      # ALT_HOLD, ArduSub's number
        await wait_for(telemetry.flight_mode, FlightMode.ALTCTL, 10, "ALT_HOLD")
        # The plain output keeps ArduSub's number (its next heartbeat may land after MAVSDK's).
        await until(lambda: rig.gcs.get("HEARTBEAT").custom_mode == 2, 5, "ArduSub's ALT_HOLD on the plain output")
        await until(lambda: depth and depth[-1] > 1.5, 120, "the dive")
        await wait_for(telemetry.landed_state, LandedState.IN_AIR, 10, "submerged")
        assert rig.gcs.set_mode(9) == mavlink.MAV_RESULT_ACCEPTED                      # SURFACE
        await wait_for(telemetry.flight_mode, FlightMode.LAND, 10, "SURFACE")
        await wait_for(telemetry.landed_state, LandedState.LANDING, 10, "rising")
        await wait_for(telemetry.landed_state, LandedState.ON_GROUND, 240, "surfaced")
        return depth[-1]

    rig.start()
    try:
        rig.gcs.wait_autopilot(60)
        final_depth = run({"rig": rig, "port": port}, body)
    finally:
        rig.stop()
    assert [what for what, _ in seen] == ["at the surface", "ALT_HOLD", "submerged", "SURFACE", "rising", "surfaced"]
    assert final_depth < 0.6                                                           # ground truth: at the top
