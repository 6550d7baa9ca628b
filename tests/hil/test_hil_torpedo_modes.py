"""Seed 002's torpedo has surge, pitch and yaw thrust only: over MAVLink the autopilot refuses the
modes that need heave or sway (issue 17 item 1) with the MAVLink result and a STATUSTEXT, and
flies the one whose axes it has."""

from __future__ import annotations

import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from tools.harness import Rig, RigOptions

ALT_HOLD, POSHOLD, STABILIZE = 2, 16, 0


def listen(gcs, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        gcs.poll(0.05)


def test_torpedo_refuses_modes_it_has_no_thrust_for():
    with Rig(RigOptions(vehicle="torpedo")) as rig:
        gcs = rig.gcs
        rig.arm_when_ready()                       # navigation good: only the axes can refuse now
        listen(gcs, 1.0)                           # refusal texts are paced (GCS_TEXT_RATE): let PreArm's pass
        assert gcs.set_mode(ALT_HOLD) == mavlink.MAV_RESULT_DENIED
        gcs.wait(lambda: any("ALT_HOLD needs heave thrust" in t for t in gcs.statustexts), 5.0, "why ALT_HOLD")
        listen(gcs, 0.6)
        assert gcs.set_mode(POSHOLD) == mavlink.MAV_RESULT_DENIED
        gcs.wait(lambda: any("POSHOLD needs sway and heave" in t for t in gcs.statustexts), 5.0, "why POSHOLD")
        gcs.wait_message("HEARTBEAT", 5.0)
        assert gcs.get("HEARTBEAT").custom_mode == 19                       # still MANUAL
        assert gcs.set_mode(STABILIZE) == mavlink.MAV_RESULT_ACCEPTED
        gcs.wait(lambda: gcs.get("HEARTBEAT").custom_mode == STABILIZE, 5.0, "STABILIZE in the heartbeat")
