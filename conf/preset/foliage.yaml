# @package _global_
# The paper's §7.3 in simulation: the 7-DoF arm (arm=darci) reaching into foliage (§7.1:
# trunks and spring-held leaves, conf/space/foliage.yaml), goals uniform over a forward
# sector, 5-30 cm above the ground; 20 s per reach, success within 4 cm, f_thr = 5 N, the
# 0.2 N noise threshold of DARCI's skin, control at 25 Hz. Dynamic MPC with the §7.2
# settings (conf/controller/dynamic_mpc_darci.yaml) and the quasistatic MPC on the same
# trials. The report counts forces above the 15 N safety threshold (report.safety_threshold)
# and writes Table 2 and Fig. 15 beside the paper's.
#   clutter-campaign +preset=foliage [campaign.n_trials=1000]
defaults:
  - override /arm: darci
  - override /space: foliage
campaign:
  name: foliage
  n_trials: 1000
world:
  control_dt: 0.04       # 25 Hz (§7.2)
  noise_threshold: 0.2   # [N] DARCI's skin (§7.4)
  arm:
    # DARCI's gravity compensation "had significant errors" (§7.2): ours models every
    # link 10 % light, so that d_grav has something to correct (our choice of size).
    gravity_model_scale: 0.9
  space:
    # Denser than the default 3-D world (6 trunks, 50 leaves of 10 x 5 cm): the paper's
    # foliage is "difficult to push through" in places (§7.1). Our choice: 8 trunks and 70
    # leaves of 12 x 7 cm over the 0.6 x 1.05 m region in front of the arm.
    n_trunks: 8
    n_leaves: 70
    leaf_size: [0.12, 0.07, 0.004]
    spacing: 0.05
    max_placement_draws: 50000
task:
  f_threshold: 5.0
  success_radius: 0.04   # [m] §7.3
  timeout: 20.0          # [s] §7.3
  max_force: 100.0       # [N] no force ended a reach on the robot; the simulation's rule
hydra:
  sweeper:
    params:
      controller: dynamic_mpc_darci,quasistatic_mpc
      world.n_objects: 20   # unused in 3-D: one value, so that the default sweep's two are one
      task.f_threshold: 5
