# Dynamic MPC tuned by simulated annealing (campaign/tune); written by clutter-tune, do not edit: rerun the tuner.
# command: python -m campaign.tune tune.name=orig150 anneal.method=original anneal.cycles=15 anneal.moves=10 executor.n_jobs=1 output.path=/work/main/results/tune/orig150 output.tuned_name=dynamic_mpc_tuned_original output.tuned_config=/work/main/results/tune/orig150/conf/controller/dynamic_mpc_tuned_original.yaml
# budget: 151 (anneal.method=original: the lab's schedule, 15 cycles × 10 moves, acceptance 0.2 → 1e-05, moves ±20 % of each range, seed 0); 151 evaluations logged in /work/main/results/tune/orig150; 1 workers
# training set: 5 × 20 objects + 10 × 80 objects (seed 0, 'tune/' seed namespace) at 5, 15 N = 30 trials per evaluation, task.timeout 40 s
# cost per trial: 10·duration + 0.1·#(f ≥ f_thr) + 100·max(0, f_max − f_thr) + 25000·(goal not reached)
# best: evaluation 34, cost 311052.3 = time 4165.7 + force samples 1019.9 + max force 5866.7 + failures 300000; 18/30 reached the goal, mean time 8.47 s
# start (x0): evaluation 0, cost 338723.1 = time 4906.1 + force samples 1096.3 + max force 7720.7 + failures 325000; 17/30 reached the goal, mean time 10.90 s
# searched (value: start → tuned = evaluation 69, range, scale):
#   alpha: 239 → 284.462, [1, 350], linear
#   beta: 255 → 1, [1, 350], linear
#   zeta: 0.743 → 0.0936944, [0.001, 1], log
#   mu: 15 → 6.19215, [0.1, 100], log
#   waypoint: 0.015 → 0.015, [0.015, 1], log
#   dq_max: 0.1 → 0.830133, [0.01, 100], log
#   df_rate: 35 → 27.4158, [0.1, 100], log
#   impact_dt_a: 0.825 → 0.897614, [0.7, 2.5], linear
#   impact_dt_b: -0.025 → -0.027, [-0.027, 0.04], linear
# chosen: evaluation 69, the lowest validation cost of 22 candidates (477615.5; 27/45 reached the goal, largest force 45.6 N) on 5 × 20 objects + 10 × 80 objects (seed 1) at 5, 15, 25 N; the table is validation.md beside the evaluation log
name: dynamic_mpc_tuned_original
kind: dynamic_mpc
params:
  alpha: 284.462
  beta: 1.0
  zeta: 0.0936944
  mu: 6.19215
  waypoint: 0.015
  dq_max: 0.830133
  df_rate: 27.4158
  impact_dt_a: 0.897614
  impact_dt_b: -0.027
  d_impact: 0.02
  k_c: 48000.0
  H_u: 4
  H_y: 1
  Kp: ${world.arm.Kp}
  Kd: ${world.arm.Kd}
  dt_d: 0.01
