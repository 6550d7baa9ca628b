"""The fault campaign's judging (tools/bench/faults.py) and the robustness checks, without processes:
labels matched exactly, rows from texts, and every check of a bench counted in its ``ok``."""

import copy
import math

from pymavlink.dialects.v20 import common as mavlink

from tools.bench.faults import announces, campaign_failures, fault_rows, fault_windows, row_failures
from tools.bench.fuzz import campaign_failures as fuzz_failures
from tools.scenario import load_scenario, resolve

GYRO = {"name": "gyro stuck", "param": "SIM_GYR_STUCK", "label": "IMU", "health": "3D_GYRO"}
SPIKE = {"name": "IMU spike", "param": "SIM_GYR_BIASX", "label": "IMU spike"}
THRUSTER = {"name": "one thruster lost", "param": "SIM_THR5_EFF", "label": "thruster", "detail": True,
            "limit_s": 4.0}


def _schedule(*entries):
    return [{"time_s": t, "param": p, "value": v} for t, p, v in entries]


def test_a_label_is_matched_exactly_not_by_prefix():
    assert announces("Failsafe: IMU (warn)", "IMU")
    assert not announces("Failsafe: IMU spike (warn)", "IMU")           # "IMU" is not "IMU spike"
    assert announces("Failsafe: IMU spike (warn)", "IMU spike")
    assert not announces("Failsafe: compass (warn)", "IMU")
    assert not announces("Cleared: IMU", "IMU")
    # Only a fault whose text carries a detail (the thruster's axis and residual) may have one.
    assert announces("Failsafe: thruster heave -45% (warn)", "thruster", detail=True)
    assert not announces("Failsafe: thruster heave -45% (warn)", "thruster")
    assert not announces("Failsafe: thrusters (warn)", "thruster", detail=True)


def test_an_imu_spike_does_not_count_as_the_gyro_fault():
    # A stuck gyro the autopilot never announced, and a spike right inside its window: with the old
    # prefix match ("Failsafe: IMU" starts "Failsafe: IMU spike") the gyro would count as detected.
    windows = fault_windows([GYRO], _schedule((20.0, "SIM_GYR_STUCK", 1), (25.0, "SIM_GYR_STUCK", 0)))
    texts = [(20.3, "Failsafe: IMU spike (warn)"), (23.0, "Cleared: IMU spike")]
    row, = fault_rows(windows, texts, health=[(21.0, 0)])
    assert not row["detected"] and row["latency_s"] is None and not row["cleared"]
    assert any("gyro stuck: not detected" in f for f in row_failures([row]))
    old_prefix_match = [ts for ts, text in texts if text.startswith(f"Failsafe: {GYRO['label']}")]
    assert old_prefix_match                                             # what the exact match refuses


def test_rows_time_detection_clearing_health_and_false_alarms():
    expect = [SPIKE, GYRO, THRUSTER]
    schedule = _schedule((10.0, "SIM_GYR_BIASX", 3.0), (10.04, "SIM_GYR_BIASX", 0.0),
                         (20.0, "SIM_GYR_STUCK", 1), (25.0, "SIM_GYR_STUCK", 0),
                         (30.0, "SIM_THR5_EFF", 0.0), (40.0, "SIM_THR5_EFF", 1.0))
    texts = [(10.02, "Failsafe: IMU spike (warn)"), (12.1, "Cleared: IMU spike"),
             (16.0, "Failsafe: compass (warn)"),                        # nothing scheduled: a false alarm
             (20.4, "Failsafe: IMU (warn)"), (27.0, "Cleared: IMU"),
             (32.5, "Failsafe: thruster heave -48% (warn)"), (41.0, "Cleared: thruster")]
    health = [(19.0, 0xFFFF), (21.0, 0xFFFF & ~mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO)]
    rows = {r["name"]: r for r in fault_rows(fault_windows(expect, schedule), texts, health)}
    spike, gyro, thr = rows["IMU spike"], rows["gyro stuck"], rows["one thruster lost"]
    assert spike["detected"] and math.isclose(spike["latency_s"], 0.02) and spike["cleared"]
    assert gyro["detected"] and math.isclose(gyro["latency_s"], 0.4) and gyro["health_bit_cleared"]
    assert gyro["false_alarms_before"] == ["Failsafe: compass (warn)"]
    assert thr["detected"] and math.isclose(thr["latency_s"], 2.5) and thr["cleared"]   # within its 4 s
    assert row_failures(list(rows.values())) == ["gyro stuck: false alarms before it: ['Failsafe: compass (warn)']"]
    thr_late = fault_rows(fault_windows([THRUSTER], schedule), [(34.5, "Failsafe: thruster heave -48% (warn)")], [])
    assert "one thruster lost: detected after 4.50 s > 4 s" in row_failures(thr_late)


