"""Sensor faults injected by sitl's SIM_* schedule are seen by the autopilot and survived."""

from tools.bench.robustness import FAULTS, fault_detection
from tools.scenario import run_scenario


def test_every_injected_sensor_fault_is_reported_and_clears():
    result = fault_detection()
    assert result["faults_injected"] == len(FAULTS) and result["sitl_param_changes"] == 2 * len(FAULTS)
    for row in result["faults"]:
        assert row["healthy_before"], row
        assert row["detected"] and row["latency_s"] <= 3.0, row       # SYS_STATUS is 1 Hz: 1-2 s
        assert row["recovered"], row
    assert result["faults_detected"] == len(FAULTS)
    assert result["max_depth_error_with_faults_m"] <= 0.3


def test_baro_dropout_scenario_passes_its_faults_to_sitl():
    result = run_scenario("baro-dropout")
    assert result["ok"], result["failures"]
    assert result["sitl"]["param_changes"] == 2                    # the inline schedule reached sitl
