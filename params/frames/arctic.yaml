# The autopilot's own description of the Arctic AUV (seed 001: "Arctic AUV",
# Wu, Han, Hui): what its engineer wrote before sea trials. It is NOT the
# simulator's plant (params/vehicles/arctic.yaml, which the autopilot never
# opens): every number below comes from the paper's identified models
# (Tables 3 and 5, eq. 54 and 59) or a textbook estimate (Fossen 2021:
# Lamb's spheroid added mass, strip theory, a flat-plate drag coefficient),
# each with its source. docs/NOMINAL_MODEL.md lists them beside the plant's.
# Body frame FRD, origin at the centre of gravity. Read by
# autopilot/control/allocation.load_frame (thrusters) and
# autopilot/coordination/faults.load_nominal_model (the rest).
name: arctic
description: Arctic AUV (seed 001), 2 x 0.6 x 0.7 m, 280 kg, six thrusters; the nominal model

rigid_body:
  mass_kg: 280.0                 # seed 001 section 2, weight in air
  # A uniform box of 2 x 0.6 x 0.7 m (seed 001 section 2): m/12 (b^2 + c^2).
  inertia_kg_m2: [19.83, 104.77, 101.73]
  residual_buoyancy_n: 2.7       # seed 001 section 7.1.2, positive buoyancy

hydrodynamics:
  # Added mass: the displaced volume (0.2734 m^3) as a prolate spheroid of the
  # vehicle's length, a = 1.0 m, b = 0.2555 m, with Lamb's k-factors k1 0.0841,
  # k2 0.8560, k' 0.5981 (Fossen 2021, section 8.4.2): m_f = rho V = 280.3 kg,
  # X_udot = -k1 m_f, Y_vdot = -k2 m_f, M_qdot = N_rdot = -k' m_f (a^2 + b^2) / 5.
  # Z_wdot = Y_vdot by the spheroid's symmetry. (Seed 001's depth model, eq. 59 with
  # Table 5's tau 0.4965 s and Z_w below, would give m - Z_wdot = tau |Z_w| = 579.7 kg,
  # Z_wdot = -299.7; its tau is identified on the closed loop at 0.5 s sampling and
  # includes the thrusters' lag, so the spheroid is kept: the two are 12 % apart.)
  # The added-mass Coriolis terms (C_A: the Munk moment (Y_vdot - X_udot) u v and its sway and
  # surge kin) are left out of the manoeuvring predictor, as seed 001's own design model does
  # ("Coriolis and centripetal force can be ignored at low speed", eq. 6): with the solid
  # spheroid's Y_vdot above they would make the model directionally unstable at 1 knot, which
  # the paper's 1-knot heading experiments (section 7.2) show the vehicle is not. The rigid-body
  # terms (kinematics, not a coefficient) stay.
  added_mass_coriolis: false
  added_mass:
    X_udot: -23.6
    Y_vdot: -239.9
    Z_wdot: -239.9
    K_pdot: 0.0
    M_qdot: -35.7
    N_rdot: -35.7
  # Linear damping.
  # N_r: seed 001 eq. 54 (Table 3, d = 6): tau = 3.3531 s = (I_z - N_rdot) / -N_r.
  # Z_w: seed 001 eq. 59 (Table 5, d = 0): K = 0.0042 cm/s per control unit, one
  #   unit = 2.7 N / 55.062 = 0.049035 N (section 7.1.2), so -Z_w = 0.049035 / 4.2e-5.
  # X_u, Y_v: (m - X_udot) / T with a low-speed time constant T = 5 s (assumed;
  #   the paper identifies neither). K_p, M_q: 0.3 of critical for the restoring
  #   oscillator with BG_z 0.10 m (assumed), 2 * 0.3 * sqrt((I - K_pdot) W BG_z).
  linear_damping:
    X_u: -60.7
    Y_v: -104.0
    Z_w: -1167.5
    K_p: -44.3
    M_q: -118.0
    N_r: -41.0
  # Quadratic drag: 0.5 rho Cd A, Cd 1.0 in surge (bluff frame), 1.2 across
  # (flat plate) on A = 0.42 m^2 front, 1.4 m^2 side, 1.2 m^2 top. Roll and
  # pitch by strip theory, 0.5 rho Cd h * integral |x|^3 dx over the hull.
  # N_rr: 0. Seed 001's heading model (eq. 54) is linear and fits its pool
  #   record at the rates it flew (up to ~0.1 rad/s); strip theory's -215.3
  #   would double the damping there and contradict the identified tau and K.
  quadratic_damping:
    X_uu: -215.0
    Y_vv: -861.0
    Z_ww: -738.0
    K_pp: -14.2
    M_qq: -184.5
    N_rr: 0.0

# Six thrusters in seed 001's arrangement (section 2, Fig. 2). Positions body FRD
# from the centre of gravity (read off the drawing), unit directions of positive
# thrust; a positive vertical command pushes down. Limits and lag: a typical
# 8 kgf ROV thruster's datasheet class (80 N forward, 60 N reverse, 0.1 s).
# delay_s: seed 001 section 7.1.1, Table 2: the heading loop's residual variance
# is least at d = 6 samples of 0.5 s, a 3 s dead time, taken on every thruster
# that steers (mains and laterals); the depth loop's is least at d = 0 (Table 4).
thrusters:
  - {name: main_port, position_m: [-0.80, -0.20, 0.0], direction: [1, 0, 0], max_forward_n: 80.0, max_reverse_n: 60.0,
     time_constant_s: 0.10, delay_s: 3.0}
  - {name: main_stbd, position_m: [-0.80,  0.20, 0.0], direction: [1, 0, 0], max_forward_n: 80.0, max_reverse_n: 60.0,
     time_constant_s: 0.10, delay_s: 3.0}
  - {name: lat_fwd,   position_m: [ 0.55,  0.00, 0.0], direction: [0, 1, 0], max_forward_n: 80.0, max_reverse_n: 60.0,
     time_constant_s: 0.10, delay_s: 3.0}
  - {name: lat_aft,   position_m: [-0.55,  0.00, 0.0], direction: [0, 1, 0], max_forward_n: 80.0, max_reverse_n: 60.0,
     time_constant_s: 0.10, delay_s: 3.0}
  - {name: vert_fwd,  position_m: [ 0.60,  0.00, 0.0], direction: [0, 0, 1], max_forward_n: 80.0, max_reverse_n: 60.0,
     time_constant_s: 0.10, delay_s: 0.0}
  - {name: vert_aft,  position_m: [-0.60,  0.00, 0.0], direction: [0, 0, 1], max_forward_n: 80.0, max_reverse_n: 60.0,
     time_constant_s: 0.10, delay_s: 0.0}
