# @package _global_
# The paper's §8.2 in simulation: three multi-contact tests, each a fixed arrangement of
# foam-covered posts against the arm's start pose with seeded perturbations
# (conf/space/multicontact_*.yaml); f_thr = 5 N, Δt_impulse = 4 s, 15 s per trial. The
# report's Table 3 beside the paper's, from the ground truth (the force on each post).
#   clutter-campaign +preset=multicontact [campaign.n_trials=60]
defaults:
  - override /arm: darci
  - override /space: multicontact_1
campaign:
  name: multicontact
  n_trials: 60
world:
  control_dt: 0.04
  noise_threshold: 0.2
  arm:
    gravity_model_scale: 0.9
task:
  f_threshold: 5.0
  success_radius: 0.04
  timeout: 15.0
  max_force: 100.0
hydra:
  sweeper:
    params:
      controller: dynamic_mpc_darci
      world.n_objects: 20   # unused in 3-D: one value, so that the default sweep's two are one
      task.f_threshold: 5
      space: multicontact_1,multicontact_2,multicontact_3
