# Dynamic MPC (Killpack, Kapusta, Kemp 2016, §3.4, Eqs. 26-35); controllers/dynamic_mpc.py.
# Defaults: the original simulation values (docs/design.md §3) with dq_max = 0.1 rad (docs/design.md §7).
# Kp, Kd are the simulated arm's (world.arm), named here so that the trial key records the
# model's gains; a controller.params value other than the arm's is refused.
name: dynamic_mpc
params:
  alpha: 239.0        # α, weight of the end-effector waypoint term, Eq. 26 [1/m²]
  beta: 255.0         # β, weight of predicted force above f_thr (hinge), Eq. 27 [1/N]
  zeta: 0.743         # ζ, weight of force change faster than df_rate (hinge), Eq. 28 [1/N]
  mu: 15.0            # μ, weight of control effort ‖Δq_eq[k]‖², Eq. 29 [1/rad²]; > 0
  waypoint: 0.015     # waypoint step size toward the goal for Δx_des, Eq. 26 [m]
  dq_max: 0.1         # Δq_max,eq, bound on each |Δq_eq[k]| entry, Eq. 34 [rad]
  df_rate: 35.0       # Δf_rate, allowed force change per model step, Eq. 28 [N]
  impact_dt_a: 0.825  # a in Δt_impact = a + b·f_thr, Eq. 35 [s]
  impact_dt_b: -0.025 # b in Δt_impact = a + b·f_thr, Eq. 35 [s/N] (Δt_impact ≥ 0.01 s)
  d_impact: 0.02      # d_impact, impact moment arm, Eqs. 22 and 35 [m]
  k_c: 48000.0        # k_c, model contact stiffness K_c = k_c n̂n̂ᵀ, Eq. 4 [N/m] (testbed value)
  H_u: 4              # H_u, last horizon step with free Δq_eq, Eqs. 26-34 [steps]
  H_y: 1              # H_y, further steps with Δq_eq = 0; horizon N = H_u + H_y + 1 [steps]
  Kp: ${world.arm.Kp}     # K_p diagonal, joint stiffness of the impedance controller, Eq. 1 [N·m/rad]: the simulated arm's
  Kd: ${world.arm.Kd}     # K_d diagonal, joint damping of the impedance controller, Eq. 1 [N·m·s/rad]: the simulated arm's
  dt_d: 0.01          # Δt_d, discretisation step of the model, Eqs. 18-19 [s]
  # Paper §7.2 (DARCI) options, all off (null); off, they are left out of the trial key.
  tau_max: null       # τ_max = −τ_min per joint, Eq. 36's torque limit in place of Eq. 34's dq_max [N·m]
  impulse_weight: null  # Eq. 35 moved into the cost: weight of the impulse excess (a hinge) [1/(N·m·s)]
  grav_k_i: null      # k_i of the integral term d_grav, Eq. 37 / Algorithm 1 [-]; needs grav_x_th
  grav_x_th: null     # x_th of Algorithm 1: integrate while ‖goal − x_ee‖ < x_th, ‖e_int‖ ≤ x_th [m]
  # The lab code's force rows (docs/results.md, "The rare-force gap"), off (null) by default.
  force_margin: null  # Eq. 27's hinge starts at f_thr − force_margin [N]; the lab: 1
  force_scale: null   # c: contact i's Eq. 27-28 terms divided by c·|f_thr − margin − f_i| [1/N]; the lab: 100
  solver: daqp        # the QP solver of each step: daqp or piqp (controller revision 1's); controllers/solvers.py
  perturb: null       # ε: each command Δq_eq times (1 + ε), the re-baseline's noise floor (docs/benchmarks.md); off
