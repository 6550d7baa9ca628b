# The "Arctic AUV" of seed 001 (Wu, Han, Hui): a hover-capable frame AUV with
# six thrusters and four actuated degrees of freedom (surge, sway, heave, yaw).
# Body frame FRD with its origin at the centre of gravity (r_g = 0).
# Every number says where it comes from. "seed 001": docs/REFERENCES.md.
name: arctic
# All six DOF move (seed 001 controls four; roll and pitch are left to the
# restoring moment). 1 = free, 0 = held: surge sway heave roll pitch yaw.
dof_mask: [1, 1, 1, 1, 1, 1]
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
  # Centre of buoyancy above the centre of gravity: r_B = [0 0 -BG_z] (seed 001
  # section 3, eq. 10). Roll and pitch are passively stable through this
  # metacentric height: restoring moment W BG_z sin(theta) (seed 001 eq. 13).
  # BG_z = 0.10 m is assumed (seed 001 gives no number), typical of a frame
  # vehicle with top floats; it gives natural periods of 2 pi sqrt((I - K_pdot) / (W BG_z))
  # = 1.7 s in roll and 2 pi sqrt((I_y - M_qdot) / (W BG_z)) = 4.5 s in pitch.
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
  # Z_wdot: calibrated to seed 001's depth model, not the spheroid (-239.9), see
  # linear_damping.Z_w below.
  # Y_vdot: -60, a quarter of the spheroid's -239.9. With the yaw damping that
  # seed 001's identification implies (N_rr below), the spheroid's sway added
  # mass makes a Munk moment (Y_vdot - X_udot) u v that leaves the vehicle
  # directionally unstable at 1 knot - it could not have flown the paper's
  # 1-knot heading experiments (section 7.2). An open frame entrains far less
  # water sideways than a solid spheroid of its length; -60 keeps it stable at
  # 1 knot with the 3 s heading dead time. Sway and hover yaw are unaffected
  # otherwise (the heading identification does not change).
  added_mass:
    X_udot: -23.6
    Y_vdot: -60.0
    Z_wdot: -117.0
    K_pdot: 0.0
    M_qdot: -35.7
    N_rdot: -35.7
  # Linear damping. Yaw: set so that the linearised yaw time constant
  # (I_z - N_rdot) / -N_r equals the 3.3531 s identified in seed 001 Table 3
  # (eq. 54). Surge, sway, heave: (m - X_udot) / T with an assumed low-speed
  # time constant T = 5 s. Roll, pitch: 0.3 of critical damping of the
  # restoring oscillator, 2 * 0.3 * sqrt((I - K_pdot) * W * BG).
  # Heave (Z_w, with Z_wdot above): calibrated to seed 001's depth model (eq. 59,
  # tau = 0.4965 s, K = 0.0042) with the paper's depth read in centimetres. In
  # metres, K = 0.0042 m/s per unit with one unit = 0.049 N (55.062 units hold the
  # 2.7 N buoyancy, 7.1.2) needs damping 0.049 / 0.0042 = 11.7 N s/m and an
  # effective mass tau x 11.7 = 5.8 kg for a 280 kg vehicle: impossible. In cm
  # (K = 4.2e-5 m/s per unit) the same unit gives damping 0.049035 / 4.2e-5 =
  # 1167 N s/m and a mass tau x 1167 = 579 kg, close to 280 kg + the spheroid's 240 kg,
  # and the paper's depth PD (Kp 60, Kd 40 per cm) leaves 55 / 60 = 0.9 cm of offset.
  # So Z_w = -1167 (the paper's K) and the hydrodynamic time constant is set below
  # the paper's 0.4965 s, because the paper's tau is the loop's: the 0.1 s thruster
  # lag and the 0.5 s sampling add to it. Measured (params/scenarios/ident-depth.yaml,
  # rate ARX): hydrodynamic 0.496 s identifies as 0.57-0.60 s, 0.34 s as 0.515 s.
  # (m - Z_wdot) = 0.34 s x 1167 = 397 kg: Z_wdot = -117 kg, 0.42 of the displaced
  # water (an open frame lets water through; the spheroid's 0.86 is the upper end).
  # The old figures (Z_w -104 = (m - Z_wdot) / 5 s assumed, Z_wdot -239.9) gave
  # K = 4.7e-4 m/s per unit and tau 5 s: ten times off the paper either way.
  linear_damping:
    X_u: -60.7
    Y_v: -104.0
    Z_w: -1167.0
    K_p: -44.3
    M_q: -118.0
    N_r: -41.0
  # Quadratic drag, 0.5 rho Cd A with Cd = 1.0 in surge (bluff frame) and 1.2
  # across (flat plate): A = 0.42 m^2 (front), 1.4 m^2 (side), 1.2 m^2 (top).
  # Rotations by strip theory, 0.5 rho Cd h * integral |x|^3 dx over the hull.
  # N_rr: calibrated to seed 001's heading identification, 0.1 of the strip-theory
  # -215.3. The paper's pool record fits a linear model (eq. 54, K = 0.0286) under
  # its PD, Kp 10, Kd 20, whose +/-20 deg steps turn at up to 0.1 rad/s; with the strip
  # value the quadratic term is 2 x 215 x 0.1 = 43 N m s/rad against the linear 41
  # there, and the identified K came out 0.0206 (-28 %) and tau 2.7 s (rate ARX,
  # params/scenarios/ident-heading.yaml). At -21.5 the same run identifies K 0.0259,
  # tau 3.29 s, d = 6 (output error). An open frame's rotating flat-plate strip
  # estimate (Cd 1.2 over the full side) overstates its yaw drag at these rates.
  quadratic_damping:
    X_uu: -215.0
    Y_vv: -861.0
    Z_ww: -738.0
    K_pp: -14.2
    M_qq: -184.5
    N_rr: -21.5                  # strip theory -215.3; see above

