"""Running many trials on joblib workers, streaming results, surviving dead workers.

Trials go to joblib ``Parallel(return_as="generator_unordered")`` under the configured
backend (loky processes locally, or Dask), and each result is handed to the caller as soon
as it arrives. When a worker process dies, joblib aborts the whole call; the in-flight
markers (see :mod:`campaign.worker`) of dead processes name the trials that were running.
Those *suspects* are run again one at a time in a fresh single-process pool: an innocent
one completes (``attempts = 2``), the culprit kills that pool too and is recorded as an
error row. The rest are resubmitted as before.

Every trial runs in a worker process, never in the caller's: with one worker (``n_jobs=1``,
or a Dask cluster of one thread) joblib would run them in the calling process, where a
trial that kills its process kills the campaign, and a cluster would be bypassed; then the
trials go to that one worker directly (:func:`_one_worker`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import multiprocessing
import os
from collections.abc import Callable, Iterator
from concurrent import futures
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from joblib import Parallel, delayed, parallel_config
from joblib.parallel import get_active_backend

from campaign.config import ExecutorConf
from campaign.markers import dead_inflight
from campaign.worker import TrialResult, TrialSpec, error_result, run_spec
from clutterbench.errors import ConfigError

__all__ = ["CONNECT_TIMEOUT", "backend", "check_backend", "connect", "execute", "stop_workers"]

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
        client = connect(conf.address)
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


#: How long an existing cluster's scheduler, and its first worker, may take to answer [s].
CONNECT_TIMEOUT = 10.0


def connect(address: str, timeout: float = CONNECT_TIMEOUT) -> Any:
    """A client of the existing Dask cluster at ``address``, checked before any trial: it
    answers within ``timeout``, has a worker within ``timeout``, and every worker runs one
    thread (each process holds one PyBullet client, which two threads would share: trials
    corrupt each other). Workers that join later are not checked.

    Raises:
        ConfigError: ``executor.address``, saying what is wrong and the fix, in one line.
    """
    from distributed import Client

    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as err:
        raise ConfigError("executor.address", address,
                          f"no Dask scheduler answered within {timeout:g} s "
                          f"({type(err).__name__}); start one with `dask scheduler`, or "
                          "leave executor.address empty for a local cluster") from None
    try:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except (OSError, TimeoutError) as err:
            raise ConfigError("executor.address", address,
                              f"the cluster has no worker after {timeout:g} s; start one "
                              f"with `dask worker {address} --nthreads 1`") from err
        threads = {w: n for w, n in client.nthreads().items() if n != 1}
        if threads:
            w, n = sorted(threads.items())[0]
            raise ConfigError("executor.address", address,
                              f"worker {w} runs {n} threads ({len(threads)} such workers); "
                              "a trial needs its process's one PyBullet client to itself: "
                              f"start the workers with `dask worker {address} --nthreads 1`")
    except BaseException:
        client.close()
        raise
    return client


def check_backend(conf: ExecutorConf) -> None:
    """Refuse an existing cluster that cannot run trials (:func:`connect`) before any work
    and any progress bar; a local backend needs no check."""
    if conf.kind == "dask" and conf.address:
        connect(conf.address).close()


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


def _stream(specs: list[TrialSpec]) -> Iterator[TrialResult]:
    """The results of ``specs`` as they arrive, under the active joblib backend; each trial
    in a worker process."""
    backend, n_jobs = get_active_backend()
    if backend.effective_n_jobs(n_jobs) > 1:
        results: Iterator[TrialResult] = Parallel(
            return_as="generator_unordered", batch_size=1, pre_dispatch="2*n_jobs")(
            delayed(run_spec)(s) for s in specs)
        return results
    return _one_worker(backend, specs)


def _one_worker(backend: object, specs: list[TrialSpec]) -> Iterator[TrialResult]:
    """``specs`` on the backend's one worker: the Dask client's (a cluster of one thread), or
    loky's reusable executor of one process (the pool :func:`stop_workers` stops). Two in
    flight at a time, as joblib's ``pre_dispatch``."""
    client = getattr(backend, "client", None)
    if client is not None:
        from distributed import as_completed as dask_completed

        def submit(spec: TrialSpec) -> Any:
            return client.submit(run_spec, spec, pure=False)
    else:
        from joblib.externals.loky import get_reusable_executor

        pool = get_reusable_executor(max_workers=1)

        def submit(spec: TrialSpec) -> Any:
            return pool.submit(run_spec, spec)
    queue = iter(specs)
    pending = {submit(s) for s in itertools.islice(queue, 2)}
    while pending:
        if client is not None:
            done = next(iter(dask_completed(list(pending))))
        else:
            done = next(iter(futures.as_completed(pending)))
        pending.discard(done)
        for s in itertools.islice(queue, 1):
            pending.add(submit(s))
        yield done.result()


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
        results = _stream(list(remaining.values()))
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
