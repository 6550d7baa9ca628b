"""Faults injected by sitl's SIM_* schedule (and by the test: GCS heartbeat, sim link) are diagnosed
by the autopilot within 1 s, cleared, and survived; never deeper than the depth limit (ground truth)."""

from tools.bench.robustness import FAULTS, fault_detection
from tools.scenario import run_scenario

REQUIRED = {"depth sensor stuck", "depth sensor dropout", "compass dropout", "DVL loss of lock", "DVL dropout",
            "IMU spike", "one thruster lost", "GCS heartbeat lost", "sim link lost"}


def test_every_injected_fault_is_diagnosed_within_a_second_and_clears():
    # The list (the benchmark adds a stuck compass, a stuck gyro, an accelerometer dropout).
    faults = [f for f in FAULTS if f.name in REQUIRED]
    result = fault_detection(faults=faults, gcs_timeout_s=2.5)   # above the 1 Hz heartbeat
    rows = {r["name"]: r for r in result["faults"]}
    assert set(rows) == REQUIRED and result["faults_injected"] == len(REQUIRED)
    assert result["sitl_param_changes"] == result["schedule_changes"]       # the schedule reached sitl
    for row in result["faults"]:
        assert row["detected"] and row["latency_s"] <= 1.0, (row, result["statustexts"])
        assert row["cleared"] and not row["false_alarms_before"], (row, result["statustexts"])
        assert row.get("health_bit_cleared", True), row                     # the sensor's SYS_STATUS bit too
    assert result["faults_detected"] == result["faults_injected"]
    assert result["max_depth_error_with_faults_m"] <= 0.3
    assert result["max_depth_m"] <= result["depth_limit_m"]                 # from ground truth


def test_baro_dropout_scenario_passes_its_faults_to_sitl():
    result = run_scenario("baro-dropout")
    assert result["ok"], result["failures"]
    assert result["sitl"]["param_changes"] == 2                    # the inline schedule reached sitl
