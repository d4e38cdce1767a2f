"""The task registry: every task's parts, by name, for the commands, the benchmarks and the
station.

A task is one lane module that defines ``TASK = Task(...)`` from the lane's own modules
(``rgb2dmp.diagrams.unveil.lane``, ``rgb2dmp.diagrams.grasp.lane``). The registry names each
lane by its module path only (TASK_MODULES) and imports it when the task is asked for
(`get_task`), so that nothing outside the lanes imports a lane:

    task = get_task(args.task)         # an unknown name: InputError listing task_names()
    task.layout                       # what MakeStation builds (Scenario.task is the name)
    task.episodes.run_episode(...)     # rgb2dmp episodes
    task.demos.collect_scene(...)      # rgb2dmp generate-demos
    task.annotation.make_annotation(...)  # rgb2dmp annotate
    task.benchmark.policy             # benchmarks/episode.py's defaults

The commands add each task's own options in a group of their own (`add_task_options`) and refuse
an option of another task than the chosen one set away from its default (`chosen_task`), so every
option a run was given is its task's.

A task from elsewhere (a test's, a plug-in's): ``register_task(name, module_path)`` before the
command runs, e.g. ``register_task("fake", "fake_task")`` then
``rgb2dmp.diagrams.commands.cli.main(["episodes", "--task", "fake", ...])``. Worker processes
need no registration: the commands send them the task's part itself (an `EpisodeTask` or
`DemoTask`, pickled by its class's module path), so its module must be importable there (a
spawned process has the parent's ``sys.path``).
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

from rgb2dmp.system.errors import InputError

if TYPE_CHECKING:
    from rgb2dmp.diagrams.annotate.annotation_task import AnnotationTask
    from rgb2dmp.diagrams.episodes.demos import DemoTask
    from rgb2dmp.diagrams.episodes.runner import EpisodeTask
    from rgb2dmp.diagrams.station.layout import StationLayout

__all__ = [
    "DEFAULT_TASK",
    "TASK_MODULES",
    "EpisodeBenchmark",
    "Task",
    "add_task_options",
    "chosen_task",
    "get_task",
    "option_defaults",
    "register_task",
    "task_names",
]

TASK_MODULES: dict[str, str] = {
    "unveil": "rgb2dmp.diagrams.unveil.lane",
    "grasp": "rgb2dmp.diagrams.grasp.lane",
}
"""Task name -> the module path of its lane module, which defines ``TASK``."""

DEFAULT_TASK = "unveil"
"""The ``--task`` of a command run without one."""

Part = Literal["episodes", "demos", "annotation"]
"""A Task field whose object adds options to a command (``add_arguments(group)``)."""


@dataclass(frozen=True)
class EpisodeBenchmark:
    """What ``benchmarks/episode.py`` runs of a task unless told otherwise.

    Attributes:
        policy: the default ``--policy``.
        seeds: the default scene seeds.
        rtf_goal: the goal for the real-time factor of a whole episode (build included).
        load_policy: ``(policy, threads) -> loaded policy`` for `Task.episodes.run_episode`,
            its network on `threads` torch CPU threads; None: ``Task.episodes.load_policy``
            (the task sets its network's threads itself).
    """

    policy: str
    seeds: range
    rtf_goal: float
    load_policy: Callable[[str, int], Any] | None = None


@dataclass(frozen=True)
class Task:
    """One task: every part of the project that differs between tasks.

    Attributes:
        name: ``--task NAME`` and ``Scenario.task``.
        layout: what the station builds for it (`rgb2dmp.diagrams.station.station.MakeStation`).
        episodes: its closed-loop episodes (``rgb2dmp episodes``).
        demos: its demo collection (``rgb2dmp generate-demos``).
        annotation: a person's demos (``rgb2dmp annotate``).
        benchmark: ``benchmarks/episode.py``'s defaults.
    """

    name: str
    layout: StationLayout
    episodes: EpisodeTask
    demos: DemoTask
    annotation: AnnotationTask
    benchmark: EpisodeBenchmark


def task_names() -> tuple[str, ...]:
    """The registered tasks' names, the built-in ones first."""
    return tuple(TASK_MODULES)


def register_task(name: str, module_path: str) -> None:
    """Registers the task whose ``TASK`` module `module_path` defines, under `name` (for
    tests and plug-ins; registering the same again changes nothing).

    Raises:
        ValueError: `name` taken by another module.
    """
    if TASK_MODULES.get(name, module_path) != module_path:
        raise ValueError(f"task {name!r} is {TASK_MODULES[name]}, not {module_path}")
    TASK_MODULES[name] = module_path


def get_task(name: str) -> Task:
    """The task registered under `name` (its lane module imported on first use).

    Raises:
        InputError: an unknown name, listing task_names().
    """
    if name not in TASK_MODULES:
        raise InputError(f"--task must be one of {list(task_names())}; got {name!r}")
    task = importlib.import_module(TASK_MODULES[name]).TASK
    if not isinstance(task, Task) or task.name != name:
        raise TypeError(f"{TASK_MODULES[name]}.TASK must be a Task named {name!r}; got {task!r}")
    return task


def add_task_options(parser: argparse.ArgumentParser, part: Part) -> None:
    """Adds ``--task`` (one of task_names(), default DEFAULT_TASK) and every task's own options
    of one command, each task's in its own group (``--task NAME``).

    Args:
        parser: the command's parser.
        part: the Task field whose ``add_arguments`` adds a task's options.
    """
    # No argparse `choices`: an unknown name is refused by `get_task` in one line.
    parser.add_argument(
        "--task", default=DEFAULT_TASK, help=f"the task, one of {list(task_names())}"
    )
    for name in task_names():
        getattr(get_task(name), part).add_arguments(parser.add_argument_group(f"--task {name}"))


def _options_parser(options) -> argparse.ArgumentParser:
    """A parser of only the options ``options.add_arguments(group)`` adds."""
    parser = argparse.ArgumentParser(add_help=False)
    options.add_arguments(parser.add_argument_group())
    return parser


def option_defaults(options) -> argparse.Namespace:
    """The options ``options.add_arguments(group)`` adds, at their defaults."""
    return _options_parser(options).parse_args([])


def chosen_task(args: argparse.Namespace, part: Part) -> Task:
    """The task of ``args.task``, its command's arguments from `add_task_options`.

    Raises:
        InputError: an unknown task; an option of another task set to other than its default
            (the option named, and the task it is for).
    """
    task = get_task(args.task)
    for name in task_names():
        if name == task.name:
            continue
        # argparse has no public list of a parser's options and their option strings.
        for action in _options_parser(getattr(get_task(name), part))._actions:
            if getattr(args, action.dest, action.default) != action.default:
                raise InputError(
                    f"{action.option_strings[0]} is for --task {name}, not --task {task.name}"
                )
    return task
