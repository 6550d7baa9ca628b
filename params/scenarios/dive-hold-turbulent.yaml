# dive-hold in a moving sea: the same dive and criteria, with a 0.2 m/s current (the one
# seed 001's heading scenarios use), its slow Gauss-Markov drift (speed std 0.05 m/s,
# direction std 10 deg, 300 s) and turbulence at the seconds scale (first-order
# Gauss-Markov per axis: 0.05 m/s horizontal, 0.025 m/s vertical, 5 s; docs/PLANT.md
# section 4 for why these numbers). The thruster check is told the site's vertical water
# velocity, FS_THR_CURR_V 0.075 m/s (three times the turbulence's vertical std, as an operator
# would set it from an ADCP record): without it the heave residual reads the vertical drag as
# a thruster fault and the default FS_THR_ACTION surfaces the vehicle. Figures over seeds
# and the commands in docs/EXPERIMENTS.md ("Depth and heading in a turbulent sea").
name: dive-hold-turbulent
description: depth hold at 5 m and heading hold at 90 deg in ALT_HOLD, Arctic AUV, current with drift and turbulence
vehicle: arctic
duration_s: 90
seed: 0
initial: {depth_m: 0.0, heading_deg: 0.0}
sitl_args: ["--current", "0.2,0.1,0", "--current-gm", "0.05,10,300", "--current-turb", "0.05,0.025,5"]
params:
  FS_THR_CURR_V: 0.075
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
