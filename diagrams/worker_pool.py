"""The spawned worker pool the data generators (generate-demos, generate-segmentation) run
their jobs in: one torch and OpenMP thread a worker, each replaced after a number of jobs."""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

__all__ = ["SpawnedWorkerResults"]


def _OneThreadWorker() -> None:
    # One thread per worker: the workers are the parallelism.
    import torch

    torch.set_num_threads(1)


@contextmanager
def SpawnedWorkerResults(
    function: Callable[[Any], Any], jobs: Sequence, workers: int, tasks_per_worker: int
) -> Iterator[Iterator[Any]]:
    """Runs `function` on every job in min(workers, len(jobs)) spawned processes (at least
    one), each replaced after `tasks_per_worker` jobs; yields the results in finishing order
    and closes and joins the pool on leaving. Spawned children inherit OMP_NUM_THREADS=1
    unless it is set."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    pool = multiprocessing.get_context("spawn").Pool(
        max(1, min(workers, len(jobs))),
        initializer=_OneThreadWorker,
        maxtasksperchild=tasks_per_worker,
    )
    try:
        yield pool.imap_unordered(function, jobs)
    finally:
        pool.close()
        pool.join()
