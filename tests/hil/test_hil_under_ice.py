"""Under the ice in the loop, shortened: the real sitl and autopilot, launched in a hole, 85 m north at 6.5 m
under level ice with one ridge whose 8 m keel reaches below the hull's top (without the ice guard the vehicle
hits it), then a SURFACE command under the ice (straight up would be a contact and a surfacing under the ice).
Judged on sitl's ground truth (tools.under_ice): no contact, surfaced only in open water, and at the end;
the SURFACE redirect and the guard said. The full run is `auv run --scenario under-ice` (docs/EXPERIMENTS.md)."""

from __future__ import annotations

import yaml

from tools.scenario import resolve, run_scenario

CANOPY = """draft_m 1.5
hole 0 0 15
ridge 55 -60 55 60 8 60            # flanks 30 m wide: the sonar sees the keel coming up above it
transponder 0 0 2
"""


def test_under_ice_no_contact_and_surfaces_only_in_the_hole_on_truth(tmp_path):
    ice = tmp_path / "short.ice"
    ice.write_text(CANOPY)
    doc = yaml.safe_load(resolve("under-ice").read_text())
    doc.update(duration_s=620.0, sitl_args=["--ice", str(ice)], faults=[])
    doc["params"].update(DH_DEPTH_M=6.5)                   # the hull's top at 6.15 m, the keel at 8 m
    doc["actions"] = [{"at_s": 0, "arm": True}, {"at_s": 0, "mode": "ALT_HOLD"},
                      {"at_s": 60, "param": {"DH_SPEED_M_S": 0.5}}, {"at_s": 240, "mode": "SURFACE"}]
    doc["experiment"].update(transect_m=80.0, reports=["Under ice: SURFACE becomes ICE_RETURN", "Ice return:",
                                                        "m above: kept below"])
    path = tmp_path / "under-ice-short.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    res = run_scenario(path, wall_timeout_s=480)           # 72 s of wall time on a quiet machine
    assert res["ok"], res["failures"]
    assert res["contacts"] == 0 and res["sitl"]["ice_contacts"] == 0
    assert res["deepest_keel_m"] > 7.5 and res["min_clearance_m"] > 0.0     # it passed under the keel, clear
    assert res["surfaced_under_ice_samples"] == 0 and res["final_draft_m"] == 0.0 and res["final_depth_m"] < 1.0
