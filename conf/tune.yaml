# clutter-tune's primary config (python -m campaign.tune). Every key is typed by
# campaign/tune/config.py: a typo or a wrong type fails at start-up, naming the key.
# Simulated annealing of dynamic MPC's nine parameters (paper §6, docs/design.md §3).
defaults:
  - tune_schema
  - arm: planar3
  - controller: dynamic_mpc   # the base: parameters that are not searched, and x0
  - executor: local
  - _self_

tune:
  name: default
  progress: true

# The searched parameters: range [lo, hi], scale, start x0 (null: the base controller's
# value, controllers/dynamic_mpc.py's DynamicMPCParams = the original values with dq_max 0.1 rad).
# Ranges are the original ones (docs/design.md §3). The annealer works on [0, 1] per parameter;
# log: true searches log(value) uniformly. Log scale for the parameters spanning two to four
# decades whose effect is multiplicative: the weights ζ and μ (the QP's solution depends on
# ratios of weights), Δf_rate, the waypoint step, and Δq_max (above ~0.1 rad per tick it no
# longer binds: on a linear scale 99.9 % of its range would mean "no bound"). α and β stay
# linear: their ranges start at 1, the original values sit in the upper third, and a linear
# scale keeps the original "±20 % of the range" moves meaningful for them.
space:
  alpha:    {lo: 1.0,   hi: 350.0, log: false, x0: null}   # α [1/m²]            start 239
  beta:     {lo: 1.0,   hi: 350.0, log: false, x0: null}   # β [1/N]             start 255
  zeta:     {lo: 0.001, hi: 1.0,   log: true,  x0: null}   # ζ [1/N]             start 0.743
  mu:       {lo: 0.1,   hi: 100.0, log: true,  x0: null}   # μ [1/rad²]          start 15
  waypoint: {lo: 0.015, hi: 1.0,   log: true,  x0: null}   # waypoint [m]        start 0.015
  dq_max:   {lo: 0.01,  hi: 100.0, log: true,  x0: null}   # Δq_max [rad]        start 0.1
  df_rate:  {lo: 0.1,   hi: 100.0, log: true,  x0: null}   # Δf_rate [N]         start 35
  # Δt_impact = a + b·f_thr [s] (Eq. 35). The box keeps it positive at every threshold in
  # training.thresholds and training.also_used_at (checked at start-up): its minimum is
  # a_lo + b_lo·f_thr = 0.7 − 0.027·25 = 0.025 s at 25 N, 0.565 s at 5 N. Original line:
  # a = 0.825 s, b = −0.025 s/N (0.7 s at 5 N, 0.2 s at 25 N). Up to 3.5 s at 25 N.
  impact_dt_a: {lo: 0.7,    hi: 2.5,  log: false, x0: null}  # a [s]            start 0.825
  impact_dt_b: {lo: -0.027, hi: 0.04, log: false, x0: null}  # b [s/N]          start -0.025

# The training set (paper §6): 5 environments with 20 objects and 10 with 80, each at 5 N
# and 15 N: 30 trials per cost evaluation. Seeds are hashed in the "tune/" namespace,
# disjoint from every campaign's "layout/" seeds.
training:
  seed: 0
  groups:
    - {n_objects: 20, environments: 5}
    - {n_objects: 80, environments: 10}
  thresholds: [5.0, 15.0]
  also_used_at: [25.0]   # the evaluation's other threshold: Δt_impact checked there too

# The tuned point is chosen on held-out environments, not by training cost alone (the first
# real run's lowest training cost was faster but not better on unseen trials: peak forces to
# 132 N). After the annealing, the `candidates` evaluations of lowest training cost, the
# Pareto front and x0 run on these 15 other layouts ("tune/1/" seeds) at 5, 15 and 25 N
# (45 trials each); the lowest validation cost wins. candidates: 0 skips it.
validation:
  seed: 1
  groups:
    - {n_objects: 20, environments: 5}
    - {n_objects: 80, environments: 10}
  thresholds: [5.0, 15.0, 25.0]
  candidates: 5

