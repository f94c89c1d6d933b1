# Dynamic MPC with the paper's §7.2 adaptation for DARCI (controllers/dynamic_mpc.py): the
# joint-torque limit of Eq. 36 in place of Eq. 34's dq_max, the impulse-momentum constraint
# (Eq. 35) moved into the cost, the gravity integral term d_grav (Eq. 37, Algorithm 1),
# H_u = 2, H_y = 3 and Δt_d = 40 ms, run at 25 Hz (world.control_dt=0.04, set by the
# foliage, post and multicontact presets). The other parameters are the simulation's, as
# the paper kept them, but the two §7.2 retuned without giving their values: Δt_impulse =
# 4 s (the value §8 states) and the waypoint, 3 cm (with the simulation's 1.5 cm the arm
# stalled 10-18 cm short of goals in free space, where the 10 % gravity-model error's sag
# balances the waypoint's pull outside d_grav's x_th; 2 of 30 foliage trials). τ_max, the impulse weight, k_i and x_th are not in the paper: our choices;
# τ_max is the arm's (world.arm.tau_max, so this config fits any arm that states one).
defaults:
  - dynamic_mpc
  - _self_
name: dynamic_mpc_darci
kind: dynamic_mpc
params:
  H_u: 2
  H_y: 3
  dt_d: 0.04
  waypoint: 0.03      # [m] Eq. 26's waypoint step (simulation: 0.015)
  impact_dt_a: 4.0    # Δt_impulse = 4 s for every f_thr (§8)
  impact_dt_b: 0.0
  tau_max: ${world.arm.tau_max}  # [N·m] Eq. 36: the arm's (conf/arm/*.yaml)
  impulse_weight: 100.0   # [1/(N·m·s)]
  grav_k_i: 0.05      # k_i of Algorithm 1
  grav_x_th: 0.05     # x_th of Algorithm 1 [m]