# The "control quantity" of seed 001. The paper's controllers output a
# dimensionless control quantity U (Figs. 9, 11, 12); section 7.1.2 relates
# it to thrust: in steady depth hold the vertical pair's mean U = 55.062
# overcomes the 2.7 N positive buoyancy, and "U = 55.062 corresponds to a
# propeller thrust of 0.32 kg". So 1 unit of U = 0.32 kgf x 9.80665 / 55.062
# = 0.0570 N of vertical thrust (the pair's total). The paper's own cross-check
# ("the combined thrust of the two propellers is 0.27 kg" = 2.65 N ~ 2.7 N)
# agrees with the buoyancy to 2 %; the 0.32 / 0.27 kg pair is not reconciled
# in the text. A linear scale is what the paper implies, which is why the
# thrusters below use curve: linear. The heading channel's identified gain
# K = 0.0286 (eq. 54) is per unit of the same U.
control_quantity:
  u_reference: 55.062            # seed 001 section 7.1.2, mean U in steady depth hold
  thrust_reference_kgf: 0.32     # seed 001 section 7.1.2
  newton_per_unit: 0.0570        # 0.32 * 9.80665 / 55.062
  buoyancy_check_n: 2.65         # 0.27 kgf "combined thrust of the two propellers"
  # The autopilot's CU_FORCE_N is 2.7 / 55.062 = 0.049035 N (the buoyancy figure, which
  # the 0.27 kgf check confirms); the simulated heave and yaw channels are calibrated
  # with it (hydrodynamics above). Units of the identified models: heading in deg
  # (K = 0.0286 deg/s per unit), depth in cm (K = 0.0042 cm/s per unit); the depth
  # reading is the only one under which the paper's depth K, tau, U and 2.7 N fit a
  # 280 kg vehicle (docs/EXPERIMENTS.md).
  depth_model_units: cm

# Seed 001 section 7.1.1 (Table 2): the heading loop's residual variance is
# least at d = 6 samples of 0.5 s, a 3 s dead time, with tau = 3.3531 s and
# K = 0.0286 (eq. 54); the depth loop's is least at d = 0 (Table 4). The paper
# does not say where the delay arises. Here it is a per-thruster transport
# delay (delay_s) on every thruster that steers: the two main thrusters AND
# the two channel (lateral) thrusters, because at x = +/-0.55 m the lateral
# pair makes a yaw moment too and the allocator uses it for yaw. Surge and
# sway therefore see the same 3 s delay (seed 001 identifies neither); the
# vertical pair has none (depth loop d = 0).
heading_dead_time:
  delay_s: 3.0
  source: seed 001 section 7.1.1, Table 2 (d = 6 at 0.5 s sampling)
  modelled_as: delay_s on main_port, main_stbd, lat_fwd, lat_aft

