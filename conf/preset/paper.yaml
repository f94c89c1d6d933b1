# @package _global_
# The paper's simulation campaign (section 6, Table 1): {20, 80} objects x {5, 25} N,
# dynamic and quasistatic MPC, 1200 matched trials per cell.  clutter-campaign +preset=paper
campaign:
  name: paper
  n_trials: 1200
hydra:
  sweeper:
    params:
      controller: dynamic_mpc,quasistatic_mpc
      world.n_objects: 20,80
      task.f_threshold: 5,25
