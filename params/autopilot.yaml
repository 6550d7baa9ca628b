# auv-autopilot parameter defaults for this deployment (NAME: value).
# Every parameter is declared in code beside its use, with its range and
# units (docs/PARAMETERS.md lists them); this file only moves defaults.
# The user's own changes (PARAM_SET, `auv param set`) are kept apart, in
# <state dir>/params.param, and win over this file.

# Depth hold: the heave channel of the Arctic AUV (seed 001) as calibrated to the paper's
# depth model (params/vehicles/arctic.yaml: M + M_A = 397 kg, heave damping 1167 N s/m,
# tau 0.34 s): 397 s^2 + (1167 + KD) s + KP has poles at -0.52 and -2.9 /s; the
# vertical pair saturates (160 N) beyond 0.27 m of error.
DEP_KP: 600.0
DEP_KD: 200.0
DEP_KI: 20.0
# Heading hold with the 3 s heading dead time of seed 001 (7.1.1): Kp 7 and Kd 25 control
# units per deg (and deg/s) on K = 0.0286, tau = 3.35 s give 57 deg phase and 2.5 gain margin.
HDG_KP: 7.9
HDG_KD: 28.0
HDG_KI: 0.3

# Navigation noise model for the IMU the Arctic AUV simulation carries
# (ADIS16448 figures, params/vehicles/arctic.yaml sensors.imu): an EKF tuned
# for a better IMU than it has trusts the accelerometer too long and its
# vertical velocity wanders by centimetres per second.
NAV_GYR_ND: 3.4e-4
NAV_GB_RW: 3.9e-5
NAV_ACC_ND: 0.004
NAV_AB_RW: 0.006
NAV_AB_INIT_SD: 0.02

# With guidance on the predicted state (WPNAV_PRED, autopilot/guidance/predictor.py) the
# dead time is out of the path-following loop: a 2 m lookahead and a 2 m acceptance radius
# (on the predicted position: the turn starts 2 m before the waypoint plus the 3 s of way
# the vehicle makes before its thrust acts), and a 10 s current estimate for the crab angle.
# Measured on tools/scenarios_lawnmower.py in docs/CLIENTS.md.
LOS_LOOKAHEAD: 2.0
WPNAV_RADIUS: 2.0
WPNAV_CRAB_TC: 10.0
