# The fault campaign of `auv bench robustness` (tools/bench/faults.py, docs/ROBUSTNESS.md):
# ALT_HOLD at 5 m / 90 deg while sitl's SIM_* faults come one at a time, each
# cleared before the next (5 s apart: FS_CLEAR_S, 2 s, plus a margin). A fault is
# detected when the autopilot announces exactly its label ("Failsafe: <label>
# (<action>)"); its latency is that STATUSTEXT's simulated time (ground truth every
# frame, --truth-rate 50) minus the fault's onset. Every failsafe action is set to
# warn so the dive goes on and each fault can be timed in turn (the defaults cut
# thrust or surface, docs/FAULTS.md). Sensors as in the vehicle file: pressure
# 20 Hz, compass 30 Hz, IMU 50 Hz, DVL 4 Hz.
name: fault-campaign
description: ALT_HOLD at 5 m / 90 deg through ten SIM_* sensor and thruster faults, one at a time
vehicle: arctic
duration_s: 111.04
seed: 0
initial: {depth_m: 5.0, heading_deg: 90.0}
params:
  DH_DEPTH_M: 5.0
  DH_HEADING_DEG: 90.0
  FS_DEPTH_MAX: 20.0
  FS_DEPTH_ACTION: 1
  FS_IMU_ACTION: 1
  FS_COMPASS_ACT: 1
  FS_THR_ACTION: 1
  FS_EKF_ACTION: 1
  FS_DVL_ACTION: 1
  FS_GCS_ENABLE: 1
  FS_SIM_ACTION: 1
  FS_SPIKE_ACT: 1
  FS_DMAX_ACTION: 1
sitl_args: ["--truth-rate", "50"]
faults:
  - {time_s: 10.0, param: SIM_BARO_STUCK, value: 1}
  - {time_s: 15.0, param: SIM_BARO_STUCK, value: 0}
  - {time_s: 20.0, param: SIM_BARO_DROP, value: 1}
  - {time_s: 25.0, param: SIM_BARO_DROP, value: 0}
  - {time_s: 30.0, param: SIM_MAG_DROP, value: 1}
  - {time_s: 35.0, param: SIM_MAG_DROP, value: 0}
  - {time_s: 40.0, param: SIM_MAG_STUCK, value: 1}
  - {time_s: 45.0, param: SIM_MAG_STUCK, value: 0}
  # The seafloor drops away out of the DVL's 75 m bottom-track range: no bottom lock.
  - {time_s: 50.0, param: SIM_FLOOR_M, value: 200.0}
  - {time_s: 55.0, param: SIM_FLOOR_M, value: 60.0}
  - {time_s: 60.0, param: SIM_DVL_DROP, value: 1}
  - {time_s: 65.0, param: SIM_DVL_DROP, value: 0}
  # Two IMU samples 3 rad/s off (a glitch on the bus): refused by preprocessing, reported.
  - {time_s: 70.0, param: SIM_GYR_BIASX, value: 3.0}
  - {time_s: 70.04, param: SIM_GYR_BIASX, value: 0.0}
  - {time_s: 75.04, param: SIM_GYR_STUCK, value: 1}
  - {time_s: 80.04, param: SIM_GYR_STUCK, value: 0}
  - {time_s: 85.04, param: SIM_ACC_DROP, value: 1}
  - {time_s: 90.04, param: SIM_ACC_DROP, value: 0}
  # vert_fwd (5th, 1-based) lost: half the heave, for 10 s.
  - {time_s: 95.04, param: SIM_THR5_EFF, value: 0.0}
  - {time_s: 105.04, param: SIM_THR5_EFF, value: 1.0}
actions:
  - {at_s: 0, arm: true}
  - {at_s: 0, mode: ALT_HOLD}
  # The thruster check cannot judge while little force is asked (docs/FAULTS.md): a depth
  # step 0.2 s before the thruster is lost makes the demand large. It ends the 5 m hold.
  - {at_s: 94.84, param: {DH_DEPTH_M: 10.0}}
judge: tools.bench.faults.judge_fault_campaign
experiment:
  hold_depth_m: 5.0
  max_depth_error_m: 0.3          # while holding 5 m through the sensor faults (3 s to the depth step)
  # What each fault must produce: the SIM_* parameter whose two schedule entries are its onset
  # and its end, the autopilot's label, the SYS_STATUS health bit that must clear while it lasts
  # (MAV_SYS_STATUS_SENSOR_<health>), the longest detection latency (s, default 1).
  expect:
    # Stuck = bit-identical for NAV_FRZ_BARO_S (1.5 s): a live quantised pressure repeats too often for less.
    - {name: depth sensor stuck, param: SIM_BARO_STUCK, label: depth sensor, health: ABSOLUTE_PRESSURE, limit_s: 2.0}
    - {name: depth sensor dropout, param: SIM_BARO_DROP, label: depth sensor, health: ABSOLUTE_PRESSURE}
    - {name: compass dropout, param: SIM_MAG_DROP, label: compass, health: 3D_MAG}
    - {name: compass stuck, param: SIM_MAG_STUCK, label: compass, health: 3D_MAG}
    - {name: DVL loss of lock, param: SIM_FLOOR_M, label: DVL lost}
    - {name: DVL dropout, param: SIM_DVL_DROP, label: DVL lost}
    - {name: IMU spike, param: SIM_GYR_BIASX, label: IMU spike}
    - {name: gyro stuck, param: SIM_GYR_STUCK, label: IMU, health: 3D_GYRO}
    - {name: accelerometer dropout, param: SIM_ACC_DROP, label: IMU, health: 3D_ACCEL}
    # The thruster check runs on the autopilot's nominal model (params/frames/arctic.yaml), whose
    # heave inertia (spheroid added mass) is above the plant's: while the vehicle accelerates, the
    # over-estimated inertial term cancels part of the lost thrust and the residual crosses its
    # threshold later (docs/NOMINAL_MODEL.md, figures in docs/EXPERIMENTS.md). Its text names
    # the axis and the residual: "Failsafe: thruster heave -45% (warn)".
    - {name: one thruster lost, param: SIM_THR5_EFF, label: thruster, detail: true, limit_s: 4.0}
pass:
  - sim_time_s: {min: 111.0}      # the whole schedule ran (the judge checks the depth limit, FS_DEPTH_MAX)
