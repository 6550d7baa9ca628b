"""Seed 003's path following over MAVLink: the autopilot flies sitl's ship in AUTO, judged on truth.

    python -m tools.ship_hil [--duration S] [--law 0|1] [--json]

sitl runs params/vehicles/ship-seed003.yaml (seed 003's ship with its
simulation's actuators); the autopilot gets the mission W1-W10 of
tools/ship_table1.py as NAV_WAYPOINTs at the surface, placed so that the
ship starts 70 m south and 20 m west of W1 heading north (the paper's
initial conditions), arms, and flies AUTO (autopilot/coordination/ship.py).
The judge replays the virtual ship from the moment AUTO starts (it depends
on the real ship only if the ship would pass it) and measures x_e, y_e,
psi_e (eq. 18's psi~, against the bearing to the virtual ship; and against
its heading, mae_psid_deg) on sitl's ground truth (HIL_STATE_QUATERNION, 10 Hz), with seed 003's
disturbance on the plant (auv-sitl --disturbance seed003).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.guidance.geo import LocalFrame
from autopilot.guidance.ship_path import ShipPath
from autopilot.guidance.virtual_ship import VirtualShip

from .gcs import AUTOPILOT_COMPONENT, SITL_COMPONENT
from .harness import Rig, RigOptions, quat_yaw_rad
from .mavclient import MODES, Refused, mission_item
from .ship_table1 import ARC_RADIUS_M, PAPER, SHIP_START, SPEED_M_S, WAYPOINTS, heading_errors_rad

VEHICLE = "ship-seed003"
ROVER_AUTO = 10                        # a SURFACE_BOAT's modes are ArduPilot Rover's
LOOP_DT_S = 0.02                       # the autopilot's 50 Hz cycle


def upload_arm_auto(rig, client, items, arm_timeout_s: float = 60.0, auto_mode: int = 10) -> None:
    """Upload the mission, arm (retrying while the pre-arm checks refuse) and switch to AUTO
    (``auto_mode``: its custom-mode number, Rover's 10 for a surface vessel)."""
    client.mission_upload(items)
    deadline = time.monotonic() + arm_timeout_s
    while True:
        try:
            client.arm()
            break
        except Refused:
            if time.monotonic() > deadline:
                raise
            rig.gcs.poll(0.1)
    client.set_mode(auto_mode)



def mission(frame: LocalFrame) -> list:
    """Home, then W1-W10 shifted so the ship (at sitl's origin) starts where seed 003 puts it."""
    dn, de = -SHIP_START[0], -SHIP_START[1]
    lat0, lon0 = frame.to_geo(0.0, 0.0)
    items = [mission_item(0, mavlink.MAV_CMD_NAV_WAYPOINT, lat0, lon0, 0.0, frame=mavlink.MAV_FRAME_GLOBAL)]
    for i, (n, e) in enumerate(WAYPOINTS, start=1):
        lat, lon = frame.to_geo(n + dn, e + de)
        items.append(mission_item(i, mavlink.MAV_CMD_NAV_WAYPOINT, lat, lon, 0.0))
    return items


def judge(truth: list[tuple], t_auto: float, heading0_rad: float, params: dict) -> dict:
    """x_e, y_e, psi_e (seed 003 eqs. 18, 45) of the truth against the replayed virtual ship; beside
    them the heading error against the virtual ship's heading (mae_psid_deg)."""
    dn, de = -SHIP_START[0], -SHIP_START[1]
    path = ShipPath([(n + dn, e + de) for n, e in WAYPOINTS], params.get("SHIP_ARC_R_M", ARC_RADIUS_M))
    w0 = path.point(0.0)
    vs = VirtualShip(path, params.get("SHIP_SPEED", SPEED_M_S), k_s=params.get("SHIP_L1_K", 20.0),
                     l1_floor_m=params.get("SHIP_L1_E", 20.0), start=(w0.x_m, w0.y_m, heading0_rad))
    t = t_auto
    rows = []                                 # (x, y, psi, x_d, y_d, psi_d, time in AUTO)
    for ts, n, e, yaw in (s for s in truth if s[0] >= t_auto):
        while t + 1e-9 < ts and not vs.state.done:     # advance the virtual ship to the sample's time
            vs.update((n, e), LOOP_DT_S)
            t += LOOP_DT_S
        if vs.state.done:
            break
        rows.append((n, e, yaw, vs.x_m, vs.y_m, vs.psi_rad, ts - t_auto))
    if not rows:
        return {"mae_xe_m": math.nan, "mae_ye_m": math.nan, "mae_psie_deg": math.nan, "mae_psid_deg": math.nan,
                "samples": 0, "late_max_distance_m": math.nan, "late_max_distance_at_s": math.nan}
    x, y, psi, xd, yd, psid, t_s = np.array(rows).T
    psi_e, psi_d_e = heading_errors_rad(x, y, psi, xd, yd, psid)
    xe, ye = np.abs(xd - x), np.abs(yd - y)
    late = len(xe) // 2
    worst = late + int(np.argmax(np.hypot(xe, ye)[late:]))
    return {"mae_xe_m": float(xe.mean()), "mae_ye_m": float(ye.mean()),
            "mae_psie_deg": float(np.degrees(np.abs(psi_e)).mean()),
            "mae_psid_deg": float(np.degrees(np.abs(psi_d_e)).mean()), "samples": len(rows),
            "late_max_distance_m": float(np.hypot(xe, ye)[worst]), "late_max_distance_at_s": float(t_s[worst])}


def run(duration_s: float = 200.0, law: int = 0, seed: int = 0, wall_timeout_s: float = 900.0,
        disturbance: bool = True, extra_params: dict | None = None, tlog=None, perturb: str | None = None) -> dict:
    # The thruster check's nominal model has no Munk moment (m_u - m_v) u v, which a 6 m/s ship in a
    # turn makes large: it would read a yaw fault and surface the ship; it warns only here. A ship has
    # no depth loop, and a pressure fault at the surface cut its thrust (draw 1, docs/EXPERIMENTS.md):
    # that warns only too.
    params = {"SHIP_LAW": law, "FS_THR_ACTION": 1, **(extra_params or {})}
    truth: list[tuple] = []
    texts: list[str] = []
    heartbeat_types: set[int] = set()
    heartbeat_modes: set[int] = set()

    def record(msg):
        kind, comp = msg.get_type(), msg.get_srcComponent()
        if kind == "HIL_STATE_QUATERNION" and comp == SITL_COMPONENT:
            truth.append((msg.time_usec * 1e-6, msg.lat * 1e-7, msg.lon * 1e-7, quat_yaw_rad(msg.attitude_quaternion)))
        elif comp == AUTOPILOT_COMPONENT and kind == "STATUSTEXT":
            texts.append(msg.text)
        elif comp == AUTOPILOT_COMPONENT and kind == "HEARTBEAT":
            heartbeat_types.add(msg.type)
            heartbeat_modes.add(msg.custom_mode)

    rig = Rig(RigOptions(vehicle=VEHICLE, seed=seed, params=params,
                         sitl_args=(["--disturbance", "seed003"] if disturbance else [])
                         + (["--perturb", perturb] if perturb else []), tlog=tlog))
    rig.gcs.handlers.append(record)
    wall0 = time.monotonic()
    try:
        rig.start()
        client = rig.gcs.client(timeout_s=60.0)
        client.wait_heartbeat(60.0)
        rig.gcs.wait(lambda: truth, 60.0, "sitl's ground truth")
        frame = LocalFrame(truth[0][1], truth[0][2])
        rig.gcs.wait(lambda: any(t.startswith("Origin set") for t in texts), 60.0, "the navigation origin")
        rig.run_until(rig.sim_time_s() + 20.0, wall_timeout_s=60.0)
        try:                                    # a surface vessel has no depth loop: ALT_HOLD is refused
            client.set_mode(MODES["ALT_HOLD"])
            alt_hold_refused = False
        except Refused:
            alt_hold_refused = True
        upload_arm_auto(rig, client, mission(frame), auto_mode=ROVER_AUTO)
        t_auto = rig.sim_time_s()
        rig.run_until(t_auto + duration_s, wall_timeout_s=max(wall_timeout_s - (time.monotonic() - wall0), 60.0))
    finally:
        rig.stop()
    local = [(t, *frame.to_ned(lat, lon), yaw) for t, lat, lon, yaw in truth]
    at_auto = [s for s in local if s[0] >= t_auto]
    out = judge(local, t_auto, at_auto[0][3] if at_auto else 0.0, params)
    out["statustexts"] = texts
    out.update({"law": law, "disturbance": disturbance, "perturb": perturb, "sim_time_s": duration_s,
                "wall_time_s": time.monotonic() - wall0,
                "alt_hold_refused": alt_hold_refused,
                "heartbeat_surface_boat": mavlink.MAV_TYPE_SURFACE_BOAT in heartbeat_types,
                "heartbeat_types": sorted(heartbeat_types), "heartbeat_modes": sorted(heartbeat_modes),
                "paper": {k: PAPER["ours"][k] for k in ("mae_xe_m", "mae_ye_m", "mae_psie_deg")}})
    return out


def run_table1(seed: int = 0, tlog=None, law: int = 0, current_ned_m_s=None, perturb: str | None = None,
               params: dict | None = None) -> dict:
    """``auv run --scenario seed003-table1``: the whole path over MAVLink, judged against the paper's
    MAE x_e, y_e, psi_e (MAI and MTV: python -m tools.ship_table1)."""
    if current_ned_m_s is not None and any(current_ned_m_s):
        raise ValueError("seed003-table1 has seed 003's disturbance, not a current: --current does not apply")
    res = run(2195.0, law, seed, wall_timeout_s=3600.0, tlog=tlog, perturb=perturb, extra_params=params)
    res.pop("statustexts", None)
    verdicts = {k: res[k] <= PAPER["ours"][k] for k in ("mae_xe_m", "mae_ye_m", "mae_psie_deg")}
    res["criteria"] = {k: {"max": PAPER["ours"][k], "value": res[k]} for k in verdicts}
    res["failed"] = [k for k, ok in verdicts.items() if not ok]
    res["ok"] = not res["failed"]
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.ship_hil", description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=200.0, help="simulated seconds of AUTO (the path: 2195)")
    ap.add_argument("--law", type=int, choices=(0, 1), default=0, help="SHIP_LAW: 0 neural damping, 1 tuned PID")
    ap.add_argument("--seed", type=int, default=0, help="sensor noise seed")
    ap.add_argument("--calm", action="store_true", help="no disturbance")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.duration) and args.duration > 0):
        ap.error("--duration must be a positive number of seconds")
    res = run(args.duration, args.law, args.seed, wall_timeout_s=max(900.0, 3.0 * args.duration),
              disturbance=not args.calm)
    print(json.dumps(res, indent=None if args.json else 1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
