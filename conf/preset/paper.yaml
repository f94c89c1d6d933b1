# @package _global_
# The paper's simulation campaign (section 6, Table 1): {20, 80} objects x {5, 25} N,
# both controllers as the lab's code ran them, dynamic MPC with its force rows and Δq_max
# (dynamic_mpc_lab; docs/results.md, "The rare-force gap") and the quasistatic baseline in
# its loop (quasistatic_mpc_paper, docs/quasistatic_original.md), 1200 matched trials per
# cell, under the rules of the code that produced the paper's numbers
# (docs/campaign_rules.md gives each rule's source). The controllers of docs/design.md §2
# (Eq. 27 as printed, Δq_max 0.1 rad; the single-step quasistatic MPC) are one override away:
#   clutter-campaign +preset=paper [campaign.n_trials=400]
#   clutter-campaign +preset=paper controller=dynamic_mpc,quasistatic_mpc
campaign:
  name: paper
  n_trials: 1200       # = 150 layouts x 8 grid goals
world:
  goal_mode: grid      # 8 goals per layout, r = 0.5/0.6/0.7 m (code; paper: uniform)
  goal_clearance: false  # obstacles may cover a goal (code; ours keep 2.5 cm)
  contact_damping: 1.0   # [N s/m] ODE soft ERP 0.96 / CFM 0.04 at 0.5 ms (code)
task:
  success_radius: 0.015  # [m] (code; paper text: 2 cm)
  max_force: 50.0        # [N] (code; paper text: 100 N)
  timeout: 100.0         # [s] (code and paper)
  stuck_window: 10.0     # [s] 1000 samples at 100 Hz (code; not in the paper)
  stuck_average: 0.5     # [s] 50-sample mean of the end-effector position (code)
  stuck_distance: 0.001  # [m] (code)
hydra:
  sweeper:
    params:
      controller: dynamic_mpc_lab,quasistatic_mpc_paper
      world.n_objects: 20,80
      task.f_threshold: 5,25
