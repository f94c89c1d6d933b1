# Local worker processes (joblib's loky backend); one PyBullet client per worker.
kind: local
n_jobs: 2          # worker processes; -1 = all cores
address: null
