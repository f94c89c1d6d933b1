# @package _global_
# Tune dynamic MPC for a 3-D arm in the foliage of +preset=foliage (paper §7.3), as §6 tuned
# it on the planar arm: clutter-tune arm=iiwa +preset=tune_foliage [tune.name=iiwa].
# The world and task are +preset=foliage's (tests/test_tune_spatial.py checks that a trial
# of the tuned config in a foliage campaign is the world tuned in); the base is its
# dynamic_mpc_darci (§7.2: τ_max of the arm, the impulse in the cost, the gravity integral).
# Training: 12 foliage layouts at 5 N ("tune/0/" seeds), validation on 20 others ("tune/1/").
# Writes <output.path>/conf/controller/dynamic_mpc_tuned.yaml, whose τ_max stays
# ${world.arm.tau_max}: selected with
#   clutter-campaign --config-dir=results/tune/<name>/conf +preset=foliage arm=iiwa \
#       controller=dynamic_mpc_tuned
defaults:
  - /space: foliage   # world.space (conf/tune.yaml has no space group: its space: is the search's)
  - override /arm: darci
  - override /controller: dynamic_mpc_darci
tune:
  name: foliage
training:
  groups:
    - {environments: 12}   # a 3-D world's obstacles are world.space's: no n_objects
  thresholds: [5.0]
  also_used_at: []
validation:
  groups:
    - {environments: 20}
  thresholds: [5.0]
  candidates: 4
anneal:
  maxfun: 80
# Nine parameters again, the §7.2 controller's: Δq_max does nothing under Eq. 36's torque
# limit and b of Δt_impact = a + b·f_thr nothing at one threshold, so both leave the search;
# the impulse weight and the gravity integral's gain k_i (Algorithm 1) enter it.
space:
  dq_max: null
  impact_dt_b: null
  waypoint:       {lo: 0.01, hi: 0.2,  log: true,  x0: null}   # waypoint [m]      start 0.03
  impact_dt_a:    {lo: 0.5,  hi: 10.0, log: true,  x0: null}   # Δt_impulse [s]    start 4
  impulse_weight: {lo: 1.0,  hi: 1000, log: true,  x0: null}   # [1/(N·m·s)]       start 100
  grav_k_i:       {lo: 0.005, hi: 0.5, log: true,  x0: null}   # k_i, Algorithm 1  start 0.05
# +preset=foliage's world and task (conf/preset/foliage.yaml); the keys conf/tune.yaml sets
# for the planar paper world are put back to the defaults a foliage campaign runs with.
world:
  goal_mode: uniform
  contact_damping: 20.0
  control_dt: 0.04
  noise_threshold: 0.2
  arm:
    gravity_model_scale: 0.9
  space:
    n_trunks: 8
    n_leaves: 70
    leaf_size: [0.12, 0.07, 0.004]
    spacing: 0.05
    max_placement_draws: 50000
task:
  success_radius: 0.04
  timeout: 20.0
  max_force: 100.0
  stuck_window: 0.0
