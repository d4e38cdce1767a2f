"""Task-independent closed-loop evaluation: a task interface, the process pool, the summary.

A task (`EpisodeTask`) knows its scenes, its policies and its success metric; this module runs
its episodes and gathers them, whatever the task:

    specs = task.specs(seeds, args)                 # one picklable spec per scene seed
    records, thumbnails = run_episodes(task, policy, specs, workers=2)
    summary = run_summary(records, settings, task.summary_extras(records))

Each worker process (spawned, or a Ray worker with ``ray_address``: `worker_pool.worker_results`)
loads the policy once (`EpisodeTask.load_policy`) and runs its share of the specs
(`EpisodeTask.run_episode`), one episode at a time; the records come back in the specs' order.
`rgb2dmp episodes` (`rgb2dmp.diagrams.commands.episodes`) picks the task by name from the task
registry (`rgb2dmp.diagrams.tasks`): a task's EpisodeTask is its `Task.episodes`.
"""

from __future__ import annotations

import abc
import argparse
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from rgb2dmp.diagrams.episodes.contact_sheet import thumbnail
from rgb2dmp.diagrams.episodes.worker_pool import worker_results
from rgb2dmp.diagrams.tasks import get_task, task_names
from rgb2dmp.learned.checkpoint import SEGMENTER_ARCHITECTURE, SIDE_ARCHITECTURE, read_config_json
from rgb2dmp.learned.dataset import checkpoint_kind
from rgb2dmp.learned.side_checkpoint import load_side_config
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import SampleKind

__all__ = [
    "EpisodeError",
    "EpisodeTask",
    "check_out_folder",
    "mean_timing",
    "run_episodes",
    "run_summary",
]

TIMING_KEYS = ("build", "capture", "perception", "simulation", "rendering", "total")
"""The parts of an episode's wall time averaged in the summary (`EpisodeTiming`)."""


class EpisodeTask(abc.ABC):
    """What `run_episodes` and `rgb2dmp episodes` need of a task.

    Attributes:
        name: the task's name (``--task NAME``).
        policies: the names of its built-in policies (a ``--policy`` that is not a folder).
        sample_kind: the samples its checkpoint policies' networks read
            (`rgb2dmp.learned.dataset.checkpoint_kind`); None for a task without checkpoints.
    """

    name: str
    policies: tuple[str, ...]
    sample_kind: SampleKind | None = None

    def check_checkpoint_kind(self, folder: str | Path) -> None:
        """Refuses checkpoint folder `folder` (a ``--policy``) unless its network reads this
        task's `sample_kind` (a side checkpoint: its path network's), naming what it is and the
        task that runs it; reads config.json files only.

        Raises:
            InputError: a checkpoint of another sample kind, a segmenter checkpoint (a part of
                a checkpoint folder), or no readable config.json.
        """
        config = read_config_json(folder)
        refused = f"not a policy of the {self.name} task"
        if config.get("architecture") == SEGMENTER_ARCHITECTURE:
            raise InputError(
                f"--policy {folder} is a segmenter checkpoint, {refused}; give the checkpoint "
                "folder that holds it"
            )
        side = config.get("architecture") == SIDE_ARCHITECTURE
        if side:
            relative = load_side_config(folder)["paths_checkpoint"]
            paths = Path(os.path.normpath(Path(folder) / relative))
            config = read_config_json(paths, "the side checkpoint's path checkpoint")
        kind = checkpoint_kind(config)
        if kind is not None and kind is self.sample_kind:
            return
        dofs, channels = config.get("n_dofs"), config.get("in_channels")
        serving = [n for n in task_names() if get_task(n).episodes.sample_kind is kind]
        if kind is None or not serving:
            raise InputError(
                f"--policy {folder}: a network of n_dofs {dofs} and in_channels {channels}, "
                f"which no task runs; {refused}"
            )
        article = "an" if serving[0][0] in "aeiou" else "a"
        what = f"{article} {serving[0]} path checkpoint (n_dofs {dofs}, in_channels {channels})"
        if side:
            what = f"a side checkpoint (the side network of {paths}, {what})"
        raise InputError(f"--policy {folder} is {what}, {refused}; run it with --task {serving[0]}")

    @abc.abstractmethod
    def add_arguments(self, group: argparse._ArgumentGroup) -> None:
        """Adds the task's own options of `rgb2dmp episodes` (read back by `specs`)."""

    @abc.abstractmethod
    def specs(self, seeds: range, args: argparse.Namespace) -> list:
        """One episode spec per scene seed, picklable, with a ``seed`` attribute.

        Raises:
            InputError: a bad task option.
        """

    @abc.abstractmethod
    def settings(self, args: argparse.Namespace) -> dict:
        """The task's options as JSON-ready settings of the run (e.g. {"viewpoint": ...})."""

    @abc.abstractmethod
    def check_policy(self, policy: str, seeds: range) -> list[str]:
        """Checks a ``--policy`` before any episode runs.

        Returns:
            Notes to print (e.g. what could not be checked).

        Raises:
            InputError: a policy the task cannot run on these seeds.
        """

    @abc.abstractmethod
    def load_policy(self, policy: str) -> Any:
        """The policy, loaded once per worker process and passed to every `run_episode`."""

    @abc.abstractmethod
    def run_episode(self, policy: Any, spec) -> tuple[dict, np.ndarray]:
        """Runs one episode.

        Returns:
            (record, frame): a JSON-ready record with at least "seed" and "success"; the
            final camera frame, RGB uint8, shape (H, W, 3).
        """

    @abc.abstractmethod
    def label(self, record: dict) -> str:
        """A short label of an episode for its contact-sheet cell (e.g. "seed 7001: 1.00")."""

    @abc.abstractmethod
    def describe(self, record: dict) -> str:
        """The episode's figures, printed after "seed S: success|failure, "."""

    @abc.abstractmethod
    def summary_extras(self, records: list[dict]) -> dict:
        """Task figures added to the run's `run_summary` (e.g. the mean of the metric)."""


