# Quasistatic MPC (Jain et al. 2013) as the lab ran it for Table 1: the QP of quasistatic_mpc
# (docs/design.md §2) inside the lab's loop; controllers/quasistatic_paper.py, docs/quasistatic_original.md.
# Sources: hrl-haptic-manip, branch mpc_quasi-static_three_link_tests (QS) at 5436e2e;
#   ES = hrl_haptic_controllers_darpa_m3/src/hrl_haptic_controllers_darpa_m3/epc_skin.py,
#   ESM = .../epc_skin_math.py, SW = sandbox_advait_darpa_m3/src/mid_level_control/
#   switch_among_controllers_node.py, SIM = hrl_software_simulation_darpa_m3/src/simulator.cpp.
name: quasistatic_mpc_paper
params:
  k_c: 1000.0         # k_c, contact stiffness K_ci = k_c n̂n̂ᵀ, fixed: the online estimate is commented out [N/m] (SW:638 'k': 1000.; ES:326-341)
  w: 1.0e-5           # w, weight of the "min jerk" term w‖K_j Δφ‖² [m²/(N·m)²] (ES:631 jerk_opt_weight)
  delta: 0.2          # δ, offset of Σ (Δf_i + δ)² − δ² for forces above f_thr [N] (ESM:193-194)
  force_rate: 10.0    # ḟ_max, force change bound |Δf_i| ≤ ḟ_max·min(N, 2)·Δt [N/s] (ES:630, 705; period cap ES:578)
  hand_speed: 0.05    # v_hand, hand step Δx_g = min(‖goal − x_ee‖, v_hand·Δt), 0.5 mm per 10 ms [m/s] (SW:640; ES:686, 460-473)
  df_above_max: -0.01 # δf_max for a contact already above f_thr: the force must drop [N] (ES:941)
  df_above_min: -10.0 # δf_min for a contact already above f_thr [N] (ES:942)
  Kp: ${world.arm.Kp}     # K_j = K_p diagonal, joint stiffness [N·m/rad]: the simulated arm's (three_link_planar_common.py:26 b_jt_kp; docs/design.md §1)
  solver: daqp        # the QP solver of each step: daqp or piqp (controller revision 1's); controllers/solvers.py
  perturb: null       # ε: each command Δq_eq times (1 + ε), the re-baseline's noise floor (docs/benchmarks.md); off
  ep_lag_ticks: 1     # L, command built on the equilibrium of L ticks ago, q_eq[k+1] = q_eq[k−L] + Δφ_k [ticks] (stale echo: ES:880-883, 1000; gen_sim_arms.py:44,51-53,73-76; SIM:101-105, 127-142; inference, ~60 %)
  obs_delay_ticks: 1  # d, QP built on the observation of d ticks ago: q, skin and echo came in one 10 ms publication [ticks] (SIM:101-105, simulator.h:445-450; inference)
  control_period_ticks: 1  # N, a new command every N ticks (N = 2 with L = 0 is the other explanation, a 20 ms loop) [ticks] (SW:649 'time_step': 0.01)
  jep_box_scale: 10.0 # b, bounds b(q_min − φ) ≤ Δφ ≤ b(q_max − φ); 0 = off [-] (ESM:207-217 "HACK ... lb = lb * 10.")
