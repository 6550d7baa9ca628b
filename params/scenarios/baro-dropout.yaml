# Depth hold through a 10 s pressure-sensor dropout (sitl SIM_BARO_DROP), once the
# dive (about 40 s at the calibrated heave damping) has settled: the
# EKF coasts on the IMU and the DVL, the vehicle must stay near 5 m and the
# fault schedule must reach sitl (passed through as sitl --faults). The depth
# failsafe is set to warn: its default (cut thrust, docs/FAULTS.md) would end
# the hold on purpose.
name: baro-dropout
description: ALT_HOLD at 5 m / 90 deg, pressure sensor silent from 60 s to 70 s
vehicle: arctic
duration_s: 80
seed: 0
params:
  DH_DEPTH_M: 5.0
  DH_HEADING_DEG: 90.0
  FS_DEPTH_ACTION: 1
  FS_EKF_ACTION: 1
faults:
  - {time_s: 60, param: SIM_BARO_DROP, value: 1}
  - {time_s: 70, param: SIM_BARO_DROP, value: 0}
actions:
  - {at_s: 0, arm: true}
  - {at_s: 0, mode: ALT_HOLD}
pass:
  - depth_error_m: {target: 5.0, max: 0.3, after_s: 58}
  - heading_error_deg: {target: 90.0, max: 5.0, after_s: 58}
  - sim_time_s: {min: 79.9}
