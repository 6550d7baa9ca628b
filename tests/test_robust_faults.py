"""Faults injected by sitl's SIM_* schedule are diagnosed by the autopilot and survived."""

from tools.bench.robustness import FAULTS, fault_detection
from tools.scenario import run_scenario

def test_every_injected_fault_is_diagnosed_and_clears():
    # Pressure dropout, stuck compass, stuck gyro, accelerometer dropout, a lost vertical thruster.
    result = fault_detection(faults=FAULTS)
    assert result["faults_injected"] == len(FAULTS)
    assert result["sitl_param_changes"] == 2 * len(FAULTS)              # the schedule reached sitl
    for row in result["faults"]:
        assert row["detected"] and row["latency_s"] <= 5.0, (row, result["statustexts"])
        assert row["cleared"] and not row["false_alarms_before"], row
        assert row.get("health_bit_cleared", True), row                 # the sensor's SYS_STATUS bit too
    assert result["faults_detected"] == len(FAULTS)
    assert result["max_depth_error_with_faults_m"] <= 0.3


def test_baro_dropout_scenario_passes_its_faults_to_sitl():
    result = run_scenario("baro-dropout")
    assert result["ok"], result["failures"]
    assert result["sitl"]["param_changes"] == 2                    # the inline schedule reached sitl
