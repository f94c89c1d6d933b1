# @package _global_
# A one-minute check that everything runs: one trial per cell of the default sweep.
campaign:
  name: smoke
  n_trials: 1
