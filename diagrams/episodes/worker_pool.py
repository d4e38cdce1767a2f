"""The worker pools long runs (episodes, generate-demos, generate-segmentation,
vary-grasp-demos) run their jobs in: spawned processes on this machine, or Ray tasks on a
cluster (`rgb2dmp.diagrams.episodes.ray_pool`); either yields the results in finishing order."""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import torch

from rgb2dmp.diagrams.episodes.ray_pool import ray_results

__all__ = ["worker_results"]


def _one_thread_worker() -> None:
    """A worker's initializer: one torch thread (the workers are the parallelism)."""
    torch.set_num_threads(1)


@contextmanager
def worker_results(
    function: Callable[[Any], Any],
    jobs: Sequence,
    workers: int,
    tasks_per_worker: int | None,
    *,
    initializer: Callable[..., None] = _one_thread_worker,
    initargs: tuple = (),
    ray_address: str | None = None,
) -> Iterator[Iterator[Any]]:
    """Runs `function` on every job and yields the results in finishing order.

    Without `ray_address`: in min(workers, len(jobs)) spawned processes (at least one), each
    started with ``initializer(*initargs)`` and replaced after `tasks_per_worker` jobs (None:
    never), closed and joined on leaving; spawned children inherit OMP_NUM_THREADS=1 unless it
    is set. With `ray_address` (``--ray``): `ray_pool.ray_results`, one Ray task a job, the same
    function and initializer."""
    if ray_address is not None:
        with ray_results(
            function,
            jobs,
            ray_address,
            workers=workers,
            tasks_per_worker=tasks_per_worker,
            initializer=initializer,
            initargs=initargs,
        ) as results:
            yield results
        return
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    pool = multiprocessing.get_context("spawn").Pool(
        max(1, min(workers, len(jobs))),
        initializer=initializer,
        initargs=initargs,
        maxtasksperchild=tasks_per_worker,
    )
    try:
        yield pool.imap_unordered(function, jobs)
    finally:
        pool.close()
        pool.join()