def test_the_shipped_campaign_schedules_each_expected_fault_once():
    sc = load_scenario(resolve("fault-campaign"))
    windows = fault_windows(sc.extra["expect"], sc.faults)
    assert len(windows) == 10 and len(sc.faults) == 20
    for (_, end, _), (start, _, _) in zip(windows, windows[1:], strict=False):
        assert start - end >= 5.0                                       # each cleared before the next
    step = next(a for a in sc.actions if a.kind == "param")
    thruster = next(w for w in windows if w[2]["label"] == "thruster")
    assert 0 < thruster[0] - step.at_s <= 0.5                           # the depth step just before it
    assert sc.duration_s > windows[-1][1] + 3.0                         # time to clear the last one


def test_campaign_checks_include_depth_and_the_schedule():
    good = {"faults": [], "sitl_param_changes": 20, "schedule_changes": 20, "max_depth_error_with_faults_m": 0.1,
            "max_depth_m": 12.0, "depth_limit_m": 20.0}
    assert campaign_failures(good, 0.3) == []
    for key, bad in (("sitl_param_changes", 19), ("max_depth_error_with_faults_m", 0.5),
                     ("max_depth_error_with_faults_m", math.nan), ("max_depth_m", 20.5)):
        assert len(campaign_failures(dict(good, **{key: bad}), 0.3)) == 1, key


FUZZ_OK = {
    "crashes": 0, "heartbeat_after": True, "after_error": "", "stalled_after": False, "streams_after": True,
    "ack_after": 0, "task_errors": 0, "mode_before": 2, "armed_before": True, "mode_after": 2, "armed_after": True,
    "params_before": {"DH_DEPTH_M": 5.0}, "params_after": {"DH_DEPTH_M": 5.0}, "mission_count_before": 0,
    "mission_count_after": 0, "sitl_bad_packets": 0, "max_depth_error_during_fuzz_m": 0.05,
    "fuzz": {"gcs": {"sent": 3000}, "sim": {"sent": 3000}}, "gcs_bad_packets": 900, "sim_bad_packets": 800,
    "gcs_dropped": 0, "sim_dropped": 0,
    "sys_status_drop_count": 5, "refused_frames": 40,
}
FUZZ_BROKEN = [("crashes", 1), ("heartbeat_after", False), ("stalled_after", True), ("streams_after", False),
               ("ack_after", 2), ("task_errors", 3), ("mode_before", 0), ("armed_after", False), ("mode_after", 0),
               ("params_after", {"DH_DEPTH_M": math.inf}), ("mission_count_after", 1), ("sitl_bad_packets", 1),
               ("max_depth_error_during_fuzz_m", 0.3), ("fuzz", {"gcs": {"sent": 2999}, "sim": {"sent": 3000}}),
               ("gcs_bad_packets", 299), ("sim_bad_packets", None), ("sys_status_drop_count", 0),
               ("refused_frames", 10)]


def test_every_fuzz_check_of_its_test_fails_the_bench():
    # One broken figure at a time, each an assertion of tests/hil/test_hil_robust_fuzz.py.
    assert fuzz_failures(FUZZ_OK, 3000) == []
    for key, bad in FUZZ_BROKEN:
        c = copy.deepcopy(FUZZ_OK)
        c[key] = bad
        assert fuzz_failures(c, 3000), key
