"""Faults injected by sitl's SIM_* schedule (params/scenarios/fault-campaign.yaml) and by the bench
(GCS heartbeat, sim link) are diagnosed by the autopilot in time, cleared, and survived; never
deeper than the depth limit (ground truth). The checks are the bench's own (tools/bench/faults.py):
what fails here fails `auv bench robustness`."""

from tools.bench.faults import fault_detection
from tools.scenario import load_scenario, resolve, run_scenario

LINK_FAULTS = {"GCS heartbeat lost", "sim link lost"}


def test_every_injected_fault_is_diagnosed_in_time_and_clears():
    result = fault_detection(gcs_timeout_s=2.5)                  # above the 1 Hz heartbeat
    expected = {e["name"] for e in load_scenario(resolve("fault-campaign")).extra["expect"]} | LINK_FAULTS
    rows = {r["name"]: r for r in result["faults"]}
    assert set(rows) == expected and result["faults_injected"] == len(expected) == 12
    assert result["failures"] == [], (result["failures"], result["statustexts"])
    # What the failures above cover, spelled out: each one detected within its limit and cleared.
    assert result["faults_detected"] == result["faults_injected"]
    assert all(r["latency_s"] <= r["limit_s"] and r["cleared"] for r in result["faults"])
    assert result["sitl_param_changes"] == result["schedule_changes"] == 20      # the schedule reached sitl
    assert result["max_depth_m"] <= result["depth_limit_m"]                     # from ground truth


def test_baro_dropout_scenario_passes_its_faults_to_sitl():
    result = run_scenario("baro-dropout")
    assert result["ok"], result["failures"]
    assert result["sitl"]["param_changes"] == 2                    # the inline schedule reached sitl
