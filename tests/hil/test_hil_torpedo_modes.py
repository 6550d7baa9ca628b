"""Seed 002's torpedo has surge, pitch and yaw thrust only, and its finned variant a propeller, stern
planes and rudders: over MAVLink the autopilot refuses the mode that needs sway (issue 17 item 1)
with the MAVLink result and a STATUSTEXT, and holds depth by pitch and heading in ALT_HOLD, judged
on sitl's truth: with the PID, and on the finned torpedo with seed 000's DAFNOC and hedge-algebra
controller (ORI_LAW, issue 17 item 4)."""

from __future__ import annotations

import math
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink
from pymavlink.dialects.v20 import common as mav2

from autopilot.guidance.geo import LocalFrame
from autopilot.mathutil import wrap_pi
from tools.harness import Rig, RigOptions
from tools.mavclient import mission_item
from tools.mission_run import MissionRunOptions, run_mission
from tools.scenarios_lawnmower import ORIGIN
from tools.seed000_goal import PARAMS as GOAL_PARAMS
from tools.seed000_goal import SEAFLOOR_M, current_step_after_start

ALT_HOLD, POSHOLD = 2, 16
DEPTH_M = 5.0
# Set as a user would for this vehicle: the surge feed-forward is the torpedo's drag (seed 002 Table 1:
# -X_u, -X_uu); the heading flies the fixed PID (the adaptive heading laws are seed 001's, designed
# for its 3 s thrust delay, which the torpedo does not have). Seed 002's 700 N m yaw moment takes
# stiffer heading gains; the fins' 15 N m at 1.5 m/s saturate with them and keep the defaults.
PARAMS = {"DH_DEPTH_M": DEPTH_M, "DH_HEADING_DEG": 90.0, "SPD_FF_LIN": 49.0, "SPD_FF_QUAD": 16.0, "HDG_LAW": 0}
# (vehicle, parameters, largest depth error 55-60 s after ALT_HOLD): seed 000's two laws (ORI_LAW) on the
# finned one.
CASES = {"torpedo": ("torpedo", {"HDG_KP": 100.0, "HDG_KI": 1.0, "HDG_KD": 150.0}, 0.15),
         "fins-pid": ("torpedo-fins", {}, 0.15),
         "fins-dafnoc": ("torpedo-fins", {"ORI_LAW": 1}, 0.35),
         "fins-hedge-algebra": ("torpedo-fins", {"ORI_LAW": 2}, 0.3)}


