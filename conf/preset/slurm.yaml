# @package _global_
# Example: every cell of the sweep becomes one Slurm job (Hydra's submitit launcher), and
# each job runs its trials on the cores Slurm gives it. All jobs write into one dataset,
# so store.path must be on a filesystem every node sees.
#   pip install 'clutterbench[slurm]'
#   clutter-campaign +preset=paper +preset=slurm store.path=/shared/results/paper \
#       hydra.launcher.partition=cpu
# Replace submitit_slurm by submitit_local to try the same thing on one machine.
defaults:
  - override /hydra/launcher: submitit_slurm

executor:
  kind: local
  n_jobs: ${hydra:launcher.cpus_per_task}

hydra:
  launcher:
    cpus_per_task: 16
    tasks_per_node: 1
    mem_gb: 16
    timeout_min: 1440
    nodes: 1
    submitit_folder: ${store.path}/hydra/submitit/%j
