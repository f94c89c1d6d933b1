# Dynamic MPC tuned by simulated annealing (campaign/tune); written by clutter-tune, do not edit: rerun the tuner.
# command: python -m campaign.tune tune.name=real task.timeout=30 anneal.maxfun=130
# budget: anneal.maxfun=130 (dual_annealing, no local search, seed 0, initial_temp 0.15); 130 evaluations logged in results/tune/real; 2 workers
# training set: 5 × 20 objects + 10 × 80 objects (seed 0, 'tune/' seed namespace) at 5, 15 N = 30 trials per evaluation, task.timeout 30 s
# cost per trial: 10·duration + 0.1·#(f ≥ f_thr) + 100·max(0, f_max − f_thr) + 25000·(goal not reached)
# best: evaluation 122, cost 55319.0 = time 2204.4 + force samples 128.4 + max force 27986.2 + failures 25000; 29/30 reached the goal, mean time 6.57 s
# start (x0): evaluation 0, cost 159778.3 = time 4324.7 + force samples 708.3 + max force 4745.3 + failures 150000; 24/30 reached the goal, mean time 10.52 s
# searched (value: start → tuned, range, scale):
#   alpha: 239 → 339.567, [1, 350], linear
#   beta: 255 → 140.991, [1, 350], linear
#   zeta: 0.743 → 0.0102529, [0.001, 1], log
#   mu: 15 → 0.209615, [0.1, 100], log
#   waypoint: 0.015 → 0.133735, [0.015, 1], log
#   dq_max: 0.1 → 3.14076, [0.01, 100], log
#   df_rate: 35 → 31.3708, [0.1, 100], log
#   impact_dt_a: 0.825 → 0.718632, [0.7, 2.5], linear
#   impact_dt_b: -0.025 → 0.0166259, [-0.027, 0.04], linear
name: dynamic_mpc_tuned
kind: dynamic_mpc
params:
  alpha: 339.567
  beta: 140.991
  zeta: 0.0102529
  mu: 0.209615
  waypoint: 0.133735
  dq_max: 3.14076
  df_rate: 31.3708
  impact_dt_a: 0.718632
  impact_dt_b: 0.0166259
  d_impact: 0.02
  k_c: 48000.0
  H_u: 4
  H_y: 1
  Kp: ${world.arm.Kp}
  Kd: ${world.arm.Kd}
  dt_d: 0.01
