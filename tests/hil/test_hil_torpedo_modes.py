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

from tools.harness import Rig, RigOptions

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
