# Seed 001 section 7.2, Fig. 17: self-tuning PID on the heading loop with the
# supervisory fallback. Targets 123 and 223 deg, a 0.2 m/s current, and a sudden
# "pull rope" (sitl's SIM_EXT_MZ_NM, an external yaw moment of 4 N m = 204 control
# units, for 30 s). The law is capped at self-tuning (HDG_LAW 1): the fixed PID runs
# while the online identification is invalid (at the start, and when the rope spoils
# it), the self-tuning PID once it has converged. The fixed law is the project's
# heading PID (HDG_* defaults): the paper's fallback "p = 15, D = 0, I = 0" has a
# gain margin of 0.94 on K = 0.0286, tau = 3.35 s with the 3 s delay (unstable; the
# paper's "heading angle oscillation was serious"). Judged by tools.experiments.judge_selftune.
name: selftune-heading
description: self-tuning heading PID with fallback to the fixed PID under a current and a pull rope (seed 001 Fig. 17)
vehicle: arctic
duration_s: 620
seed: 0
initial: {depth_m: 5.0, heading_deg: 123.0}
sitl_args: ["--current", "0.2,0.1,0"]
params:
  FS_THR_ACTION: 1          # warn only: kept; the false heave fault is fixed, the yaw check under these turns not re-verified (docs/EXPERIMENTS.md)
  DH_DEPTH_M: 5.0
  DH_HEADING_DEG: 123.0
  HDG_LAW: 1
faults:
  - {time_s: 260, param: SIM_EXT_MZ_NM, value: 4.0}
  - {time_s: 290, param: SIM_EXT_MZ_NM, value: 0.0}
actions:
  - {at_s: 0, command: {id: 511, params: [251, 100000]}}
  - {at_s: 0, arm: true}
  - {at_s: 0, mode: ALT_HOLD}
  - {at_s: 40, param: {DH_HEADING_DEG: 223.0}}
  - {at_s: 110, param: {DH_HEADING_DEG: 123.0}}
  - {at_s: 180, param: {DH_HEADING_DEG: 223.0}}
  - {at_s: 320, param: {DH_HEADING_DEG: 123.0}}
  - {at_s: 390, param: {DH_HEADING_DEG: 223.0}}
  - {at_s: 460, param: {DH_HEADING_DEG: 123.0}}
judge: tools.experiments.judge_selftune
experiment:
  final_s: 10
  final_error_max_deg: 1.0
pass:
  - sim_time_s: {min: 619.9}
