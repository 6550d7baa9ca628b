# The walking skeleton's acceptance dive (tests/hil/test_hil_dive.py), as a file:
# arm, ALT_HOLD, hold 5 m and 90 deg; judged from sitl's ground truth.
name: dive-hold
description: depth hold at 5 m and heading hold at 90 deg in ALT_HOLD, Arctic AUV, calm sea
vehicle: arctic
duration_s: 90
seed: 0
initial: {depth_m: 0.0, heading_deg: 0.0}
params:
  DH_DEPTH_M: 5.0
  DH_HEADING_DEG: 90.0
actions:
  - {at_s: 0, arm: true}
  - {at_s: 0, mode: ALT_HOLD}
pass:
  - depth_error_m: {target: 5.0, max: 0.2, after_s: 60}
  - heading_error_deg: {target: 90.0, max: 3.0, after_s: 60}
  - depth_m: {min: -0.5, max: 5.5}
  - lockstep_timeouts: {max: 0}
  - sim_time_s: {min: 89.9}
