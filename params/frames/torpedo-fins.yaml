# The autopilot's own description of the finned torpedo (params/vehicles/torpedo-fins.yaml is the
# simulator's plant, which the autopilot never opens): seed 002's hull (Table 1) as in
# params/frames/torpedo.yaml, with a propeller and two fin pairs. A fin is flown as the moment its
# lift makes about the CG (autopilot/vehicle.py): k = rho A C_L_delta / 2 = 1025 x 0.04 x 0.7 / 2
# = 14.35 N s^2/(m^2 rad) for the stern planes and 10.25 for the rudders (the designer's areas
# and REMUS 100's lift slopes, Fossen 2021 / PythonVehicleSimulator), limits given at 1.5 m/s.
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

thrusters:
  - {name: propeller, position_m: [0.0, 0.0, 0.0], direction: [1, 0, 0], max_forward_n: 500.0, max_reverse_n: 300.0,
     time_constant_s: 0.0}
  - {name: stern_planes, kind: fin, position_m: [-1.25, 0.0, 0.0], direction: [0, 0, 1], lift_n_s2_m2_rad: 14.35,
     max_deflection_deg: 30.0, reference_speed_m_s: 1.5, min_speed_m_s: 0.3, time_constant_s: 0.1}
  - {name: rudders, kind: fin, position_m: [-1.25, 0.0, 0.0], direction: [0, -1, 0], lift_n_s2_m2_rad: 10.25,
     max_deflection_deg: 30.0, reference_speed_m_s: 1.5, min_speed_m_s: 0.3, time_constant_s: 0.1}
