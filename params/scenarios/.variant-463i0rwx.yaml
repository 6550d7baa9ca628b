actions:
- at_s: 0
  command:
    id: 511
    params:
    - 251
    - 100000
- at_s: 0
  command:
    id: 511
    params:
    - 36
    - 100000
- arm: true
  at_s: 0
- at_s: 0
  mode: ALT_HOLD
- at_s: 20
  param:
    DH_HEADING_DEG: 243.0
- at_s: 50
  param:
    DH_HEADING_DEG: 223.0
- at_s: 80
  param:
    DH_HEADING_DEG: 203.0
- at_s: 110
  param:
    DH_HEADING_DEG: 223.0
- at_s: 150
  param:
    DH_HEADING_DEG: 123.0
- at_s: 240
  param:
    DH_HEADING_DEG: 313.0
- at_s: 330
  param:
    DH_HEADING_DEG: 333.0
- at_s: 390
  param:
    DH_HEADING_DEG: 313.0
- at_s: 450
  param:
    DH_HEADING_DEG: 293.0
- at_s: 510
  param:
    DH_HEADING_DEG: 313.0
description: adaptive predictive PID against the traditional PID, heading steps at
  1 knot (seed 001 Figs. 18-20)
duration_s: 560
initial:
  depth_m: 5.0
  heading_deg: 223.0
name: predictive-heading
params:
  DH_DEPTH_M: 5.0
  DH_HEADING_DEG: 223.0
  DH_SPEED_M_S: 0.514
  FS_THR_ACTION: 1
  HDG_KD: 22.476
  HDG_KI: 0.0
  HDG_KP: 11.238
  HDG_LAW: 0
  ID_CONV_TOL: 0.3
  ID_DELAY_HYST: 0.7
  ID_H_RES_MAX: 0.5
  ID_LAMBDA: 0.998
  PP_ETA: 0.25
  PP_HERR_MAX: 4.0
  PP_MODES: 2
  PP_ZETA: 1.3
pass:
- sim_time_s:
    min: 559.9
seed: 0
sitl_args:
- --current
- 0.2,0.1,0
vehicle: arctic
