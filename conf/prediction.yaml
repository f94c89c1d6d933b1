# clutter-prediction's primary config (python -m campaign.prediction): the paper's §5
# experiment, written into a store's prediction table. Typed by campaign/prediction.py.
defaults:
  - prediction_schema
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

store:
  path: ???         # the store to write the prediction table into
prediction:
  n_starts: 10      # random start configurations (paper: 10)
  n_goals: 5        # goals per start (paper: 5)
  n_objects: 20     # fixed objects of the contact setting (paper: 20)
  seed: 0
  every: 5          # check the prediction every n-th control tick
  max_ticks: 800    # a reach's length at most [control ticks]
  f_threshold: 5.0  # dynamic MPC's force threshold [N]
replace: false      # replace the store's prediction table if it has one

hydra:
  output_subdir: null
  run:
    dir: .
  help:
    app_name: clutter-prediction
    template: |-
      clutter-prediction: the paper's §5 experiment, how well dynamic MPC's linear model
      predicts the arm's motion in free space and in contact (Figs. 8 and 10).

      Writes <store.path>/prediction/, which clutter-report then reports.

      Example:
        clutter-prediction store.path=results/paper prediction.every=10

      Exit status: 0 written, 2 refused (a bad value, a store that already holds a
      prediction table without replace=true), 5 disk full.

      == conf/prediction.yaml, with its comments ==
      ${config_text:prediction.yaml}

      == Config, composed (every default; overrides apply) ==
      $CONFIG
