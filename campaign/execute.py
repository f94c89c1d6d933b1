"""Running many trials on joblib workers, streaming results, surviving dead workers.

Trials go to joblib ``Parallel(return_as="generator_unordered")`` under the configured
backend (loky processes locally, or Dask), and each result is handed to the caller as soon
as it arrives. When a worker process dies, joblib aborts the whole call; the in-flight
markers (see :mod:`campaign.worker`) of dead processes name the trials that were running.
Those *suspects* are run again one at a time in a fresh single-process pool: an innocent
one completes (``attempts = 2``), the culprit kills that pool too and is recorded as an
error row. The rest are resubmitted as before.
"""

from __future__ import annotations

import contextlib
import dataclasses
import multiprocessing
import os
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from joblib import Parallel, delayed, parallel_config

from campaign.config import ExecutorConf
from campaign.markers import dead_inflight
from campaign.worker import TrialResult, TrialSpec, error_result, run_spec

__all__ = ["backend", "execute", "stop_workers"]

_MAX_ROUNDS = 5  # resubmissions after worker deaths before every remaining trial is isolated


@contextlib.contextmanager
def backend(conf: ExecutorConf) -> Iterator[int]:
    """Enter the configured joblib backend; yields the number of parallel workers."""
    n_jobs = (os.cpu_count() or 1) if conf.n_jobs == -1 else conf.n_jobs
    if conf.kind == "local":
        with parallel_config(backend="loky", n_jobs=n_jobs):
            yield n_jobs
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError as err:  # pragma: no cover - depends on the installation
        raise ImportError(
            "executor=dask needs dask.distributed: pip install 'clutterbench[dask]'"
        ) from err
    if conf.address:
        client = Client(conf.address)
        cluster = None
    else:
        cluster = LocalCluster(n_workers=n_jobs, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        workers = len(client.scheduler_info().get("workers", {})) or n_jobs
        with parallel_config(backend="dask", n_jobs=-1):
            yield workers
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def stop_workers() -> None:
    """Kill joblib's local worker processes now (on SIGTERM or Ctrl-C), rather than letting
    them finish trials whose results nobody will store."""
    from joblib.externals.loky import reusable_executor

    executor = reusable_executor._executor
    if executor is not None:
        with contextlib.suppress(Exception):
            executor.shutdown(wait=False, kill_workers=True)


def _isolated(spec: TrialSpec) -> TrialResult:
    """Run one trial alone in a fresh process; an error row if that process dies too."""
    spec = dataclasses.replace(spec, attempt=spec.attempt + 1, inflight_dir="")
    ctx = multiprocessing.get_context("spawn")  # never fork a process that holds threads
    pool = ProcessPoolExecutor(max_workers=1, mp_context=ctx)
    try:
        return pool.submit(run_spec, spec).result()
    except BrokenProcessPool:
        return error_result(spec, "worker process died while running this trial "
                            f"({spec.attempt} attempts)")
    except BaseException:  # interrupted: do not wait for the trial to finish
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.kill()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


class _WorkerDiedError(Exception):
    """The parallel call broke: a worker process died."""


def _until_broken(results: Iterator[TrialResult]) -> Iterator[TrialResult]:
    """Results as they come; a failure of the machinery itself becomes _WorkerDiedError.

    ``run_spec`` turns every trial's own exception into an error row, so whatever the
    iteration raises comes from the pool (TerminatedWorkerError, BrokenProcessPool, Dask's
    KilledWorker, ...).
    """
    try:
        yield from results
    except Exception as err:
        raise _WorkerDiedError(str(err)) from err


def execute(
    specs: list[TrialSpec],
    on_result: Callable[[TrialResult], None],
    inflight: Path,
) -> int:
    """Run ``specs`` under the current joblib backend, calling ``on_result`` for each
    result as it arrives. Returns the number of worker deaths survived."""
    remaining = {s.key: s for s in specs}
    deaths = 0
    rounds = 0
    while remaining:
        results = Parallel(return_as="generator_unordered", batch_size=1,
                           pre_dispatch="2*n_jobs")(
            delayed(run_spec)(s) for s in list(remaining.values())
        )
        try:
            for res in _until_broken(results):
                remaining.pop(res.row["trial_key"], None)
                on_result(res)
        except _WorkerDiedError:
            deaths += 1
            rounds += 1
            dead = dead_inflight(inflight)
            for f in dead.values():
                f.unlink(missing_ok=True)
            if rounds >= _MAX_ROUNDS:  # cannot tell who: isolate everything left
                suspects = list(remaining.values())
            else:
                suspects = [remaining[k] for k in dead if k in remaining]
            for s in suspects:
                res = _isolated(s)
                remaining.pop(s.key, None)
                on_result(res)
    return deaths
