# @package _global_
# A check of under a minute that the tuner runs end to end (clutter-tune +preset=tune_smoke):
# 4 training trials per evaluation (1 layout at 20 and 1 at 80 objects, at 5 and 15 N),
# 3 evaluations, 2 candidates validated on 2 other layouts at 5 N, 12 s trials. Its tuned
# point means nothing; the full run is the plain command.
tune:
  name: smoke
training:
  groups:
    - {n_objects: 20, environments: 1}
    - {n_objects: 80, environments: 1}
validation:
  groups:
    - {n_objects: 20, environments: 1}
    - {n_objects: 80, environments: 1}
  thresholds: [5.0]
  candidates: 2
anneal:
  maxfun: 3
  cycles: 2
  moves: 2
task:
  timeout: 12.0
