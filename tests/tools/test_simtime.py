"""Reproducible runs: ground-station actions on simulated time (tools/simtime.py, auv-sitl --hold).

Each test makes the ground station slow on purpose in one of the two runs (wall-clock
sleeps before its actions): with actions on the wall clock the sleeps would move them by
several simulated seconds, so the truth logs would differ.
"""

from __future__ import annotations

import time

from tools.harness import Rig, RigOptions
from tools.mavclient import VehicleClient
from tools.scenario import run as scenario
from tools.scenarios_lawnmower import run_lawnmower
from tools.simtime import START_HELD, SimClock
from tools.tlog import tlog_messages

DIVE = """\
name: actions-dive
duration_s: 20
params: {DH_DEPTH_M: 2.0, DH_HEADING_DEG: 30.0}
actions:
  - {at_s: 0, arm: true}
  - {at_s: 0, mode: ALT_HOLD}
  - {at_s: 6, param: {DH_HEADING_DEG: 80.0}}
  - {at_s: 11, param: {DH_DEPTH_M: 3.0}}
  - {at_s: 15, mode: STABILIZE}
pass:
  - sim_time_s: {min: 19.9}
"""


def truth_log(tlog) -> list[bytes]:
    """sitl's ground truth in a tlog: each HIL_STATE_QUATERNION's payload, bit for bit."""
    return [bytes(m.get_payload()) for m in tlog_messages(tlog, "HIL_STATE_QUATERNION") if m.get_srcComponent() == 200]


def test_a_scenario_run_twice_gives_the_same_truth_bit_for_bit(tmp_path, monkeypatch):
    path = tmp_path / "dive.yaml"
    path.write_text(DIVE)
    first = scenario.run_scenario(path, tlog=tmp_path / "a.tlog", seed=3)
    perform = scenario.perform

    def slow_perform(rig, action, clock):
        time.sleep(0.4)                      # a loaded ground station: ~10-40 simulated s at lockstep speed
        return perform(rig, action, clock)

    monkeypatch.setattr(scenario, "perform", slow_perform)
    second = scenario.run_scenario(path, tlog=tmp_path / "b.tlog", seed=3)
    assert first["ok"] and second["ok"], (first["failures"], second["failures"])
    assert [a["done_at_s"] for a in first["actions"]] == [a["done_at_s"] for a in second["actions"]]
    a, b = truth_log(tmp_path / "a.tlog"), truth_log(tmp_path / "b.tlog")
    assert len(a) > 190 and a == b
    other = scenario.run_scenario(path, tlog=tmp_path / "c.tlog", seed=4)   # the comparison can fail
    assert other["ok"] and truth_log(tmp_path / "c.tlog") != a


def test_a_hold_stops_the_clock_without_losing_the_sim_link(tmp_path):
    opts = RigOptions(duration_s=10.0, sitl_args=list(START_HELD), tlog=tmp_path / "hold.tlog")
    with Rig(opts) as rig:
        clock = SimClock(rig)
        rig.gcs.wait_autopilot(60.0)
        assert clock.hold_at(2.01) == 2.02               # the first frame (50 Hz) at or after the time asked
        t_held = rig.sim_time_s()
        deadline = time.monotonic() + 1.5                # twice the autopilot's SIM_LINK_TMO_S
        while time.monotonic() < deadline:
            rig.gcs.poll(0.05)
        assert rig.sim_time_s() == t_held <= 2.02
        clock.release()
        rig.run_until(10.0, wall_timeout_s=120)
        rig.wait_sitl()
    assert rig.sim_time_s() >= 9.99
    assert not any("Sim link lost" in t for t in rig.gcs.statustexts), rig.gcs.statustexts


def test_the_lawnmower_run_twice_gives_the_same_survey(tmp_path, monkeypatch):
    # sitl's lockstep gives up on a reply after --timeout (0.5 s of wall time) and steps on without it:
    # a loaded CI machine stalling the autopilot that long would break the repetition, not the code.
    layout = {"lanes": 1, "lane_m": 10.0, "sitl_args": ("--timeout", "5")}
    first = run_lawnmower(seed=1, tlog=tmp_path / "a.tlog", **layout)
    upload = VehicleClient.mission_upload

    def slow_upload(self, *args, **kw):
        time.sleep(0.5)
        return upload(self, *args, **kw)

    monkeypatch.setattr(VehicleClient, "mission_upload", slow_upload)
    second = run_lawnmower(seed=1, tlog=tmp_path / "b.tlog", **layout)
    assert first["lockstep_timeouts"] == second["lockstep_timeouts"] == 0
    for key in ("reached_seq", "mission_time_s", "cross_track_mae_m", "depth_rms_m", "nav_error_at_auto_m"):
        assert first[key] == second[key], key
    a, b = truth_log(tmp_path / "a.tlog"), truth_log(tmp_path / "b.tlog")
    n = min(len(a), len(b))                              # the run stops on the wall clock after the end
    assert n > 1000 and a[:n] == b[:n]
