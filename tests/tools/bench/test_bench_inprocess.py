"""The loop bench's one-process peer flies the real autopilot (else wire_ratio compares nothing)."""

import math

import numpy as np

from sitl.dynamics import quat_to_euler
from tools.bench.inprocess import InProcessLoop


def test_in_process_loop_arms_dives_and_holds_heading_with_no_task_error():
    loop = InProcessLoop(seed=3)
    assert loop.hold(4.0, 90.0)
    ap = loop.autopilot
    assert ap.modes.armed and ap.modes.mode.name == "ALT_HOLD"
    for _ in range(90 * 50):
        loop.step()
    assert abs(loop.depth_m - 4.0) < 0.3, loop.depth_m
    yaw_deg = math.degrees(quat_to_euler(np.asarray(loop.sim.x[3:7]))[2])      # ground truth
    assert abs((yaw_deg - 90.0 + 180.0) % 360.0 - 180.0) < 5.0, yaw_deg
    assert all(t["errors"] == 0 for t in ap.scheduler.report()["tasks"].values())
