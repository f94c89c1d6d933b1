# Quasistatic MPC (Jain et al. 2013), the paper's baseline; controllers/quasistatic_mpc.py.
# Defaults: the values of the original code (docs/design.md §2). Kp is the simulated arm's (world.arm),
# named here so that the trial key records it; a controller.params value other than the arm's
# is refused.
name: quasistatic_mpc
params:
  k_c: 1000.0         # k_c, model contact stiffness K_c = k_c n̂n̂ᵀ [N/m]
  w: 1.0e-5           # w, weight of the joint-torque term w‖K_j Δφ‖² [m²/(N·m)²]
  delta: 0.2          # δ, offset of the term Σ (Δf_i + δ)² − δ² for forces above f_thr [N]
  force_rate: 10.0    # ḟ_max, force change bound |Δf_i| ≤ ḟ_max·Δt below threshold [N/s]
  hand_speed: 0.05    # v_hand, hand step Δx_g = min(‖goal − x_ee‖, v_hand·Δt) [m/s]
  df_above_max: -0.01 # δf_max for a contact already above f_thr: the force must drop [N]
  df_above_min: -10.0 # δf_min for a contact already above f_thr [N]
  Kp: ${world.arm.Kp}     # K_j = K_p diagonal, joint stiffness of the impedance controller [N·m/rad]: the simulated arm's
  solver: daqp        # the QP solver of each step: daqp or piqp (controller revision 1's); controllers/solvers.py
  perturb: null       # ε: each command Δq_eq times (1 + ε), the re-baseline's noise floor (docs/benchmarks.md); off