# Per-trial cost (docs/design.md §3, the original): 10·duration [s] + 0.1·#(force samples ≥ f_thr)
# + 100·max(0, max force − f_thr) + 25000 if the goal was not reached.
cost:
  time: 10.0
  force_sample: 0.1
  max_force: 100.0
  failure: 25000.0

# scipy.optimize.dual_annealing on the unit cube, local search off, started at x0.
# It minimises cost / energy_scale (null: x0's cost), so initial_temp is relative: 0.15
# makes the median first move about 0.1 of a range (the original moved ±20 % of a range)
# with a heavy tail of long jumps, and accepts a point a few percent worse than the
# current one; scipy's default 5230 would make every move a uniform random draw.
anneal:
  method: dual_annealing  # or original: the lab's schedule (campaign/tune/schedule.py)
  seed: 0
  maxfun: 100          # dual_annealing's evaluation budget
  initial_temp: 0.15
  visit: 2.62
  accept: -5.0
  restart_temp_ratio: 2.0e-5
  energy_scale: null
  # The original schedule (anneal.method=original; docs/design.md §3, DYN:sandbox_marc_darpa_m3/src/
  # haptic_controllers/three_link_mpc_lin_dyn/anneal.py): 1 + cycles × moves = 226 evaluations.
  cycles: 15
  moves: 15
  p_start: 0.2         # acceptance of an average worse move at the first temperature
  p_end: 1.0e-5        # ... at the last
  step: 0.2            # moves of ±20 % of each range (of the log range on log-scaled ones)

output:
  path: results/tune/${tune.name}
  # null: <path>/conf/controller/<tuned_name>.yaml, selected with
  #   clutter-campaign --config-dir=<path>/conf controller=dynamic_mpc_tuned
  tuned_config: null
  tuned_name: dynamic_mpc_tuned
  success_tolerance: 2 # Pareto front over evaluations within 2 successes of the best

# The world and task of every training trial: the rules of the evaluation campaign
# (+preset=paper, conf/preset/paper.yaml), so that what is tuned is what is evaluated.
# Environment e of a group reaches grid goal e mod 8. f_threshold is set per trial from
# training.thresholds. The paper stopped trials at 100 s; here the stuck rule (10 s window,
# as in the paper's campaign code) ends hopeless trials early and 40 s caps the rest: an
# evaluation stays short (failures dominate its wall time) with room for slow successes
# (most take 10-25 s). A trial cut at 40 s counts as a failure lasting 40 s.
world:
  goal_mode: grid
  goal_clearance: false
  contact_damping: 1.0
task:
  success_radius: 0.015
  max_force: 50.0
  timeout: 40.0
  stuck_window: 10.0
  stuck_average: 0.5
  stuck_distance: 0.001

hydra:
  job:
    chdir: false
  run:
    dir: ${output.path}/hydra/${now:%Y-%m-%d_%H-%M-%S}
  help:
    app_name: clutter-tune
    template: |-
      clutter-tune: tune dynamic MPC's nine parameters by simulated annealing (paper §6).

      Each cost evaluation runs the training trials (training.*: 30 by default) with one
      candidate; the best candidates are then compared on validation layouts
      (validation.*), and the chosen one is written as a controller config,
      results/tune/<tune.name>/conf/controller/dynamic_mpc_tuned.yaml. A run resumes
      from its evaluation log. +preset=tune_smoke is a small run to check that it works.

      Examples:
        clutter-tune +preset=tune_smoke
        clutter-tune tune.name=mine anneal.maxfun=300
        clutter-tune anneal.method=original      # the lab's own annealing schedule

      Exit status: 0 tuned, 2 refused (a bad value or key, named), 4 another tuner runs
      under the same tune.name, 5 disk full.

      == conf/tune.yaml, with its comments ==
      ${config_text:tune.yaml}

      == Config, composed (every default; overrides apply) ==
      $CONFIG