_WORKER: tuple[EpisodeTask, Any] | None = None
"""The worker process's task and its loaded policy."""


def _init_worker(task: EpisodeTask, policy: str) -> None:
    # One thread per worker: the workers are the parallelism.
    os.environ["OMP_NUM_THREADS"] = "1"
    global _WORKER
    _WORKER = (task, task.load_policy(policy))


class EpisodeError(RuntimeError):
    """An episode that raised: the message names its seed and the error (a bug, not an
    outcome; the episodes finished before it are kept by ``on_record``)."""


def _run_job(job: tuple[int, Any]) -> tuple[int, dict, np.ndarray]:
    index, spec = job
    task, policy = _WORKER
    try:
        record, frame = task.run_episode(policy, spec)
    except Exception as error:
        raise EpisodeError(
            f"the episode of seed {spec.seed} raised {type(error).__name__}: {error}"
        ) from error
    return index, record, thumbnail(frame)


def run_episodes(
    task: EpisodeTask,
    policy: str,
    specs: Sequence,
    *,
    workers: int = 1,
    progress: bool = True,
    on_record: Callable[[dict], None] | None = None,
    ray_address: str | None = None,
) -> tuple[list[dict], list[np.ndarray]]:
    """Runs one episode per spec, in `workers` spawned processes (1: in this process), or as
    Ray tasks with `ray_address` (`ray_pool.ray_results`; "local": a new local cluster of
    `workers` CPUs).

    Args:
        task: the task.
        policy: its ``--policy`` (checked by `EpisodeTask.check_policy`).
        specs: the episodes (from `EpisodeTask.specs`).
        workers: processes.
        progress: show a tqdm bar with the running success count on stderr.
        on_record: called with each record as it finishes (in finishing order).
        ray_address: the Ray cluster's address (``--ray``); None: this machine's processes.

    Returns:
        (records, thumbnails) in the order of `specs`; thumbnails are the final frames resized
        to `contact_sheet.THUMBNAIL_WH`, RGB uint8.

    Raises:
        InputError: no specs, `workers` not an integer >= 1, or `ray_address` without Ray.
        EpisodeError: an episode raised (the run stops; `on_record` has seen those finished).
    """
    if not specs:
        raise InputError("no episodes to run (empty seeds)")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"--workers must be an integer >= 1; got {workers!r}")
    jobs = list(enumerate(specs))
    done: dict[int, tuple[dict, np.ndarray]] = {}
    global _WORKER
    if ray_address is None and (workers == 1 or len(jobs) == 1):
        _WORKER = (task, task.load_policy(policy))
        pool = nullcontext(map(_run_job, jobs))
    else:
        pool = worker_results(
            _run_job,
            jobs,
            workers,
            None,
            initializer=_init_worker,
            initargs=(task, str(policy)),
            ray_address=ray_address,
        )
    bar = tqdm(
        total=len(jobs), unit="episode", file=sys.stderr, disable=not progress, dynamic_ncols=True
    )
    try:
        with pool as results:
            for index, record, thumb in results:
                done[index] = (record, thumb)
                successes = sum(r["success"] for r, _ in done.values())
                bar.set_postfix(success=f"{successes}/{len(done)}")
                bar.update(1)
                if on_record is not None:
                    on_record(record)
    finally:
        bar.close()
        _WORKER = None
    return [done[i][0] for i in range(len(jobs))], [done[i][1] for i in range(len(jobs))]


def mean_timing(records: list[dict]) -> dict[str, float]:
    """The mean of each of TIMING_KEYS over the records' "timing" (s, rounded to 0.1 ms)."""
    return {k: round(float(np.mean([r["timing"][k] for r in records])), 4) for k in TIMING_KEYS}


def run_summary(records: list[dict], settings: dict, extras: dict | None = None) -> dict:
    """A run's JSON object: its settings, success rate and counts, the task's extras and the
    records (key "episodes")."""
    n = len(records)
    successes = sum(bool(r["success"]) for r in records)
    return {
        **settings,
        "n": n,
        "successes": successes,
        "success_rate": successes / n if n else None,
        **(extras or {}),
        "episodes": records,
    }


def check_out_folder(out: str | Path) -> Path:
    """Makes sure the run can write `out` before any episode runs, without overwriting.

    Creates the folder (and its parents) when it is not there, and writes and removes a probe
    file in it.

    Returns:
        The folder, as a Path.

    Raises:
        InputError: `out` is a file or a non-empty folder, or cannot be created or written.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} is a file; give a new or empty folder")
    if out.is_dir() and any(out.iterdir()):
        raise InputError(f"--out {out} is not empty; give a new or empty folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as error:
        raise InputError(f"--out {out} cannot be written: {error.strerror or error}") from None
    return out
