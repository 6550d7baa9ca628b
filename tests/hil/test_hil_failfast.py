"""Fail fast with the real reason: a child that exits during start-up is reported at once with its
exit status and its own words; a mission the vehicle refuses is reported with the MAV_MISSION
result and the item, with a non-zero exit. Every `auv run` writes a tlog, a refused mission too."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from pymavlink import mavutil

from tools.harness import REPO, ChildExited, Rig, RigOptions


def auv(*args, cwd, timeout=300):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-m", "tools", *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_auv_run_reports_sitl_exiting_at_start_up(tmp_path):
    out = auv("run", "--vehicle", "no-such-vehicle", "--json", cwd=tmp_path)
    assert out.returncode == 2
    assert "auv-sitl exited during start-up with status 2" in out.stderr, out.stderr
    assert "no-such-vehicle.yaml" in out.stderr                    # sitl's own words, not a heartbeat timeout
    assert "timed out" not in out.stderr


def test_rig_reports_the_autopilot_exiting_at_start_up():
    rig = Rig(RigOptions(params={"NO_SUCH_PARAM": 1.0}))
    with pytest.raises(ChildExited) as info:
        with rig:
            rig.arm_when_ready(timeout_s=120)
    assert info.value.name == "auv-autopilot" and info.value.status == 2
    assert any("NO_SUCH_PARAM" in line for line in info.value.stderr_tail), info.value.stderr_tail


def test_a_refused_mission_names_result_and_item_and_still_logs(tmp_path):
    path = tmp_path / "bad.waypoints"
    path.write_text("QGC WPL 110\n"
                    "0\t1\t0\t16\t0\t0\t0\t0\t63.44\t10.4\t0\t1\n"
                    "1\t0\t3\t16\t0\t0\t0\t0\t63.4401\t10.4\t-3\t1\n"
                    "2\t0\t3\t16\t0\t0\t0\t0\tnan\t10.4\t-3\t1\n")
    out = auv("run", "--mission", str(path), "--json", cwd=tmp_path)       # no --tlog: the default log
    assert out.returncode != 0
    assert "MAV_MISSION_INVALID_PARAM5_X at item 2" in out.stderr, out.stderr
    assert "NAV_WAYPOINT" in out.stderr
    logs = list((tmp_path / "logs").glob("run-*.tlog"))
    assert len(logs) == 1
    log = mavutil.mavlink_connection(str(logs[0]))
    assert log.recv_match(type="HEARTBEAT", blocking=False) is not None


def test_a_scenario_stops_at_once_with_the_childs_reason(tmp_path):
    from tools.scenario import run_scenario

    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\nvehicle: no-such-vehicle\nduration_s: 5\nactions:\n  - {at_s: 0, arm: true}\n")
    result = run_scenario(path, tlog=str(tmp_path / "bad.tlog"))
    assert result["ok"] is False
    assert "auv-sitl exited during start-up with status 2" in result["failures"][0], result["failures"]
    assert "no-such-vehicle.yaml" in result["failures"][0]
