# Seed 001 section 7.1.2 (Figs. 11-14, Tables 4-5): offline identification of the
# depth loop and the residual buoyancy. The depth is held by the paper's PD,
# Kp = 60, Kd = 40, Ki = 0, read as control units per cm and per cm/s (the
# reading under which the paper's K, tau, U = 55.062 and 2.7 N agree with a
# 280 kg vehicle: docs/EXPERIMENTS.md): x 100 cm/m x CU_FORCE_N 0.049035 N/unit
# = 294.2 N/m and 196.1 N/(m/s); fixed law only (DEP_LAW 0). Excited by 0.3 m
# set-point steps about 5.0 m, every 25 s; then a 95 s hold at 4.7 m whose mean control
# is the paper's U (Fig. 12) for the buoyancy. Every step is 0.3 m: a 0.6 m one
# (5.3 -> 4.7, as this file had) asks 175 N up of a pair that gives 120 N in
# reverse, and the fit, fed the commanded control, read tau 15-25 % long
# (docs/EXPERIMENTS.md, ident-depth's tau).
name: ident-depth
description: depth-loop identification and residual buoyancy under the paper's PD (seed 001 7.1.2)
vehicle: arctic
duration_s: 300
seed: 0
initial: {depth_m: 5.0, heading_deg: 100.0}
params:
  DH_DEPTH_M: 5.0
  DH_HEADING_DEG: 100.0
  DEP_LAW: 0
  DEP_KP: 294.2
  DEP_KD: 196.1
  DEP_KI: 0.0
actions:
  # U_DEP and GLOBAL_POSITION_INT at 20 Hz (defaults 2 and 5 Hz): ident averages u per 0.5 s sample.
  - {at_s: 0, command: {id: 511, params: [251, 50000]}}
  - {at_s: 0, command: {id: 511, params: [33, 50000]}}
  - {at_s: 0, arm: true}
  - {at_s: 0, mode: ALT_HOLD}
  - {at_s: 30, param: {DH_DEPTH_M: 5.3}}
  - {at_s: 55, param: {DH_DEPTH_M: 5.0}}
  - {at_s: 80, param: {DH_DEPTH_M: 4.7}}
  - {at_s: 105, param: {DH_DEPTH_M: 5.0}}
  - {at_s: 130, param: {DH_DEPTH_M: 5.3}}
  - {at_s: 155, param: {DH_DEPTH_M: 5.0}}
  - {at_s: 180, param: {DH_DEPTH_M: 4.7}}
judge: tools.experiments.judge_ident
experiment:
  loops: [depth]
  after_s: 20
  before_s: 205
  hold_s: [205, 300]      # section 7.1.2: mean control over the stationary hold = U
  # 20 %, item 9's identification criterion (issue 12). Measured on the unsaturated record: the rate
  # ARX reads -15.2 % on the shipped plant's sensor seed 0 (the output-error fit +6.4 %), -9.8 to
  # +6.1 % on drawn plants 0-9 (docs/EXPERIMENTS.md); the 15 % this file had is not met on seed 0.
  rel: 0.20
  # Judged against the plant's own first-order model (tau = (m - Z_wdot) / -Z_w + the 0.1 s rotor
  # lag, tools.experiments.plant_reference), drawn or not: the Arctic plant's heave added mass was
  # calibrated against the 0.6 m step's saturated record, so its own model (0.440 s) is 11 % below
  # the paper's 0.4965 s, and only the saturation made the two agree (docs/EXPERIMENTS.md).
  reference: plant
  # Pass figure from the rate ARX (exact for the rate channel). The output-error fit is printed
  # too; at tau < T it reads the within-sample variation of u as lag (docs/EXPERIMENTS.md).
  method: rate_arx
pass:
  - sim_time_s: {min: 299.9}