# Six thrusters in seed 001's arrangement (section 2, Fig. 2): two horizontal
# main thrusters (surge and yaw), two horizontal channel thrusters (sway), two
# vertical thrusters (heave). Positions in body FRD from the centre of gravity,
# directions as unit vectors of positive thrust. A positive vertical command
# pushes the vehicle down. The autopilot reads this section as its frame
# definition (ArduSub's motor matrix idea; it reads name, position_m,
# direction, max_forward_n, max_reverse_n); sitl reads all of it.
# Thrust limits, lag: assumed figures for a typical 8 kgf ROV thruster (seed 001
# gives no thruster data). curve: linear per the control-quantity scale above.
# dead_zone 0: seed 001 gives none (a Blue Robotics Basic ESC's +/-25 us band
# would be 0.0625). efficiency 1: healthy (SIM_THRn_EFF scales it at run time).
thrusters:
  - {name: main_port, position_m: [-0.80, -0.20, 0.0], direction: [1, 0, 0], max_forward_n: 80.0, max_reverse_n: 60.0,
     time_constant_s: 0.10, curve: linear, dead_zone: 0.0, delay_s: 3.0, efficiency: 1.0}
  - {name: main_stbd, position_m: [-0.80,  0.20, 0.0], direction: [1, 0, 0], max_forward_n: 80.0, max_reverse_n: 60.0,
     time_constant_s: 0.10, curve: linear, dead_zone: 0.0, delay_s: 3.0, efficiency: 1.0}
  - {name: lat_fwd,   position_m: [ 0.55,  0.00, 0.0], direction: [0, 1, 0], max_forward_n: 80.0, max_reverse_n: 60.0,
     time_constant_s: 0.10, curve: linear, dead_zone: 0.0, delay_s: 3.0, efficiency: 1.0}
  - {name: lat_aft,   position_m: [-0.55,  0.00, 0.0], direction: [0, 1, 0], max_forward_n: 80.0, max_reverse_n: 60.0,
     time_constant_s: 0.10, curve: linear, dead_zone: 0.0, delay_s: 3.0, efficiency: 1.0}
  - {name: vert_fwd,  position_m: [ 0.60,  0.00, 0.0], direction: [0, 0, 1], max_forward_n: 80.0, max_reverse_n: 60.0,
     time_constant_s: 0.10, curve: linear, dead_zone: 0.0, delay_s: 0.0, efficiency: 1.0}
  - {name: vert_aft,  position_m: [-0.60,  0.00, 0.0], direction: [0, 0, 1], max_forward_n: 80.0, max_reverse_n: 60.0,
     time_constant_s: 0.10, curve: linear, dead_zone: 0.0, delay_s: 0.0, efficiency: 1.0}

