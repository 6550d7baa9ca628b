"""The ship's GUIDED and HOLD over MAVLink, as ArduPilot Rover flies a boat, judged on sitl's truth:
a MAV_CMD_DO_REPOSITION destination 600 m off is reached and loitered on; a second one, by
SET_POSITION_TARGET_GLOBAL_INT with its altitude ignored, is abandoned for HOLD at full speed, and
HOLD stops the ship (motors stopped, it coasts to rest)."""

from __future__ import annotations

import json
import math

from pymavlink.dialects.v20 import common as mavlink

from autopilot.guidance.geo import LocalFrame
from tools.gcs import AUTOPILOT_COMPONENT, SITL_COMPONENT
from tools.harness import Rig, RigOptions
from tools.mavclient import Refused

ROVER_HOLD, ROVER_GUIDED = 4, 15
STANDOFF_M = 20.0                      # SHIP_STANDOFF's default: the loiter closes to it
REACHED_M = STANDOFF_M + 15.0          # plus the navigation's error and the stop


def _reposition(client, frame: LocalFrame, north_m: float, east_m: float, change_mode: bool = False) -> int:
    """MAV_CMD_DO_REPOSITION in COMMAND_INT (MAVProxy's `guided LAT LON ALT`), the result of its ACK."""
    lat, lon = frame.to_geo(north_m, east_m)
    flags = mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE if change_mode else 0
    client.link.flush()
    for _ in range(3):
        client.link.send(client.mav.command_int_encode(
            1, AUTOPILOT_COMPONENT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_CMD_DO_REPOSITION, 0, 0,
            -1, flags, 0, 0, int(lat * 1e7), int(lon * 1e7), 0.0))
        ack = client.wait("COMMAND_ACK", 1.0, lambda m: m.command == mavlink.MAV_CMD_DO_REPOSITION)
        if ack is not None:
            return ack.result
    raise AssertionError("no COMMAND_ACK for DO_REPOSITION")


