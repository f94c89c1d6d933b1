# @package _global_
# The paper's §8.1 in simulation: the 7-DoF arm reaching past one foam-covered post, left
# to right and right to left (conf/space/post_*.yaml), f_thr ∈ {5, 10, 15} N, Δt_impulse =
# 4 s; the ground truth is the total force on the post (a force-torque sensor's reading).
# The report's Fig. 18: maximum, 99th and 50th percentile of the ground-truth force
# against f_thr, per direction and pooled.
#   clutter-campaign +preset=post [campaign.n_trials=30]
defaults:
  - override /arm: darci
  - override /space: post_left_to_right
campaign:
  name: post
  n_trials: 30             # per direction and threshold: 60 per threshold
world:
  control_dt: 0.04
  noise_threshold: 0.2
  arm:
    gravity_model_scale: 0.9
task:
  success_radius: 0.04
  timeout: 15.0            # [s] (§8.2's limit; §8.1 gives none)
  max_force: 100.0
hydra:
  sweeper:
    params:
      controller: dynamic_mpc_darci
      world.n_objects: 20   # unused in 3-D: one value, so that the default sweep's two are one
      space: post_left_to_right,post_right_to_left
      task.f_threshold: 5,10,15
