"""HIL-style: both real processes in lockstep on free loopback ports, driven
over MAVLink, judged from sitl's ground truth."""

import json
import math
import subprocess
import sys

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from tools.harness import REPO, Rig, RigOptions

DEPTH_M = 5.0
HEADING_DEG = 90.0


@pytest.fixture(scope="module")
def dive(tmp_path_factory):
    tlog = tmp_path_factory.mktemp("dive") / "dive.tlog"
    opts = RigOptions(duration_s=90.0, tlog=tlog, params={"DH_DEPTH_M": DEPTH_M, "DH_HEADING_DEG": HEADING_DEG})
    with Rig(opts) as rig:
        gcs = rig.gcs
        gcs.wait_autopilot()
        refused = gcs.set_mode(99)
        rig.arm_when_ready()
        accepted = gcs.set_mode(2)
        rig.run_until(90.0, wall_timeout_s=120)
        stats = rig.wait_sitl()
        heartbeat = gcs.get("HEARTBEAT")
        position = gcs.get("GLOBAL_POSITION_INT")
        texts = list(gcs.statustexts)
    return {"rig": rig, "stats": stats, "refused": refused, "accepted": accepted, "heartbeat": heartbeat,
            "position": position, "texts": texts, "tlog": tlog}


def test_depth_and_heading_hold_from_ground_truth(dive):
    truth = [s for s in dive["rig"].truth if s[0] >= 60.0]
    assert truth and truth[-1][0] >= 89.9
    worst_depth = max(abs(d - DEPTH_M) for _, d, _ in truth)
    worst_heading = max(abs((math.degrees(y) - HEADING_DEG + 180) % 360 - 180) for _, _, y in truth)
    assert worst_depth <= 0.2, worst_depth
    assert worst_heading <= 3.0, worst_heading
    assert dive["stats"]["lockstep_timeouts"] == 0


def test_modes_and_identity_on_the_gcs_link(dive):
    assert dive["refused"] == mavlink.MAV_RESULT_DENIED
    assert dive["accepted"] == mavlink.MAV_RESULT_ACCEPTED
    hb = dive["heartbeat"]
    assert hb.type == mavlink.MAV_TYPE_SUBMARINE and hb.autopilot == mavlink.MAV_AUTOPILOT_GENERIC
    assert hb.custom_mode == 2 and hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.get_srcComponent() == mavlink.MAV_COMP_ID_AUTOPILOT1
    # ArduSub convention: depth is negative relative altitude.
    assert dive["position"].relative_alt == pytest.approx(-DEPTH_M * 1000, abs=300)
    assert "Armed" in dive["texts"] and "Mode ALT_HOLD" in dive["texts"]


def test_tlog_is_readable_by_pymavlink(dive):
    log = mavutil.mavlink_connection(str(dive["tlog"]))
    kinds = set()
    while True:
        m = log.recv_match()
        if m is None:
            break
        kinds.add(m.get_type())
    assert {"HEARTBEAT", "ATTITUDE", "GLOBAL_POSITION_INT", "SYS_STATUS", "HIL_STATE_QUATERNION"} <= kinds


def test_arm_refused_without_navigation():
    # No sitl frames: the navigation never initialises, so the pre-arm check must refuse.
    with Rig(RigOptions()) as rig:
        rig.sitl.terminate()
        rig.sitl.wait()
        rig.gcs.wait_autopilot()
        assert rig.gcs.arm() == mavlink.MAV_RESULT_DENIED
        rig.gcs.poll(0.2)
        assert any("PreArm" in t for t in rig.gcs.statustexts)
        assert rig.gcs.command(mavlink.MAV_CMD_DO_FLIGHTTERMINATION, 1) == mavlink.MAV_RESULT_UNSUPPORTED


def test_auv_run_json_contract(tmp_path):
    out = subprocess.run([sys.executable, "-m", "tools", "run", "--duration", "60", "--json",
                          "--tlog", str(tmp_path / "run.tlog")], cwd=REPO, capture_output=True, text=True, timeout=300)
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    for key in ("sim_time_s", "wall_time_s", "realtime_factor", "depth_error_m", "heading_error_deg",
                "lockstep_timeouts", "ok"):
        assert key in summary
    assert summary["ok"] is True and out.returncode == 0
    assert summary["depth_error_m"] <= 0.2 and summary["heading_error_deg"] <= 3.0
    assert summary["sim_time_s"] == pytest.approx(60.0, abs=0.1)