def fly(seed: int = 0, perturb: str | None = None, sea: bool = False) -> dict:
    """One flight (sensor ``seed``, sitl ``--perturb`` plant draw; a calm sea, or ``sea``: seed 003's
    disturbance): GUIDED to 600 m north and 60 s of loiter, then towards (600, 800) and HOLD after
    60 s; the figures judged on truth."""
    truth: list[tuple] = []            # (t, lat, lon, speed over ground m/s)
    modes: list[int] = []

    def record(m):
        if m.get_type() == "HIL_STATE_QUATERNION" and m.get_srcComponent() == SITL_COMPONENT:
            truth.append((m.time_usec * 1e-6, m.lat * 1e-7, m.lon * 1e-7, math.hypot(m.vx, m.vy) / 100.0))
        elif m.get_type() == "HEARTBEAT" and m.get_srcComponent() == AUTOPILOT_COMPONENT:
            modes.append(m.custom_mode)

    rig = Rig(RigOptions(vehicle="ship-seed003", seed=seed, params={"FS_THR_ACTION": 1},
                         sitl_args=(["--perturb", perturb] if perturb else [])
                         + (["--disturbance", "seed003"] if sea else [])))
    rig.gcs.handlers.append(record)
    out: dict = {"seed": seed, "perturb": perturb, "sea": sea}
    try:
        rig.start()
        client = rig.gcs.client(timeout_s=60.0)
        client.wait_heartbeat(60.0)
        rig.gcs.wait(lambda: truth, 60.0, "sitl's ground truth")
        frame = LocalFrame(truth[0][1], truth[0][2])

        def where():
            t, lat, lon, speed = truth[-1]
            n, e = frame.to_ned(lat, lon)
            return t, n, e, speed

        rig.run_until(rig.sim_time_s() + 25.0, wall_timeout_s=90.0)     # origin and surface fixes
        for _ in range(100):                                            # arm once the pre-arm checks pass
            try:
                client.arm()
                break
            except Refused:
                rig.gcs.poll(0.2)
        # a destination is refused outside GUIDED; with CHANGE_MODE it switches to GUIDED itself
        out["denied_outside_guided"] = _reposition(client, frame, 600.0, 0.0) == mavlink.MAV_RESULT_DENIED
        out["accepted"] = _reposition(client, frame, 600.0, 0.0, change_mode=True) == mavlink.MAV_RESULT_ACCEPTED
        rig.gcs.wait(lambda: modes and modes[-1] == ROVER_GUIDED, 10.0, "GUIDED (Rover's 15) in the heartbeat")
        t0 = rig.sim_time_s()
        reached = None
        while rig.sim_time_s() < t0 + 240.0 and reached is None:
            rig.run_until(rig.sim_time_s() + 2.0, wall_timeout_s=60.0)
            t, n, e, _ = where()
            if math.hypot(n - 600.0, e) <= REACHED_M:
                reached = t
        out["reached_after_s"] = None if reached is None else round(reached - t0, 1)
        if reached is None:
            return out
        # loiter: it stays there and comes to rest
        rig.run_until(reached + 60.0, wall_timeout_s=120.0)
        tail = [frame.to_ned(lat, lon) for t, lat, lon, _ in truth if t >= reached]
        out["loiter_max_distance_m"] = round(max(math.hypot(n - 600.0, e) for n, e in tail), 1)
        out["loiter_end_distance_m"] = round(math.hypot(tail[-1][0] - 600.0, tail[-1][1]), 1)
        out["loiter_end_speed_m_s"] = round(truth[-1][3], 3)
        # a second destination, 800 m east, as SET_POSITION_TARGET_GLOBAL_INT with only x, y (no ACK: judged
        # by the ship going there); at speed, HOLD: the motors stop and the ship coasts to rest
        lat, lon = frame.to_geo(600.0, 800.0)
        before = where()
        rig.gcs.send(client.mav.set_position_target_global_int_encode(
            0, 1, AUTOPILOT_COMPONENT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b110111111100,
            int(lat * 1e7), int(lon * 1e7), 0.0, 0, 0, 0, 0, 0, 0, 0, 0))
        rig.run_until(rig.sim_time_s() + 60.0, wall_timeout_s=120.0)
        moving = where()
        out["closed_on_second_m"] = round(math.hypot(before[1] - 600.0, before[2] - 800.0)
                                          - math.hypot(moving[1] - 600.0, moving[2] - 800.0), 1)
        client.set_mode(ROVER_HOLD)
        rig.gcs.wait(lambda: modes and modes[-1] == ROVER_HOLD, 10.0, "HOLD (Rover's 4) in the heartbeat")
        rig.run_until(rig.sim_time_s() + 60.0, wall_timeout_s=120.0)
        stopped = where()
        out.update({"speed_at_hold_m_s": round(moving[3], 2), "speed_60s_after_hold_m_s": round(stopped[3], 3),
                    "coast_m": round(math.hypot(stopped[1] - moving[1], stopped[2] - moving[2]), 1),
                    "hold_to_second_target_m": round(math.hypot(stopped[1] - 600.0, stopped[2] - 800.0), 1)})
        client.close()
    finally:
        rig.stop()
    return out


def test_guided_reaches_and_loiters_on_its_destination_and_hold_stops_the_ship():
    f = fly()
    print(json.dumps(f))
    assert f["denied_outside_guided"] and f["accepted"]
    assert f["reached_after_s"] is not None, f"GUIDED did not reach 600 m N within {REACHED_M} m"
    assert f["reached_after_s"] < 180.0                 # 600 m at 6 m/s is 100 s; plus the start from rest
    assert f["loiter_max_distance_m"] <= REACHED_M + 10.0   # loiters: stays there
    assert f["loiter_end_speed_m_s"] < 0.5              # and comes to rest
    assert f["closed_on_second_m"] > 200.0              # SET_POSITION_TARGET_GLOBAL_INT taken: 60 s towards it
    assert f["speed_at_hold_m_s"] > 4.0                 # under way
    assert f["speed_60s_after_hold_m_s"] < 0.2          # HOLD: zero thrust, the drag stops it
    assert f["coast_m"] < 250.0                         # no drive on
    assert f["hold_to_second_target_m"] > 200.0         # it did not go on to the target


if __name__ == "__main__":
    # The distribution in docs/EXPERIMENTS.md: PYTHONPATH=.:tests python tests/hil/test_hil_ship_guided.py [--sea]
    import sys
    runs = [(0, None, True)] if "--sea" in sys.argv else [(0, None, False), (1, "1", False), (2, "2", False),
                                                           (3, "3", False), (4, "4", False)]
    for seed, draw, sea in runs:
        print(json.dumps(fly(seed, draw, sea)), flush=True)
