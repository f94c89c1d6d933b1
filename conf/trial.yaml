# clutter-trial's primary config (python -m campaign.trial_app): one trial, pictured,
# animated, plotted or watched; or a stored trial replayed and checked bit for bit.
# The world, task and controller nodes are the campaign's (conf/config.yaml): the same
# overrides and presets picture any cell of any campaign, e.g.
#   clutter-trial +preset=paper world.n_objects=80 task.f_threshold=5 trial.index=17
#   clutter-trial store.path=results/paper trial.key=<trial_key> trial.out=trial.mp4
# Every key is typed by campaign/trial_app.py: a typo or a wrong type fails at start-up.
defaults:
  - trial_schema
  - arm: planar3
  - space: foliage
  - controller: dynamic_mpc
  - executor: local
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

campaign:
  seed: 0            # with trial.index: the campaign's trial of that index (layout, goal, key)

store:
  path: null         # a dataset: replay trial.key from it, or check trial.index against it

trial:
  index: 0           # the cell's trial (campaign.seed, world.n_objects -> layout and goal)
  key: null          # a stored trial's key (needs store.path); "all": replay every one
  picture: auto      # PNG of the trial (start, largest force, end); auto: trial-<key8>.png; null: none
  out: null          # animation, .gif or .mp4 (planar and 3-D arms, headless); null: none
  plots: null        # folder for q(t), q_eq(t), distance and per-taxel force plots
  rate: 1.0          # simulated seconds per second of the animation and of the live view;
                     # auto (planar): ×1 while the arm, an obstacle or a contact force moves,
                     # up to ×20 where nothing does (the label says each frame's speed-up)
  fps: 25            # frames per second of the animation
  gui: false         # watch it in PyBullet's viewer (needs a display)

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
  help:
    app_name: clutter-trial
    template: |-
      clutter-trial: run one trial and look at it closely, or replay a stored one.

      Takes the campaign's overrides (world.*, task.*, controller=, arm=, space=,
      +preset=) and trial.* options. trial.index=I is trial I of the cell they describe,
      as the campaign runs it; store.path=DIR trial.key=KEY rebuilds a stored trial from
      its row and checks the replay against it bit for bit (trial.key=all: every one).

      Examples:
        clutter-trial world.n_objects=80 task.f_threshold=5 trial.index=3 trial.out=t.mp4
        clutter-trial store.path=results/default trial.key=KEY trial.plots=plots/
        clutter-trial arm=darci +preset=foliage controller=dynamic_mpc_darci trial.index=2

      Exit status: 0 done, 1 a replay differs from its stored trial, 2 refused.

      == conf/trial.yaml, with its comments ==
      ${config_text:trial.yaml}

      == Config, composed (every default; overrides apply) ==
      $CONFIG
