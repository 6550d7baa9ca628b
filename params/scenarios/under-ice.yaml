# Issue 16 item 3: under the ice. Launch in the hole of the shipped canopy (params/ice/transect.ice:
# level ice of 1.5 m draft, ridges with keels of 6, 9, 13 and 7 m across the track), dive to 15 m in
# the hole, run a 400 m transect north under the ice at 0.5 m/s (ALT_HOLD with heading and speed, as
# seed 001's scripted runs), with faults on the way:
#   - the ground station is lost at 150 s (heartbeat off; FS_GCS_ENABLE 4 surface -> ice return under the
#     ice: the vehicle goes back to the hole and surfaces there; FS_GCS_TIMEOUT is wall-clock time, so
#     where it is declared depends on the simulation's speed) and back at 290 s; the operator sends the
#     vehicle out again (ALT_HOLD, 15 m) at 320 s;
#   - the DVL drops out from 330 to 390 s (FS_DVL_ACTION warn: dead reckoning on the IMU and the transponder);
#   - at the end of the transect a SURFACE command (1200 s), which under the ice becomes ICE_RETURN;
#   - on the way back the port main thruster is lost (1700 s; FS_THR_ACTION 4 -> ice return: already returning).
# Judged on ground truth by tools.under_ice.judge_under_ice (sitl's monitor: HIL_STATE_QUATERNION and the
# ice over the vehicle, SIM_ICE_DR / SIM_ICE_CL / SIM_ICE_N): no contact with the ice, surfaced only in
# open water (and surfaced at the end), 400 m out, every fault said in a STATUSTEXT.
name: under-ice
description: 400 m under ice with ridges from a launch hole, GCS lost, DVL dropout, thruster lost, SURFACE; Arctic AUV
vehicle: arctic
duration_s: 2700
seed: 0
initial: {depth_m: 0.0, heading_deg: 0.0}
sitl_args: ["--ice", "transect"]
params:
  ICE_ENABLE: 1
  ICE_STANDOFF_M: 3.0
  ICE_TP_N_M: 0.0
  ICE_TP_E_M: 0.0
  ICE_TP_D_M: 2.0
  DH_DEPTH_M: 15.0
  DH_HEADING_DEG: 0.0
  FS_GCS_ENABLE: 4
  FS_GCS_TIMEOUT: 3.0
  FS_THR_ACTION: 4
  FS_THR_AXES: 7          # still water: surge checked too (docs/FAULTS.md), where a lost main thruster shows
  FS_THR_CURR: 0.0
  FS_EKF_ACTION: 4
faults:
  - {time_s: 330, param: SIM_DVL_DROP, value: 1}
  - {time_s: 390, param: SIM_DVL_DROP, value: 0}
  - {time_s: 1700, param: SIM_THR1_EFF, value: 0.0}
actions:
  - {at_s: 0, arm: true}
  - {at_s: 0, mode: ALT_HOLD}
  - {at_s: 60, param: {DH_SPEED_M_S: 0.5}}
  - {at_s: 150, gcs_heartbeat: false}
  - {at_s: 290, gcs_heartbeat: true}
  - {at_s: 320, mode: ALT_HOLD}
  - {at_s: 1200, mode: SURFACE}
judge: tools.under_ice.judge_under_ice
experiment:
  transect_m: 400.0
  surfaced_depth_m: 1.0
  reports: ["Failsafe: GCS lost", "Failsafe: DVL lost", "Failsafe: thruster", "Under ice: SURFACE becomes ICE_RETURN"]
  limits: {contacts: 0}
pass:
  - lockstep_timeouts: {max: 0}
