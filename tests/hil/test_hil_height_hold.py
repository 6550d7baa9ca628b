"""SURFTRAK in the loop, shortened: the height-hold scenario's first 50 m of judged track over the sloped,
rippled bottom, judged on sitl's true height (tools.height_hold). The full run is
`auv run --scenario height-hold` (200 m, docs/EXPERIMENTS.md)."""

from __future__ import annotations

from tools.experiments import shortened
from tools.scenario import run_scenario


def test_surftrak_holds_three_metres_over_the_bottom_on_truth(tmp_path):
    res = run_scenario(shortened("height-hold", 135.0, tmp_path, track_m=50.0,
                                 limits={"rms_m": 0.3, "min_height_m": 1.5, "relief_min_m": 2.0}),
                       wall_timeout_s=300)
    assert res["ok"], res["failures"]
    assert res["track_m"] >= 49.0 and res["relief_m"] >= 2.0       # the bottom moved under it
    assert res["height_rms_m"] <= 0.3 and res["height_min_m"] >= 1.5


def test_lost_range_holds_the_depth_on_truth_and_says_so(tmp_path):
    import yaml

    path = shortened("height-hold", 100.0, tmp_path, lost_at_s=40.0, restored_at_s=60.0, depth_tol_m=0.25,
                     settle_s=20.0)
    doc = yaml.safe_load(path.read_text())
    doc["faults"] += [{"time_s": 40.0, "param": "SIM_DVL_DROP", "value": 1},
                      {"time_s": 60.0, "param": "SIM_DVL_DROP", "value": 0}]
    doc["judge"] = "tools.height_hold.judge_range_lost"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    res = run_scenario(path, wall_timeout_s=300)
    assert res["ok"], res["failures"]
    assert res["lost_depth_max_m"] <= res["held_depth_m"] + 0.25, res
