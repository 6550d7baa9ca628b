# Issue 16 item 2: height over the seabed (SURFTRAK, ArduSub's mode 21) on a 200 m track at
# 1 knot over 5 m of relief, 3 m set height. The bottom (sitl's SIM_FLOOR_*): 15 m under the
# start, sloping down 2 % toward north, with 1.5 m sand waves of 50 m across the track; the
# vehicle starts at 12 m (3 m up), heading north. Judged on ground truth by
# tools.height_hold.judge_height_hold: sitl's true height under the vehicle (SIM_HGT_M) over the
# 200 m of track after the first 10 m: RMS error <= 0.3 m, never below 1.5 m, relief >= 5 m.
name: height-hold
description: SURFTRAK at 3 m over a sloped, rippled bottom (5 m relief), 200 m at 1 knot, Arctic AUV
vehicle: arctic
duration_s: 440
seed: 0
initial: {depth_m: 12.0, heading_deg: 0.0}
sitl_args: ["--seafloor", "15"]
faults:
  - {time_s: 0, param: SIM_FLOOR_SLP, value: 2.0}
  - {time_s: 0, param: SIM_FLOOR_SDIR, value: 0.0}
  - {time_s: 0, param: SIM_FLOOR_RIP_A, value: 1.5}
  - {time_s: 0, param: SIM_FLOOR_RIP_L, value: 50.0}
  - {time_s: 0, param: SIM_FLOOR_RDIR, value: 0.0}
params:
  SURFTRAK_HGT_M: 3.0
  SURFTRAK_MIN_M: 1.5
  DH_HEADING_DEG: 0.0
  DH_SPEED_M_S: 0.514
actions:
  - {at_s: 0, arm: true}
  - {at_s: 0, mode: SURFTRAK}
judge: tools.height_hold.judge_height_hold
experiment:
  set_height_m: 3.0
  start_m: 10.0
  track_m: 200.0
  limits: {rms_m: 0.3, min_height_m: 1.5, relief_min_m: 5.0}
pass:
  - lockstep_timeouts: {max: 0}
  - sim_time_s: {min: 439.9}
