# The finned torpedo (issue 17, for seed 000's orientation control): seed 002's hull (Table 1, as
# params/vehicles/torpedo.yaml) driven as a real torpedo is, by a propeller, a rudder pair and a
# stern-plane pair, instead of seed 002's equivalent moments. Seed 000 (Vinh, Phuc 2019) flies a
# torpedo "controlled by two horizontal rudders and two vertical rudders" but gives no fin data.
# Fin lift L = (rho A C_L_delta / 2) delta u_r |u_r| at the fin, induced drag (rho A C_L_delta / 2)
# delta^2 u_r^2 (Fossen 2021 section 9.5; the form PythonVehicleSimulator's REMUS 100 uses, whose
# C_L_delta 0.5 (rudder) and 0.7 (stern planes) and 30 deg limit are taken). The areas are sized
# for this hull (assumed): REMUS 100's fins scaled to 2.5 m would turn seed 002's heavily damped
# hull (N_r -160 N m s) at under 1 deg/s; 0.04 m^2 a pair (two 0.14 x 0.14 m fins) gives ~5 deg/s
# at 1.5 m/s. Servo: 0.1 s lag and 30 deg/s (assumed, a typical fin servo). docs/PLANT.md.
name: torpedo-fins
description: seed 002 torpedo hull with propeller, rudders and stern planes (issue 17), 183 kg

# surge sway heave roll pitch yaw; 0 = held. Roll is not in seed 002's model.
dof_mask: [1, 1, 1, 0, 1, 1]

rigid_body:
  mass_kg: 183.0                     # seed 002 Table 1, M
  # I_xx = 3 (Table 1; a solid cylinder of r = 0.18 m has 0.5 m r^2 = 3.0).
  # I_yy is not in Table 1: taken equal to I_zz = 95 (axisymmetric hull).
  inertia_kg_m2: [3.0, 95.0, 95.0]
  length_m: 2.5                      # assumed: I_zz = m L^2 / 12 gives 2.5 m
  height_m: 0.36                     # assumed: diameter 2 x 0.18 m
  # Seed 002's hull is neutrally buoyant; this one is trimmed 2 N positive, as torpedo AUVs are
  # (it floats at the surface for its GPS fix and rises if it loses power; assumed, the Arctic
  # AUV's 2.7 N order).
  residual_buoyancy_n: 2.0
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

# Fins aft at x = -1.25 m (half the 2.5 m length). Positive stern-plane deflection lifts the tail
# down (+Z): nose up. Positive rudder deflection pushes the tail to port (-Y): nose to starboard.
thrusters:
  - {name: propeller, position_m: [0.0, 0.0, 0.0], direction: [1, 0, 0], max_forward_n: 500.0, max_reverse_n: 300.0,
     time_constant_s: 0.0, curve: linear}
  - {name: stern_planes, kind: fin, position_m: [-1.25, 0.0, 0.0], direction: [0, 0, 1], area_m2: 0.04,
     lift_slope_per_rad: 0.7, max_deflection_deg: 30.0, max_rate_deg_s: 30.0, time_constant_s: 0.1}
  - {name: rudders, kind: fin, position_m: [-1.25, 0.0, 0.0], direction: [0, -1, 0], area_m2: 0.04,
     lift_slope_per_rad: 0.5, max_deflection_deg: 30.0, max_rate_deg_s: 30.0, time_constant_s: 0.1}

# Sensors: seed 002 names none; the Arctic AUV's suite (see arctic.yaml for sources), but for the DVL's
# range: a 300 kHz unit's bottom lock to 200 m (Teledyne RDI's Workhorse Navigator class), since seed
# 000's goal is at 120 m over a 140 m sea and a 75 m lock left the navigation on its IMU down to 65 m.
sensors:
  imu: {rate_hz: 50, gyro_noise_density: 3.3936e-4, gyro_bias_random_walk: 3.8785e-5, gyro_turn_on_bias_sigma: 0.0087,
        gyro_bias_correlation_time_s: 1000, gyro_quant_rad_s: 6.98e-4, accel_noise_density: 0.004,
        accel_bias_random_walk: 0.006, accel_bias_correlation_time_s: 300, accel_turn_on_bias_sigma: 0.02,
        accel_quant_m_s2: 0.00817}
  compass: {rate_hz: 30, noise_gauss: 0.00105}
  pressure: {rate_hz: 20, noise_hpa: 0.2, quant_hpa: 0.25, latency_s: 0.02}
  dvl: {rate_hz: 4, noise_m_s: 0.005, turn_on_bias_sigma_m_s: 0.001, min_altitude_m: 0.3, max_altitude_m: 200.0, latency_s: 0.05}
  gps: {rate_hz: 5, noise_h_m: 2.1, noise_v_m: 4.0, max_depth_m: 0.3}
