"""Missions flown end to end over MAVLink (upload, arm, AUTO), judged from sitl's ground truth.

`auv run --mission FILE` and `auv run --scenario lawnmower` as a person runs
them (subprocesses), with their JSON contracts and pass criteria.
"""

import json
import subprocess
import sys

import pytest

from tools.harness import REPO
from tools.mavclient import mission_item
from tools.mission_run import tracking_figures
from tools.scenarios_lawnmower import CRITERIA, lawnmower_mission, lawnmower_waypoints_ne

SHORT = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t63.44\t10.4\t0\t1
1\t0\t3\t16\t0\t0\t0\t0\t63.44009\t10.4\t-3\t1
2\t0\t3\t16\t0\t0\t0\t0\t63.44009\t10.40015\t-3\t1
"""


def auv_run(*args, timeout=400):
    out = subprocess.run([sys.executable, "-m", "tools", "run", *args, "--json"], cwd=REPO, capture_output=True,
                         text=True, timeout=timeout)
    return out.returncode, json.loads(out.stdout.strip().splitlines()[-1]), out.stderr


def test_auv_run_mission_file(tmp_path):
    path = tmp_path / "short.waypoints"
    path.write_text(SHORT)
    code, s, err = auv_run("--mission", str(path), "--tlog", str(tmp_path / "m.tlog"))
    assert code == 0, err
    assert s["ok"] is True and s["mission_complete"] is True
    assert s["waypoints_total"] == 2 and s["waypoints_reached"] == 2 and s["reached_seq"] == [1, 2]
    assert s["cross_track_mae_m"] < 3.0 and s["samples"] > 50          # one 16 m leg after a 90 deg turn
    # NAV_CONTROLLER_OUTPUT as ArduSub streams it: distance and bearing to the target, cross-track.
    from pymavlink import mavutil
    log = mavutil.mavlink_connection(str(tmp_path / "m.tlog"), dialect="ardupilotmega")
    nco = []
    while (m := log.recv_match(type="NAV_CONTROLLER_OUTPUT", blocking=False)) is not None:
        nco.append(m)
    assert len(nco) > 20
    assert max(m.wp_dist for m in nco) >= 9 and min(m.wp_dist for m in nco) <= 3   # 10 m north, then east
    assert {m.target_bearing for m in nco if m.wp_dist > 5} & set(range(80, 100))   # the east leg's target
    assert max(abs(m.xtrack_error) for m in nco) > 0.1 and all(abs(m.xtrack_error) < 20 for m in nco)
    # A time limit too short to get there is a failure, with a non-zero exit.
    code, s, _ = auv_run("--mission", str(path), "--time-limit", "5", "--tlog", str(tmp_path / "n.tlog"))
    assert code == 1 and s["ok"] is False and s["waypoints_reached"] == 0 and "waypoints" in s["failed"]


def test_the_readme_mission_flies(tmp_path):
    """The README's main job: the shipped mission file, every waypoint in order, then the surface."""
    code, s, err = auv_run("--mission", str(REPO / "params" / "missions" / "box.waypoints"),
                           "--tlog", str(tmp_path / "box.tlog"))
    assert code == 0 and s["ok"], err
    assert s["reached_seq"] == [2, 3, 4, 5, 6] and s["mission_complete"]
    assert s["depth_rms_m"] < 0.2 and s["nav_error_mean_m"] < 0.6


def test_lawnmower_survey_in_a_cross_current_meets_the_issue_criteria(tmp_path):
    """The issue's scenario as a person runs it: 10 waypoints at 10 m, 1 knot, 0.3 m/s across the lanes,
    judged from ground truth: every MISSION_ITEM_REACHED in order, cross-track MAE <= 0.5 m, depth
    RMS <= 0.1 m. Guidance and the heading loop act on the state one thrust delay ahead
    (docs/MISSIONS.md); without that the same run gives 1.4 m (docs/CLIENTS.md)."""
    code, s, err = auv_run("--scenario", "lawnmower", "--tlog", str(tmp_path / "lawn.tlog"))
    for key in ("waypoints_reached", "waypoints_total", "cross_track_mae_m", "depth_rms_m", "ok", "law",
                "current_applied"):
        assert key in s
    assert s["current_applied"] and s["current_ned_m_s"] == [0.0, 0.3, 0.0]
    assert s["waypoints_total"] == 10 and s["reached_seq"] == list(range(2, 12)), s["reached_seq"]
    assert s["reached_in_order"] and s["mission_complete"]
    assert s["depth_rms_m"] <= CRITERIA["depth_rms_m"]
    assert s["nav_error_mean_m"] <= 0.6, s["nav_error_mean_m"]          # GPS averaged at the surface, then DVL
    assert s["cross_track_mae_m"] <= CRITERIA["cross_track_mae_m"], s["cross_track_mae_legs_m"]
    assert code == 0 and s["ok"], err


NOMINAL_SURVEY_S = 365.0     # the survey on the plant as described (seed 3, no --perturb; docs/EXPERIMENTS.md)


def test_a_plant_whose_thrust_comes_late_is_flown_in_the_nominal_time(tmp_path):
    """Plant draw 3 has a 3.41 s dead time where the vehicle description says 3.0 s: with the
    predictor on the described delay its path-following loop rang through every lane and the survey
    took 461 s (docs/EXPERIMENTS.md, issue 12). The thrust-delay scan (adaptive/thrust_delay.py)
    finds the plant's delay in flight and the predictor flies it: within 1.2x the nominal time."""
    from tools.experiments import read_named

    tlog = tmp_path / "late.tlog"
    code, s, err = auv_run("--scenario", "lawnmower", "--seed", "3", "--perturb", "--tlog", str(tlog))
    assert s["reached_in_order"] and s["mission_complete"], err
    assert s["mission_time_s"] <= 1.2 * NOMINAL_SURVEY_S, s["mission_time_s"]
    named = read_named(str(tlog), {"delay_s", "IDT_D_S", "IDT_OK"})
    plant_delay_s = float(named["delay_s"].v[0])                        # sitl's drawn plant (monitor link)
    assert abs(plant_delay_s - 3.0) > 0.3                                # a draw far from the description
    assert named["IDT_OK"].v[-1] == 1.0
    assert named["IDT_D_S"].v[-1] == pytest.approx(plant_delay_s + 0.1, abs=0.15)   # + the 0.1 s rotor lag


def test_lawnmower_layout_and_figures_without_processes():
    pts = lawnmower_waypoints_ne()
    assert len(pts) == 10 and len({e for _, e in pts}) == 5                  # 5 lanes, 2 ends each
    items = lawnmower_mission()
    assert [it.command for it in items[:2]] == [16, 178] and items[0].frame == 0   # home, then 1 knot
    assert items[1].param2 == pytest.approx(0.514) and all(it.z == -10.0 for it in items[2:])
    # tracking_figures: a vehicle 0.5 m right of a north-going leg at 10.1 m depth.
    from autopilot.guidance.geo import LocalFrame
    f = LocalFrame(63.44, 10.40)
    a, b = mission_item(1, 16, *f.to_geo(0, 0), -10.0), mission_item(2, 16, *f.to_geo(20, 0), -10.0)
    truth = [(t, *f.to_geo(t, 0.5), 10.1) for t in range(0, 20)]
    fig = tracking_figures(truth, [(0.0, 1), (20.0, 2)], [a, b], f)
    assert fig["cross_track_mae_m"] == pytest.approx(0.5, abs=1e-3) and fig["depth_rms_m"] == pytest.approx(0.1)
