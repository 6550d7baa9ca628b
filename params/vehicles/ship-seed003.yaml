# The underactuated surface vessel of seed 003's simulations (Huang, Zhang,
# Xu, Wei, J. Mar. Sci. Eng. 2026, 14, 402), section 5, as a 3-DOF model:
# the 6-DOF plant with heave, roll and pitch held (dof_mask), so one code
# path serves every vehicle. Seed 003 eq. 2:
#   m_u u_dot = m_v v r + f_u + tau_u,  m_v v_dot = -m_u u r + f_v,
#   m_r r_dot = (m_u - m_v) u v + f_r + tau_r,
# which is this plant's C_RB + C_A with m_u = m - X_udot, m_v = m - Y_vdot,
# m_r = I_z - N_rdot (the Coriolis terms of a diagonal M). "seed 003": docs/REFERENCES.md.
name: ship-seed003
description: seed 003's ship with its simulation's actuators (no lag, 4e6 N / 4e7 N m, backlash in newtons), 3-DOF

dof_mask: [1, 1, 0, 0, 0, 1]         # surge, sway, yaw free; heave, roll, pitch held

rigid_body:
  # Seed 003 gives only the totals m_u, m_v, m_r; the split into rigid-body
  # and added mass matters nowhere in a 3-DOF model. Its model's source
  # (seed 003 refs. [40, 41]; the monohull supply-ship model used by Do, Jiang
  # and Pan, 2002-2004) has m = 118e3 kg, which is used here.
  mass_kg: 118.0e+3
  # I_z = m_r = 637e5 kg m^2 (N_rdot = 0); I_x, I_y are held DOFs (any positive value).
  inertia_kg_m2: [1.0e+7, 5.0e+7, 63.7e+6]
  length_m: 32.0                     # Do et al.'s monohull (assumed from the model's source)
  height_m: 6.0
  residual_buoyancy_n: 0.0           # heave held: it floats at its start depth
  r_b_m: [0.0, 0.0, -1.0]            # held roll/pitch: no effect

hydrodynamics:
  added_mass:
    X_udot: -3.0e+3                  # m_u = 121e3 (seed 003 section 5) = 118e3 - X_udot
    Y_vdot: -59.5e+3                 # m_v = 177.5e3 (seed 003 section 5)
    Z_wdot: 0.0
    K_pdot: 0.0
    M_qdot: 0.0
    N_rdot: 0.0                      # m_r = 637e5 all in I_z
  # Seed 003 leaves f_u, f_v, f_r as unknown nonlinear functions (the
  # controller's neural damping estimates them). The linear damping of the
  # model's source (Do, Jiang, Pan): d11 = 2.15e4, d22 = 1.47e5, d33 = 8.02e6;
  # quadratic terms 0.2 x linear (assumed, the ratio of that model's
  # higher-order terms).
  linear_damping:
    X_u: -2.15e+4
    Y_v: -1.47e+5
    Z_w: 0.0
    K_p: 0.0
    M_q: 0.0
    N_r: -8.02e+6
  quadratic_damping:
    X_uu: -4.3e+3
    Y_vv: -2.94e+4
    Z_ww: 0.0
    K_pp: 0.0
    M_qq: 0.0
    N_rr: -1.604e+6

# Actuators as seed 003's simulation has them: no lag, room for the law's forces (its Table 1 reports
# mean inputs of 1e7 N and N m; 4e6 N and 4e7 N m here), and the backlash-like hysteresis of eq. 3
# in the paper's units: Lambda = 1 per newton (per N m), i.e. lambda = the limit on the normalised
# command, B1 = 0.346, c = 1. (params/vehicles/ship.yaml has the same numbers per full scale: a
# backlash of 65 % of the range.) docs/EXPERIMENTS.md, "Seed 003's Table 1".
thrusters:
  - {name: tau_u, position_m: [0.0, 0.0, 0.0], direction: [1, 0, 0], max_forward_n: 4.0e+6, max_reverse_n: 4.0e+6,
     time_constant_s: 0.0, curve: linear, hysteresis: {c: 1.0, lambda: 4.0e+6, b1: 0.346}}
  - {name: tau_r, kind: moment, position_m: [0.0, 0.0, 0.0], direction: [0, 0, 1], max_forward_n: 4.0e+7, max_reverse_n: 4.0e+7,
     time_constant_s: 0.0, curve: linear, hysteresis: {c: 1.0, lambda: 4.0e+7, b1: 0.346}}

# A ship always has GPS (antenna above water at depth 0); compass and IMU as arctic.yaml.
sensors:
  imu: {rate_hz: 50, gyro_noise_density: 3.3936e-4, gyro_bias_random_walk: 3.8785e-5, gyro_turn_on_bias_sigma: 0.0087,
        gyro_quant_rad_s: 6.98e-4, accel_noise_density: 0.004, accel_bias_random_walk: 0.006,
        accel_turn_on_bias_sigma: 0.02, accel_quant_m_s2: 0.00817}
  compass: {rate_hz: 30, noise_gauss: 0.00105}
  pressure: {rate_hz: 20, noise_hpa: 0.2, quant_hpa: 0.25, latency_s: 0.02}
  dvl: {rate_hz: 4, noise_m_s: 0.005, min_altitude_m: 0.3, max_altitude_m: 75.0, latency_s: 0.05}
  gps: {rate_hz: 5, noise_h_m: 2.1, noise_v_m: 4.0, max_depth_m: 0.3}
