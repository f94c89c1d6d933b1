# clutter-feasibility's primary config (python -m campaign.feasibility): the geometric
# feasibility reference of every trial of a store. Typed by campaign/feasibility.py.
defaults:
  - feasibility_schema
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

store:
  path: ???            # the campaign's store.path (its trials are answered)
feasibility:
  resolution_deg: 1.5  # grid step on every joint [deg] (docs/design.md, feasibility)
  n_jobs: 2            # worker processes; -1: all cores

hydra:
  output_subdir: null
  run:
    dir: .
  help:
    app_name: clutter-feasibility
    template: |-
      clutter-feasibility: is a collision-free path to each stored trial's goal there at all?

      For every distinct layout of the store's trials, one joint-grid search answers every
      goal its trials use; one row per trial goes into <store.path>/feasibility/, which
      clutter-report then shows beside every success rate. Trials already answered are
      skipped: rerun after the campaign grew.

      Example:
        clutter-feasibility store.path=results/paper feasibility.resolution_deg=1.5

      Exit status: 0 every trial answered, 2 refused (a bad value, no trials, a damaged
      store), 4 layouts left to another live run, 5 disk full.

      == conf/feasibility.yaml, with its comments ==
      ${config_text:feasibility.yaml}

      == Config, composed (every default; overrides apply) ==
      $CONFIG
