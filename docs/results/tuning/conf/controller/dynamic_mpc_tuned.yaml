# Dynamic MPC tuned by simulated annealing (campaign/tune); written by clutter-tune, do not edit: rerun the tuner.
# command: python -m campaign.tune tune.name=dual150 anneal.maxfun=154 output.path=/work/main/results/tune/dual150
# budget: anneal.maxfun=154 (dual_annealing, no local search, seed 0, initial_temp 0.15); 151 evaluations logged in /work/main/results/tune/dual150; 2 workers
# training set: 5 × 20 objects + 10 × 80 objects (seed 0, 'tune/' seed namespace) at 5, 15 N = 30 trials per evaluation, task.timeout 40 s
# cost per trial: 10·duration + 0.1·#(f ≥ f_thr) + 100·max(0, f_max − f_thr) + 25000·(goal not reached)
# best: evaluation 83, cost 312769.4 = time 3978.2 + force samples 828.1 + max force 7963.1 + failures 300000; 18/30 reached the goal, mean time 8.16 s
# start (x0): evaluation 0, cost 338723.1 = time 4906.1 + force samples 1096.3 + max force 7720.7 + failures 325000; 17/30 reached the goal, mean time 10.90 s
# searched (value: start → tuned = evaluation 43, range, scale):
#   alpha: 239 → 293.497, [1, 350], linear
#   beta: 255 → 265.822, [1, 350], linear
#   zeta: 0.743 → 0.630438, [0.001, 1], log
#   mu: 15 → 4.481, [0.1, 100], log
#   waypoint: 0.015 → 0.0151046, [0.015, 1], log
#   dq_max: 0.1 → 0.173471, [0.01, 100], log
#   df_rate: 35 → 37.4563, [0.1, 100], log
#   impact_dt_a: 0.825 → 0.825001, [0.7, 2.5], linear
#   impact_dt_b: -0.025 → -0.0173518, [-0.027, 0.04], linear
# chosen: evaluation 43, the lowest validation cost of 16 candidates (557000.3; 24/45 reached the goal, largest force 50.0 N) on 5 × 20 objects + 10 × 80 objects (seed 1) at 5, 15, 25 N; the table is validation.md beside the evaluation log
name: dynamic_mpc_tuned
kind: dynamic_mpc
params:
  alpha: 293.497
  beta: 265.822
  zeta: 0.630438
  mu: 4.481
  waypoint: 0.0151046
  dq_max: 0.173471
  df_rate: 37.4563
  impact_dt_a: 0.825001
  impact_dt_b: -0.0173518
  d_impact: 0.02
  k_c: 48000.0
  H_u: 4
  H_y: 1
  Kp: ${world.arm.Kp}
  Kd: ${world.arm.Kd}
  dt_d: 0.01