def listen(gcs, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        gcs.poll(0.05)


@pytest.mark.parametrize("case", list(CASES))
def test_torpedo_refuses_poshold_and_holds_depth_by_pitch(case):
    vehicle, params, depth_tol_m = CASES[case]
    with Rig(RigOptions(vehicle=vehicle, duration_s=120.0, params={**PARAMS, **params})) as rig:
        gcs = rig.gcs
        rig.arm_when_ready()                       # navigation good: only the axes can refuse now
        listen(gcs, 1.0)                           # refusal texts are paced (GCS_TEXT_RATE): let PreArm's pass
        assert gcs.set_mode(POSHOLD) == mavlink.MAV_RESULT_DENIED
        gcs.wait(lambda: any("POSHOLD needs sway control" in t for t in gcs.statustexts), 5.0, "why POSHOLD")
        gcs.wait_message("HEARTBEAT", 5.0)
        assert gcs.get("HEARTBEAT").custom_mode == 19                       # still MANUAL
        assert gcs.set_mode(ALT_HOLD) == mavlink.MAV_RESULT_ACCEPTED
        # The set-up runs on the wall clock (the sim runs on meanwhile): judge from the mode change.
        t0 = rig.sim_time_s()
        assert t0 <= 60.0, t0
        rig.run_until(120.0, wall_timeout_s=240)
        stats = rig.wait_sitl()
    depth = [(t - t0, d) for t, d, _ in rig.truth]
    heading_deg = [(t - t0, math.degrees(y)) for t, _, y in rig.truth]
    assert depth[-1][0] >= 59.9 and stats["lockstep_timeouts"] == 0
    # No heave force: the depth came from pitching down at DPP_SPEED (1 m/s) and levelling off.
    assert max(d for _, d in depth) <= DEPTH_M + 0.5
    late = [d for t, d in depth if 55.0 <= t <= 60.0]
    assert max(abs(d - DEPTH_M) for d in late) <= depth_tol_m, late[::50]
    assert max(abs(h - 90.0) for t, h in heading_deg if 50.0 <= t <= 60.0) <= 5.0


def test_finned_torpedo_flies_its_auto_leg_through_seed_000s_current_step():
    """AUTO on the finned torpedo over a 140 m deep sea: a short leg on the launch heading, then a
    turn onto a north-east leg, where a current steps to [2, 2, 0] m/s (along the leg, twice the
    vehicle's 1.5 m/s through the water) 5 s after the turn's waypoint. Judged on truth: the heading
    settles onto the leg and stays there, and the vehicle stays on the leg. Before issue 17's fix the
    heading swung 100-180 deg off it (the navigation drifting without bottom lock, the speed loop on
    the speed over the ground, gains that spun the hull)."""
    frame = LocalFrame(*ORIGIN)
    depth_m, first_m = 10.0, 60.0
    h = math.radians(30.0)
    a = (first_m * math.cos(h), first_m * math.sin(h))
    b = (a[0] + 1000.0, a[1] + 1000.0)                        # north-east: along the current
    items = [mission_item(0, mav2.MAV_CMD_NAV_WAYPOINT, ORIGIN[0], ORIGIN[1], 0.0,
                          frame=mav2.MAV_FRAME_GLOBAL, current=1),
             mission_item(1, mav2.MAV_CMD_DO_CHANGE_SPEED, params=(0.0, 1.5, -1.0, 0.0),
                          frame=mav2.MAV_FRAME_MISSION)]
    for n, e in (a, b):
        lat, lon = frame.to_geo(n, e)
        items.append(mission_item(len(items), mav2.MAV_CMD_NAV_WAYPOINT, lat, lon, -depth_m,
                                  params=(0.0, 10.0, 0.0, 0.0)))
    step_delay_s, after_step_s = 5.0, 60.0
    # Seed 000's [4, 4, 0.5] m/s steps the DVL's velocity by more than the navigation believes (NAV_JMP_DVL)
    # and, at 10 m, ends in an EKF failsafe: half of it, level, still twice the vehicle's speed.
    current = (2.0, 2.0, 0.0)
    opts = MissionRunOptions(vehicle="torpedo-fins", params=dict(GOAL_PARAMS), keep_series=True,
                             time_limit_s=115.0, wall_timeout_s=120.0,
                             sitl_args=("--heading", "30", "--seafloor", f"{SEAFLOOR_M:g}"),
                             at_auto=current_step_after_start(current, step_delay_s))
    summary = run_mission(items, opts)
    series = summary["series"]
    reached = dict((seq, t) for t, seq in series["reached"])
    assert 2 in reached, series["statustexts"]
    t_step = reached[2] + step_delay_s
    assert series["truth"][-1][0] >= t_step + after_step_s - 1.0 and summary["lockstep_timeouts"] == 0
    bearing = math.atan2(b[1] - a[1], b[0] - a[0])
    settled = [(t, abs(math.degrees(wrap_pi(yaw - bearing)))) for t, _, yaw in series["attitude"]
               if t >= t_step + 30.0]
    assert settled and max(off for _, off in settled) <= 15.0, max(settled, key=lambda s: s[1])
    cross = []
    for t, lat, lon, _ in series["truth"]:
        if t >= t_step + 30.0:
            n, e = frame.to_ned(lat, lon)
            cross.append(abs(-(n - a[0]) * math.sin(bearing) + (e - a[1]) * math.cos(bearing)))
    assert max(cross) <= 8.0, max(cross)
    # pushed along the leg by the current: 1.5 + 2.8 m/s over the ground, far beyond the 1.5 m/s alone
    n, e = frame.to_ned(*series["truth"][-1][1:3])
    assert (n - a[0]) * math.cos(bearing) + (e - a[1]) * math.sin(bearing) >= 200.0
