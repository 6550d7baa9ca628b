# The autopilot's own description of the ship (params/vehicles/ship.yaml is the simulator's
# plant, which the autopilot never opens). The paper's model is the only source an engineer
# has for this vehicle, so the nominal numbers are the paper's, as the plant's are; model
# error comes from sitl --perturb. docs/NOMINAL_MODEL.md.
# The underactuated surface vessel of seed 003's simulations (Huang, Zhang,
# Xu, Wei, J. Mar. Sci. Eng. 2026, 14, 402), section 5, as a 3-DOF model:
# the 6-DOF plant with heave, roll and pitch held (dof_mask), so one code
# path serves every vehicle. Seed 003 eq. 2:
#   m_u u_dot = m_v v r + f_u + tau_u,  m_v v_dot = -m_u u r + f_v,
#   m_r r_dot = (m_u - m_v) u v + f_r + tau_r,
# which is this plant's C_RB + C_A with m_u = m - X_udot, m_v = m - Y_vdot,
# m_r = I_z - N_rdot (the Coriolis terms of a diagonal M). 
name: ship-seed003
description: underactuated ship of seed 003 section 5 (m_u 121e3, m_v 177.5e3, m_r 637e5), 3-DOF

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

# Actuators as seed 003's simulation has them (the plant: params/vehicles/ship-seed003.yaml): no lag,
# 4e6 N and 4e7 N m, the backlash-like hysteresis of eq. 3 in newtons (Lambda = 1 per N, i.e. the
# limit on the normalised command). docs/EXPERIMENTS.md, "Seed 003's Table 1".
thrusters:
  - {name: tau_u, position_m: [0.0, 0.0, 0.0], direction: [1, 0, 0], max_forward_n: 4.0e+6, max_reverse_n: 4.0e+6,
     time_constant_s: 0.0, curve: linear, hysteresis: {c: 1.0, lambda: 4.0e+6, b1: 0.346}}
  - {name: tau_r, kind: moment, position_m: [0.0, 0.0, 0.0], direction: [0, 0, 1], max_forward_n: 4.0e+7, max_reverse_n: 4.0e+7,
     time_constant_s: 0.0, curve: linear, hysteresis: {c: 1.0, lambda: 4.0e+7, b1: 0.346}}

