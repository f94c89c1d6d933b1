# clutter-campaign's primary config. Every key is typed by campaign/config.py (structured
# configs): a typo or a wrong type fails at start-up, naming the key.
defaults:
  - clutterbench_schema
  - arm: planar3
  - space: foliage    # the 3-D world of a spatial arm (conf/space/); unused by planar arms
  - controller: dynamic_mpc
  - executor: local
  - _self_

campaign:
  name: default
  seed: 0
  n_trials: 3        # per cell; the paper ran 1200

store:
  path: results/${campaign.name}

hydra:
  # The bare command is a small complete campaign: 3 controllers x 2 densities x 2 thresholds.
  # Command-line overrides replace these sweeps (e.g. controller=naive runs 4 cells).
  mode: MULTIRUN
  sweeper:
    params:
      controller: dynamic_mpc,quasistatic_mpc,naive
      world.n_objects: 20,80
      task.f_threshold: 5,25
  job:
    chdir: false
  run:
    dir: ${store.path}/hydra/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: ${store.path}/hydra/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  callbacks:
    summary:
      _target_: campaign.callbacks.SummaryCallback
  help:
    app_name: clutter-campaign
    template: |-
      clutter-campaign: run a campaign of reaching trials, resumable, into one dataset.

      The bare command runs the default sweep (3 controllers x 20/80 objects x 5/25 N, 3
      trials per cell) into results/default and prints its Table 1. Overrides replace
      the sweep's values; every cell's trials are matched (same layouts and goals).

      Examples:
        clutter-campaign +preset=smoke                 # one trial per cell
        clutter-campaign +preset=paper                 # the paper's Table 1 campaign
        clutter-campaign -m world.n_objects=20,80 controller=dynamic_mpc,naive \
            campaign.n_trials=100
        clutter-campaign store.trajectories=true       # also keep every tick's state

      Rerunning the same command resumes it. Exit status: 0 done, 1 some trials are error
      rows, 2 refused (nothing written), 3 internal failure, 4 trials left to another
      live process, 5 disk full, 128+signal stopped (README, Faults).

      Config groups: $APP_CONFIG_GROUPS

      == conf/config.yaml, with its comments ==
      ${config_text:config.yaml}

      == Config, composed (every default; overrides apply) ==
      $CONFIG
