# The underactuated torpedo AUV of seed 002 (Wen, Zhang, Yu, Appl. Sci. 2025,
# 15, 1698), Table 1, in Fossen's notation and sign. The paper's model is
# 5-DOF (surge, sway, heave, pitch, yaw; section 2, eq. for M, C, D, G):
# roll is held here (dof_mask). Body frame FRD, origin at the CG.
# Every number says where it comes from. "seed 002": docs/REFERENCES.md.
# Table 1 checked against the text: M = diag(m - X_udot, m - Y_vdot,
# m - Z_wdot, I_yy - M_qdot, I_zz - N_rdot), D = diag(X_u|u| |u| + X_u, ...)
# (section 2); Y_v and Y_vdot are both -243, Z_w and Z_wdot both -230, as printed.
name: torpedo
description: underactuated torpedo AUV of seed 002 (Table 1), 183 kg

# surge sway heave roll pitch yaw; 0 = held. Roll is not in seed 002's model.
dof_mask: [1, 1, 1, 0, 1, 1]

rigid_body:
  mass_kg: 183.0                     # seed 002 Table 1, M
  # I_xx = 3 (Table 1; a solid cylinder of r = 0.18 m has 0.5 m r^2 = 3.0).
  # I_yy is not in Table 1: taken equal to I_zz = 95 (axisymmetric hull).
  inertia_kg_m2: [3.0, 95.0, 95.0]
  length_m: 2.5                      # assumed: I_zz = m L^2 / 12 gives 2.5 m
  height_m: 0.36                     # assumed: diameter 2 x 0.18 m
  # Seed 002's G = [0, 0, 0, Z_BG sin(theta), 0] has no net heave force:
  # neutrally buoyant (W = B).
  residual_buoyancy_n: 0.0
  # Z_BG is not given in seed 002. Assumed 0.0196 m, the z_G of the REMUS 100
  # torpedo AUV (Prestero 2001, MIT thesis, Table 4.1), a vehicle of the same class.
  r_b_m: [0.0, 0.0, -0.0196]

hydrodynamics:
  added_mass:                        # seed 002 Table 1
    X_udot: -13.0
    Y_vdot: -243.0
    Z_wdot: -230.0
    K_pdot: 0.0                      # roll held
    M_qdot: -86.0
    N_rdot: -86.0
  linear_damping:                    # seed 002 Table 1
    X_u: -49.0
    Y_v: -243.0
    Z_w: -230.0
    K_p: 0.0                         # roll held
    M_q: -140.0
    N_r: -160.0
  quadratic_damping:                 # seed 002 Table 1 (X_u|u| ...)
    X_uu: -16.0
    Y_vv: -542.0
    Z_ww: -422.0
    K_pp: 0.0
    M_qq: -62.0
    N_rr: -78.0

# Actuators: seed 002's inputs tau = [tau_u, 0, 0, tau_q, tau_r] as equivalent
# actuators, so the same loader works: a surge propeller (force along x at
# the CG) and two pure moments (kind: moment; limits in N m). Asymmetric
# limits from section 4: tau_Lu = 300, tau_Hu = 500 (N); tau_Lq = tau_Lr =
# 500, tau_Hq = tau_Hr = 700 (N m), i.e. -300 <= tau_u <= 500 and
# -500 <= tau_q, tau_r <= 700. curve: linear, so the command maps to tau
# linearly; no lag or delay (the paper models none).
# NOTE for autopilot/control/allocation.py: it reads every entry as a force
# (B column [d, p x d]); a kind: moment entry's column is [0, d].
thrusters:
  - {name: propeller, position_m: [0.0, 0.0, 0.0], direction: [1, 0, 0], max_forward_n: 500.0, max_reverse_n: 300.0,
     time_constant_s: 0.0, curve: linear}
  - {name: tau_q, kind: moment, position_m: [0.0, 0.0, 0.0], direction: [0, 1, 0], max_forward_n: 700.0, max_reverse_n: 500.0,
     time_constant_s: 0.0, curve: linear}
  - {name: tau_r, kind: moment, position_m: [0.0, 0.0, 0.0], direction: [0, 0, 1], max_forward_n: 700.0, max_reverse_n: 500.0,
     time_constant_s: 0.0, curve: linear}

# Sensors: seed 002 names none; the Arctic AUV's suite (see arctic.yaml for sources).
sensors:
  imu: {rate_hz: 50, gyro_noise_density: 3.3936e-4, gyro_bias_random_walk: 3.8785e-5, gyro_turn_on_bias_sigma: 0.0087,
        gyro_bias_correlation_time_s: 1000, gyro_quant_rad_s: 6.98e-4, accel_noise_density: 0.004,
        accel_bias_random_walk: 0.006, accel_bias_correlation_time_s: 300, accel_turn_on_bias_sigma: 0.02,
        accel_quant_m_s2: 0.00817}
  compass: {rate_hz: 30, noise_gauss: 0.00105}
  pressure: {rate_hz: 20, noise_hpa: 0.2, quant_hpa: 0.25, latency_s: 0.02}
  dvl: {rate_hz: 4, noise_m_s: 0.005, turn_on_bias_sigma_m_s: 0.001, min_altitude_m: 0.3, max_altitude_m: 75.0, latency_s: 0.05}
  gps: {rate_hz: 5, noise_h_m: 2.1, noise_v_m: 4.0, max_depth_m: 0.3}
