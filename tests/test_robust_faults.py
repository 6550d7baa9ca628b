"""Faults injected by sitl's SIM_* schedule are diagnosed by the autopilot and survived."""

from tools.bench.robustness import FAULTS, fault_detection
from tools.scenario import run_scenario

SENSOR_FAULTS = [f for f in FAULTS if f[3] != "thruster"]


def test_every_injected_sensor_fault_is_diagnosed_and_clears():
    result = fault_detection(faults=SENSOR_FAULTS)
    assert result["faults_injected"] == len(SENSOR_FAULTS)
    assert result["sitl_param_changes"] == 2 * len(SENSOR_FAULTS)        # the schedule reached sitl
    for row in result["faults"]:
        assert row["detected"] and row["latency_s"] <= 5.0, (row, result["statustexts"])
        assert row["health_bit_cleared"] and row["cleared"], row
        assert not row["false_alarms_before"], row
    assert result["faults_detected"] == len(SENSOR_FAULTS)
    assert result["max_depth_error_with_faults_m"] <= 0.3


def test_baro_dropout_scenario_passes_its_faults_to_sitl():
    result = run_scenario("baro-dropout")
    assert result["ok"], result["failures"]
    assert result["sitl"]["param_changes"] == 2                    # the inline schedule reached sitl
