"""Campaign composition: configuration, seeds, execution, storage, tuning, and the apps
(``clutter-campaign``, ``clutter-tune``, ``clutter-trial``, ``clutter-feasibility``).

Every trial is a small single-threaded computation (3×3 to 40×40 linear algebra), and
trials run one per worker process. Multi-threaded BLAS only oversubscribes the cores there
(measured: scipy's dense kernels ran ~50× slower with two threads on two busy cores), so
unless the user chose otherwise, this process and every worker it starts use one thread.
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
