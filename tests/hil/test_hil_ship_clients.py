"""MAVProxy with the surface vessel: a SURFACE_BOAT whose modes MAVProxy names from ArduPilot Rover's
table; a NAV_WAYPOINT mission at the surface loaded with `wp load`, armed and flown in AUTO; then
`mode HOLD` stops it and `mode GUIDED` with `guided LAT LON ALT` (MAV_CMD_DO_REPOSITION) takes it to
a point 400 m off, judged on sitl's truth."""

import math

import pytest
from test_hil_clients_mavproxy import MAVPROXY, MavProxy

from autopilot.guidance.geo import LocalFrame
from tools.harness import Rig, RigOptions, free_udp_port
from tools.ship_hil import mission

pytestmark = pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy is not installed (pip install MAVProxy)")


def test_mavproxy_flies_the_ship_in_rovers_modes(tmp_path):
    port = free_udp_port()
    texts, truth = [], []
    rig = Rig(RigOptions(vehicle="ship-seed003", autopilot_args=["--gcs", f"127.0.0.1:{port}"],
                         params={"FS_THR_ACTION": 1}))
    rig.gcs.handlers.append(lambda m: texts.append(m.text) if m.get_type() == "STATUSTEXT" else None)
    rig.gcs.handlers.append(lambda m: truth.append((m.lat * 1e-7, m.lon * 1e-7, math.hypot(m.vx, m.vy) / 100.0))
                            if m.get_type() == "HIL_STATE_QUATERNION" else None)
    rig.start()
    mp = None
    try:
        rig.gcs.wait_autopilot(60)
        mp = MavProxy(port, tmp_path, rig)
        mp.expect(r"Detected vehicle 1:1", 60)
        mp.expect(r"MANUAL>", 60)                       # Rover's 0 (ArduSub's 19 is no Rover mode)
        rig.gcs.wait(lambda: truth and any(t.startswith("Origin set") for t in texts), 60.0, "the origin")
        frame = LocalFrame(*truth[0][:2])
        lines = ["QGC WPL 110"]
        for it in mission(frame):
            lines.append("\t".join(str(v) for v in (it.seq, int(it.seq == 0), it.frame, it.command, 0, 0, 0, 0,
                                                    f"{it.x:.7f}", f"{it.y:.7f}", 0, 1)))
        path = tmp_path / "w1-w10.waypoints"
        path.write_text("\n".join(lines) + "\n")
        mp.send(f"wp load {path}")
        # "Loaded 11 waypoints from FILE" comes before the upload: wait for the vehicle's ACK, else AUTO
        # can reach it before the mission does (seen under load: "a path needs at least two waypoints").
        mp.expect(r"MISSION_ACK: TYPE_MISSION: ACCEPTED", 60)
        rig.run_until(rig.sim_time_s() + 20.0, wall_timeout_s=60.0)   # surface fixes, as tools/ship_hil.py
        mp.send("arm throttle")
        mp.expect(r"ARMED", 60)
        mp.send("mode AUTO")                              # MAVProxy sends Rover's 10 for a boat
        mp.expect(r"AUTO>", 60)
        t0 = rig.sim_time_s()
        rig.run_until(t0 + 60.0, wall_timeout_s=120.0)
        start, end = frame.to_ned(*truth[0][:2]), frame.to_ned(*truth[-1][:2])
        assert abs(end[1] - start[1]) > 100.0 or abs(end[0] - start[0]) > 100.0   # it went (W1 is 73 m off)
        assert truth[-1][2] > 4.0                         # under way at seed 003's 6 m/s
        mp.send("mode HOLD")                              # Rover's 4: motors stopped, the ship coasts to rest
        mp.expect(r"HOLD>", 60)
        rig.run_until(rig.sim_time_s() + 40.0, wall_timeout_s=120.0)
        assert truth[-1][2] < 0.3, f"HOLD: still at {truth[-1][2]:.2f} m/s"
        mp.send("mode GUIDED")                            # Rover's 15: loiters here until a destination
        mp.expect(r"GUIDED>", 60)
        here = frame.to_ned(*truth[-1][:2])
        target = (here[0] - 400.0, here[1])
        lat, lon = frame.to_geo(*target)
        mp.send(f"guided {lat:.7f} {lon:.7f} 0")          # MAVProxy sends MAV_CMD_DO_REPOSITION
        mp.expect(r"DO_REPOSITION: ACCEPTED", 30)
        rig.run_until(rig.sim_time_s() + 130.0, wall_timeout_s=240.0)
        there = frame.to_ned(*truth[-1][:2])
        assert math.dist(there, target) <= 35.0, f"GUIDED: {math.dist(there, target):.0f} m from the destination"
    finally:
        if mp is not None:
            mp.close()
        rig.stop()
