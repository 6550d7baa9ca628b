# The "Arctic AUV" of seed 001 (Wu, Han, Hui): a hover-capable frame AUV with
# six thrusters and four actuated degrees of freedom (surge, sway, heave, yaw).
# Body frame FRD with its origin at the centre of gravity (r_g = 0).
# Every number says where it comes from. "seed 001" = ../shared/seeds/001_*.
name: arctic
description: Arctic AUV (seed 001), 2 x 0.6 x 0.7 m, 280 kg, six thrusters

rigid_body:
  mass_kg: 280.0                 # seed 001 section 2, weight in air
  length_m: 2.0                  # seed 001 section 2
  width_m: 0.6
  height_m: 0.7
  # Inertia of a uniform box of the stated size and mass, m/12 (b^2 + c^2).
  inertia_kg_m2: [19.83, 104.77, 101.73]
  # Positive buoyancy 2.7 N (seed 001 section 7.1.2): B = m g + 2.7 N, so the
  # displaced volume is (m g + 2.7) / (rho g) = 0.27344 m^3 at rho 1025.
  residual_buoyancy_n: 2.7
  # Centre of buoyancy above the centre of gravity (seed 001 eq. 10). Assumed
  # 0.10 m, a typical metacentric height for a frame vehicle with top floats.
  r_b_m: [0.0, 0.0, -0.10]

# Hydrodynamic coefficients, Fossen's notation and sign (negative derivatives;
# D(nu) = -diag(linear) - diag(quadratic) |nu|, M_A = -diag(added_mass)).
hydrodynamics:
  # Added mass: the displaced volume as a prolate spheroid of the vehicle's
  # length (a = 1.0 m, b = 0.2555 m, e = 0.967) with Lamb's k-factors
  # k1 = 0.0841, k2 = 0.8560, k' = 0.5981 (Fossen 2021, section 8.4.2,
  # the method of PythonVehicleSimulator's remus100): X_udot = -k1 m_f,
  # Y_vdot = Z_wdot = -k2 m_f, M_qdot = N_rdot = -k' I_f, with m_f = rho V
  # = 280.3 kg and I_f = m_f (a^2 + b^2) / 5. A spheroid has no roll added inertia.
  added_mass:
    X_udot: -23.6
    Y_vdot: -239.9
    Z_wdot: -239.9
    K_pdot: 0.0
    M_qdot: -35.7
    N_rdot: -35.7
  # Linear damping. Yaw: set so that the linearised yaw time constant
  # (I_z - N_rdot) / -N_r equals the 3.3531 s identified in seed 001 Table 3
  # (eq. 54). Surge, sway, heave: (m - X_udot) / T with an assumed low-speed
  # time constant T = 5 s. Roll, pitch: 0.3 of critical damping of the
  # restoring oscillator, 2 * 0.3 * sqrt((I - K_pdot) * W * BG).
  linear_damping:
    X_u: -60.7
    Y_v: -104.0
    Z_w: -104.0
    K_p: -44.3
    M_q: -118.0
    N_r: -41.0
  # Quadratic drag, 0.5 rho Cd A with Cd = 1.0 in surge (bluff frame) and 1.2
  # across (flat plate): A = 0.42 m^2 (front), 1.4 m^2 (side), 1.2 m^2 (top).
  # Rotations by strip theory, 0.5 rho Cd h * integral |x|^3 dx over the hull.
  quadratic_damping:
    X_uu: -215.0
    Y_vv: -861.0
    Z_ww: -738.0
    K_pp: -14.2
    M_qq: -184.5
    N_rr: -215.3

# Six thrusters in seed 001's arrangement (section 2, Fig. 2): two horizontal
# main thrusters (surge and yaw), two horizontal channel thrusters (sway), two
# vertical thrusters (heave). Positions in body FRD from the centre of gravity,
# directions as unit vectors of positive thrust. A positive vertical command
# pushes the vehicle down. The autopilot reads this section as its frame
# definition (ArduSub's motor matrix idea); sitl reads all of it.
thrusters:
  # Assumed figures for a typical 8 kgf ROV thruster (no datasheet in seed 001).
  - {name: main_port,  position_m: [-0.80, -0.20, 0.0], direction: [1, 0, 0], max_forward_n: 80.0, max_reverse_n: 60.0, time_constant_s: 0.10}
  - {name: main_stbd,  position_m: [-0.80,  0.20, 0.0], direction: [1, 0, 0], max_forward_n: 80.0, max_reverse_n: 60.0, time_constant_s: 0.10}
  - {name: lat_fwd,    position_m: [ 0.55,  0.00, 0.0], direction: [0, 1, 0], max_forward_n: 80.0, max_reverse_n: 60.0, time_constant_s: 0.10}
  - {name: lat_aft,    position_m: [-0.55,  0.00, 0.0], direction: [0, 1, 0], max_forward_n: 80.0, max_reverse_n: 60.0, time_constant_s: 0.10}
  - {name: vert_fwd,   position_m: [ 0.60,  0.00, 0.0], direction: [0, 0, 1], max_forward_n: 80.0, max_reverse_n: 60.0, time_constant_s: 0.10}
  - {name: vert_aft,   position_m: [-0.60,  0.00, 0.0], direction: [0, 0, 1], max_forward_n: 80.0, max_reverse_n: 60.0, time_constant_s: 0.10}

# Sensors. Noise figures are first-cut values of the right class; issue 3
# replaces them with datasheet-sourced models (rates, bias, latency).
sensors:
  imu:       {rate_hz: 50, gyro_noise_rad_s: 0.00087, accel_noise_m_s2: 0.02}   # ~0.05 deg/s per sample
  compass:   {rate_hz: 50, noise_gauss: 0.0015}                                # ~0.3 deg heading (TCM class)
  pressure:  {rate_hz: 50, noise_hpa: 1.0}                                     # 1 hPa ~ 1 cm of sea water
  dvl:       {rate_hz: 10, noise_m_s: 0.003, max_altitude_m: 80.0}
