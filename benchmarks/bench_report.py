"""Report speed and memory on a campaign-sized synthetic dataset.

    python benchmarks/bench_report.py [--trials 10000] [--samples 50e6] [--files-per-cell 2]

Writes a dataset with the schema of docs/dataset.md (2 clutter densities × 2 thresholds × 2
controllers, ``--trials`` trials in all, about ``--samples`` force samples) to a temporary
directory, then runs ``python -m analysis`` on it in a subprocess and prints its wall time
and peak resident memory (``ru_maxrss`` of the child). The target is under 30 s and 2 GiB
for 10 000 trials and 50 million samples. Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.dataset as pads
from flags import add_resamples

from analysis.synthetic import synthetic_campaign

CELLS = 8  # 2 densities × 2 thresholds × 2 controllers


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=10_000, help="trials in all")
    ap.add_argument("--samples", type=float, default=50e6, help="force samples in all (about)")
    ap.add_argument("--files-per-cell", type=int, default=2, help="part files per cell")
    add_resamples(ap, 1000)
    ap.add_argument("--keep", type=Path, default=None, help="write the dataset here and keep it")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
        root = args.keep or Path(tmp) / "ds"
        per_cell = args.trials // CELLS
        # 10 % of trials have no contact, so the others carry the samples.
        mean = args.samples / (per_cell * CELLS * 0.9)
        t0 = time.perf_counter()
        synthetic_campaign(root, trials_per_cell=per_cell, mean_samples=mean,
                           files_per_cell=args.files_per_cell)
        t_gen = time.perf_counter() - t0
        n_samples = pads.dataset(str(root / "forces"), format="parquet").count_rows()
        n_files = len(list((root / "forces").glob("*.parquet")))
        print(f"dataset: {per_cell * CELLS:,} trials, {n_samples:,} force samples, "
              f"{n_files} force files, written in {t_gen:.1f} s")

        cmd = [sys.executable, "-m", "analysis", f"store.path={root}",
               f"report.out={Path(tmp) / 'report'}", f"report.n_resamples={args.resamples}"]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss  # Linux: KiB
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return proc.returncode
        print(proc.stdout.strip())
        print(f"report: {wall:.1f} s wall, peak RSS {peak_kib / 2**20:.2f} GiB "
              f"(targets: < 30 s, < 2 GiB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
