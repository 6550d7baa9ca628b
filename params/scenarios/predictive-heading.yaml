# Seed 001 Figs. 18-20: adaptive predictive PID on the heading loop (the 3 s
# delay = 6 steps of 0.5 s), targets 223, 123, 313 deg (each the short way:
# -100 deg, then -170 deg) at 1 knot (DH_SPEED_M_S 0.514) in a 0.2 m/s current,
# then 20 deg steps. The run as written is the adaptive predictive PID (HDG_LAW 2;
# gains from the identified model, PP_WN 0.5, PP_ZETA 1.3); the judge runs it again
# on the same seed with HDG_LAW 0, the traditional PID with the same parameters
# (the paper's PD Kp 10, Kd 20, Ki 0 in HDG_* SI units; also the adaptive run's
# fallback while the identification converges in the first 120 s of +/-20 deg
# excitation). Thruster limits are the vehicle's. Judged by
# tools.experiments.judge_predictive on the steps after judged_after_s.
name: predictive-heading
description: adaptive predictive PID against the traditional PID, heading steps at 1 knot (seed 001 Figs. 18-20)
vehicle: arctic
duration_s: 560
seed: 0
initial: {depth_m: 5.0, heading_deg: 223.0}
sitl_args: ["--current", "0.2,0.1,0"]
params:
  FS_THR_ACTION: 1          # warn only: kept; the false heave fault is fixed, the yaw check under these turns not re-verified (docs/EXPERIMENTS.md)
  DH_DEPTH_M: 5.0
  DH_HEADING_DEG: 223.0
  DH_SPEED_M_S: 0.514
  HDG_LAW: 2
  HDG_KP: 11.238
  HDG_KD: 22.476
  HDG_KI: 0.0
  # Supervisory thresholds for large turns (docs/EXPERIMENTS.md): with the defaults
  # (ID_H_RES_MAX 0.05, ID_CONV_TOL 0.15, PP_HERR_MAX 2) a 100 deg turn at the law's
  # 1000-unit limit (25 deg/s, where the quadratic yaw drag is 20 % of the linear)
  # invalidates the identification mid-turn and the fixed PD finishes it: 20 % overshoot.
  ID_H_RES_MAX: 0.5
  ID_CONV_TOL: 0.3
  PP_HERR_MAX: 4.0
  # At 1 knot the yaw channel is two modes (sway-yaw coupling: poles -0.55 and -0.05 /s, half
  # the response each): the first-order fit moves with the excitation and its least-variance
  # delay flickers 5-7. A 250 s memory and a firmer delay hysteresis keep one model through
  # the run (docs/EXPERIMENTS.md); zeta 1.3 damps what the model misses.
  ID_LAMBDA: 0.998
  ID_DELAY_HYST: 0.7
  PP_ZETA: 1.3
  # The two-mode predictor (PP_MODES 2, docs/ADAPTIVE.md), which brings its companions with it: the
  # gyro's offset against the heading's own motion, the integral on the Smith-corrected predicted
  # error and the P error corrected by the prediction's error now; and a 0.25 deg integral band (the
  # integral winds up on the approach otherwise; the current's moment here is small).
  PP_MODES: 2
  PP_ETA: 0.25
actions:
  - {at_s: 0, command: {id: 511, params: [251, 100000]}}
  - {at_s: 0, command: {id: 511, params: [36, 100000]}}
  - {at_s: 0, arm: true}
  - {at_s: 0, mode: ALT_HOLD}
  - {at_s: 20, param: {DH_HEADING_DEG: 243.0}}
  - {at_s: 50, param: {DH_HEADING_DEG: 223.0}}
  - {at_s: 80, param: {DH_HEADING_DEG: 203.0}}
  - {at_s: 110, param: {DH_HEADING_DEG: 223.0}}
  - {at_s: 150, param: {DH_HEADING_DEG: 123.0}}
  - {at_s: 240, param: {DH_HEADING_DEG: 313.0}}
  - {at_s: 330, param: {DH_HEADING_DEG: 333.0}}
  - {at_s: 390, param: {DH_HEADING_DEG: 313.0}}
  - {at_s: 450, param: {DH_HEADING_DEG: 293.0}}
  - {at_s: 510, param: {DH_HEADING_DEG: 313.0}}
judge: tools.experiments.judge_predictive
experiment:
  judged_after_s: 145
  large_step_deg: 45
  steady_s: 10
  pid_params: {HDG_LAW: 0}
  limits: {overshoot_pct: 2.0, steady_error_deg: 0.5, settling_ratio: 0.7, small_step_iae_ratio: 0.7}
pass:
  - sim_time_s: {min: 559.9}
