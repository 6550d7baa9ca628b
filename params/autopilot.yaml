# auv-autopilot parameter defaults for this deployment (NAME: value).
# Every parameter is declared in code beside its use, with its range and
# units (docs/PARAMETERS.md lists them); this file only moves defaults.
# The user's own changes (PARAM_SET, `auv param set`) are kept apart, in
# <state dir>/params.param, and win over this file.

# Depth hold: the heave channel of the Arctic AUV (seed 001), M + M_A = 520 kg.
DEP_KP: 150.0
DEP_KD: 400.0
DEP_KI: 10.0
# Heading hold: I_z - N_rdot = 137.4 kg m^2, N_r = 41 N m s (params/vehicles/arctic.yaml).
HDG_KP: 40.0
HDG_KD: 90.0
HDG_KI: 2.0
# A small integrator limit: with 10 N m the integrator winds up in every
# large turn and the heading overshoots ~18 deg after a 90 deg corner (survey
# lanes: 0.60 m cross-track MAE with 10, 0.42 m with 2, 0.41 m with HDG_KI 0).
HDG_IMAX: 2.0
# Path following at survey speed (1 knot): a 4 m LOS lookahead halves the
# cross-track error of the 8 m default on tools/scenarios_lawnmower.py
# (calm sea: 0.38 m against 0.65 m mean absolute error).
LOS_LOOKAHEAD: 4.0
