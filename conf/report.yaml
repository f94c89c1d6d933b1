# clutter-report / python -m analysis: the report of one results dataset.
#   python -m analysis store.path=results/default [report.out=paper/report] [report.figures=false]
store:
  path: ???            # the dataset directory (holds trials/ and forces/)
report:
  out: null            # report folder; null -> <store.path>/report
  figures: true        # write the PNG figures
  confidence: 0.95     # level of every interval (Wilson, bootstrap)
  alpha: 0.05          # significance level of the tests
  n_resamples: 1000    # bootstrap replicates; 0 disables the bootstrap intervals
  seed: 0              # base seed of the bootstrap
  percentiles: [99.0, 99.9]
  setting_columns: [campaign, world, n_objects, movable, f_threshold]
  # listed first, in this order; others follow. analysis/style.py's ORDER, which the
  # end-of-campaign report uses too (a test keeps the two equal)
  controllers: [dynamic_mpc, dynamic_mpc_lab, dynamic_mpc_darci, dynamic_mpc_tuned,
                dynamic_mpc_tuned_original, quasistatic_mpc_paper, quasistatic_mpc, naive]
  exceedance_points: 1000
  only: []             # report only these controllers (e.g. [dynamic_mpc, quasistatic_mpc_paper]); []: all
  testbed_revision: null   # report only this testbed revision; null: the store must hold one
  safety_threshold: 15.0   # [N] Table 2 counts forces above it (paper §7: 15 N)

# The report writes only to report.out: no Hydra output folder, no log file.
defaults:
  - report_schema    # typed schema (analysis/options.py): a wrong type fails at start-up
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
hydra:
  output_subdir: null
  run:
    dir: .
  help:
    app_name: clutter-report
    template: |-
      clutter-report: the report of a results dataset (store.path=DIR, required).

      Writes <store.path>/report/ (or report.out): Table 1 (Markdown, CSV, LaTeX), the
      two-proportion tests, speed-ups on matched trials, the figures, the paper's §7-§8
      sections where the store holds them, report.md and report.html (one
      self-contained page listing each cell's worst trials with their replay command).

      Examples:
        clutter-report store.path=results/default
        clutter-report store.path=results/paper report.only=[dynamic_mpc,quasistatic_mpc_paper]
        clutter-report store.path=results/paper report.figures=false report.n_resamples=0

      Exit status: 0 written, 2 refused (a bad value, a missing or damaged store), 5 disk
      full (the previous report is intact).

      == conf/report.yaml, with its comments ==
      ${config_text:report.yaml}

      == Config, composed (every default; overrides apply) ==
      $CONFIG
