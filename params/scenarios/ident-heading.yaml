# Seed 001 section 7.1.1 (Figs. 9-10, Tables 2-3): offline identification of the
# heading loop. The heading is held by the paper's PD, Kp = 10, Kd = 20, Ki = 0
# (control units per deg and per deg/s; HDG_* are SI: x 57.2958 deg/rad x
# CU_MOMENT_NM 0.019614 N m/unit = 11.238 N m/rad and 22.476 N m/(rad/s)),
# fixed law only (HDG_LAW 0), excited by +/-20 deg set-point steps every 40 s;
# judged by tools.experiments.judge_ident on the 0.5 s resampled log
# (rate ARX / output error for the pass figures, the paper's angle ARX printed).
name: ident-heading
description: heading-loop identification under the paper's PD (seed 001 7.1.1)
vehicle: arctic
duration_s: 400
seed: 0
initial: {depth_m: 5.0, heading_deg: 100.0}
params:
  DH_DEPTH_M: 5.0
  DH_HEADING_DEG: 100.0
  HDG_LAW: 0
  HDG_KP: 11.238
  HDG_KD: 22.476
  HDG_KI: 0.0
actions:
  # NAMED_VALUE_FLOAT (U_HDG) at 20 Hz instead of 2 Hz: ident averages u over each 0.5 s
  # sample; a 2 Hz snapshot held for 0.5 s lags it by about 0.25 s and blurs d = 6 into 5.
  - {at_s: 0, command: {id: 511, params: [251, 50000]}}
  - {at_s: 0, arm: true}
  - {at_s: 0, mode: ALT_HOLD}
  - {at_s: 40, param: {DH_HEADING_DEG: 120.0}}
  - {at_s: 80, param: {DH_HEADING_DEG: 80.0}}
  - {at_s: 120, param: {DH_HEADING_DEG: 120.0}}
  - {at_s: 160, param: {DH_HEADING_DEG: 100.0}}
  - {at_s: 200, param: {DH_HEADING_DEG: 80.0}}
  - {at_s: 240, param: {DH_HEADING_DEG: 120.0}}
  - {at_s: 280, param: {DH_HEADING_DEG: 90.0}}
  - {at_s: 320, param: {DH_HEADING_DEG: 110.0}}
  - {at_s: 360, param: {DH_HEADING_DEG: 100.0}}
judge: tools.experiments.judge_ident
experiment:
  loops: [heading]
  after_s: 30
  rel: 0.15
pass:
  - sim_time_s: {min: 399.9}
