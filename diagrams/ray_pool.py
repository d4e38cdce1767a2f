"""Jobs as Ray tasks (``--ray ADDRESS`` of ``rgb2dmp episodes`` and ``generate-demos``).

One task a job, results in finishing order, like the spawned pool of `worker_pool.WorkerResults`:
the same job function runs on the same job, so a seeded job gives the same result on either
backend.
Each worker process runs the initializer once (the pool's per-worker setup: one torch thread,
a loaded policy) before its first job of the run. A task whose worker process dies (killed,
out of memory) is rerun, up to RAY_RETRIES times; its job's one result comes back once.

Ray is an optional extra (``pip install -e ".[ray]"``); docs/scaling.md says how to start a
cluster and point a run at it.
"""

from __future__ import annotations

import argparse
import itertools
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from rgb2dmp.system.errors import InputError

__all__ = ["RAY_RETRIES", "AddRayArgument", "ImportRay", "RayResults", "RaySetting"]

RAY_RETRIES = 3
"""Reruns of a task whose worker process died (Ray's ``max_retries``)."""

_RUNS = itertools.count()
"""Numbers the runs of this driver process: a worker initialises once per run."""

_WORKER_RUN: tuple[int, int] | None = None
"""The run whose initializer this worker process ran last."""


def AddRayArgument(parser: argparse.ArgumentParser) -> None:
    """Adds ``--ray ADDRESS`` (default: the local spawned pool)."""
    parser.add_argument(
        "--ray",
        default=None,
        metavar="ADDRESS",
        help="run each job as a Ray task on the cluster at ADDRESS (host:port, ray://host:port, "
        "auto), or 'local': a new local cluster of --workers CPUs; needs the ray extra",
    )


def ImportRay():
    """The ray module.

    Raises:
        InputError: Ray is not installed.
    """
    try:
        import ray
    except ImportError:
        raise InputError('--ray needs Ray, an optional extra: pip install -e ".[ray]"') from None
    return ray


def RaySetting(address: str | None) -> dict:
    """A run's settings entry for ``--ray``: {} without it, else {"ray": address}, once Ray is
    found (so that a run without it stops before any work).

    Raises:
        InputError: an address given and Ray not installed.
    """
    if address is None:
        return {}
    ImportRay()
    return {"ray": address}


def _RunInWorker(
    run: tuple[int, int],
    initializer: Callable[..., None],
    initargs: tuple,
    function: Callable[[Any], Any],
    job: Any,
) -> Any:
    global _WORKER_RUN
    if _WORKER_RUN != run:
        initializer(*initargs)
        _WORKER_RUN = run
    return function(job)


@contextmanager
def RayResults(
    function: Callable[[Any], Any],
    jobs: Sequence,
    address: str,
    *,
    workers: int,
    tasks_per_worker: int | None,
    initializer: Callable[..., None],
    initargs: tuple = (),
) -> Iterator[Iterator[Any]]:
    """Runs `function` on every job as one Ray task (one CPU each) and yields the results in
    finishing order.

    Connects to the cluster at `address` ("local": starts one of `workers` CPUs; any other
    address leaves the number of parallel tasks to the cluster), unless this process is
    connected already; on leaving, cancels what is still pending and disconnects (stopping a
    cluster it started). A worker process is replaced after `tasks_per_worker` jobs (None:
    never). Worker output goes to Ray's log files, not to this process's stdout.

    Raises:
        InputError: Ray is not installed, or no cluster answers at `address`.
    """
    ray = ImportRay()
    connected = not ray.is_initialized()
    if connected:
        try:
            ray.init(
                address=address,
                num_cpus=workers if address == "local" else None,
                include_dashboard=False,
                log_to_driver=False,
            )
        except ConnectionError:
            raise InputError(
                f"--ray {address}: no Ray cluster answers there (start one with `ray start "
                "--head`, or give --ray local)"
            ) from None
    task = ray.remote(num_cpus=1, max_retries=RAY_RETRIES, max_calls=tasks_per_worker or 0)(
        _RunInWorker
    )
    run = (os.getpid(), next(_RUNS))
    pending = [task.remote(run, initializer, initargs, function, job) for job in jobs]

    def results() -> Iterator[Any]:
        nonlocal pending
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])

    try:
        yield results()
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if connected:
            ray.shutdown()