# Sensors (seed 001 section 2: TCM electronic compass, DVL, OCTANS INS, depth
# gauge). Each at its own rate; a sensor faster than the 50 Hz frame rate is
# read once per frame. "assumed" marks a figure no cited source gives.
sensors:
  # Raw inertial sensor: the ADIS16448 figures used by the rotors_simulator
  # Gazebo IMU plugin (ethz-asl, gazebo_imu_plugin.h, "default values for the
  # ADIS16448 IMU", from the ADIS16448 datasheet): gyro noise density
  # 2 * 35 deg/h/sqrt(Hz) = 3.3936e-4 rad/s/sqrt(Hz), gyro bias random walk
  # 2 * 4 deg/h/sqrt(h) = 3.8785e-5 rad/s^2/sqrt(Hz), turn-on bias 0.5 deg/s =
  # 0.0087 rad/s; accel noise density 2 * 2e-3 = 0.004 m/s^2/sqrt(Hz), bias
  # random walk 2 * 3e-3 = 0.006 m/s^3/sqrt(Hz), turn-on bias 20 mg = 0.196 m/s^2.
  # The plugin's bias is first-order Gauss-Markov, not an unbounded walk: bias
  # correlation time 1000 s (gyro) and 300 s (accel), started from 0 about the
  # turn-on bias (steady spread RW x sqrt(tau / 2): 8.7e-4 rad/s, 0.073 m/s^2).
  # Resolution (ADIS16448 datasheet): gyro 0.04 deg/s/LSB, accel 0.833 mg/LSB.
  # The Arctic AUV's OCTANS is a FOG INS far better than this; a MEMS part is
  # the harder, more common case for an autopilot. Latency: one sample, taken as 0.
  imu:
    rate_hz: 50
    gyro_noise_density: 3.3936e-4
    gyro_bias_random_walk: 3.8785e-5
    gyro_bias_correlation_time_s: 1000
    gyro_turn_on_bias_sigma: 0.0087
    gyro_quant_rad_s: 6.98e-4
    accel_noise_density: 0.004
    accel_bias_random_walk: 0.006
    accel_bias_correlation_time_s: 300
    accel_turn_on_bias_sigma: 0.02
    accel_quant_m_s2: 0.00817
    latency_s: 0.0
  # PNI TCM electronic compass (seed 001): heading accuracy 0.3 deg rms and
  # 0.1 deg resolution (PNI TCM user manual, specifications), as field noise
  # |H| x 0.3 deg = 0.20 G x 0.00524 rad = 0.00105 G per axis. Rate 30 Hz
  # (the TCM's maximum output rate is of that order; assumed). Latency assumed 0.
  compass:
    rate_hz: 30
    noise_gauss: 0.00105
    quant_gauss: 0.0
    latency_s: 0.0
  # Depth gauge: TE MS5837-30BA (as in the Blue Robotics Bar30): RMS resolution
  # 0.2 mbar at OSR 8192, output resolution 0.25 mbar (rev C2 datasheet,
  # pressure calculation), ~18 ms per conversion, so a pressure + temperature
  # pair every ~40 ms: 20 Hz with 20 ms latency. 1 hPa ~ 1 cm of sea water.
  pressure:
    rate_hz: 20
    noise_hpa: 0.2
    quant_hpa: 0.25
    latency_s: 0.02
  # DVL: Nortek DVL1000 class; bottom-track range 0.3 - 75 m (Nortek DVL1000
  # datasheet; VideoRay's integration notes: "limited to about 75 m"),
  # long-term accuracy +/-0.1 % +/-0.1 cm/s (datasheet) as a turn-on bias of
  # 0.001 m/s; single-ping noise 0.005 m/s, 4 Hz and 50 ms latency assumed
  # (the datasheet's precision depends on speed and ping setup). Four Janus
  # beams at 30 deg (the DVL1000's geometry); the noise grows by 0.2 % of the
  # speed and each beam's range has 0.2 % noise (both assumed); a beam meeting
  # the bottom at more than 60 deg incidence loses lock (assumed).
  dvl:
    rate_hz: 4
    noise_m_s: 0.005
    noise_frac: 0.002
    range_noise_frac: 0.002
    beam_angle_deg: 30
    max_incidence_deg: 60
    turn_on_bias_sigma_m_s: 0.001
    min_altitude_m: 0.3
    max_altitude_m: 75.0
    latency_s: 0.05
  # GPS antenna on the top: fix only at the surface (CG depth < 0.4 m). u-blox
  # NEO-M8 class: 2.5 m CEP horizontal (u-blox NEO-M8 datasheet) = 2.1 m per
  # axis; vertical 4 m assumed; 5 Hz. White here. Most of a real single receiver's
  # error is slow (geometry, ionosphere, multipath): sitl models it as a first-order
  # Gauss-Markov error per axis (gm_h_m, gm_v_m, gm_tau_s; docs/PLANT.md section 5).
  # The realistic split, noise_h_m 0.7, noise_v_m 1.4, gm_h_m 2.0, gm_v_m 3.75,
  # gm_tau_s 300, is not the default: with it no surface wait can remove the 2 m
  # offset and the survey criteria (0.5 m cross-track, "reached" on truth) cannot
  # hold with this receiver class (docs/NAVIGATION.md, measured).
  gps:
    rate_hz: 5
    noise_h_m: 2.1
    noise_v_m: 4.0
    max_depth_m: 0.4         # CG depth: the antenna is on top of the 0.7 m hull, which floats with its CG 0.35 m down
