"""What ``rgb2dmp generate-demos`` needs of a task: its options and one scene's collection.

The command (`rgb2dmp.diagrams.commands.generate_demos`) owns the slots, their scene seeds, the
worker processes and the sample files; a task's `DemoTask` adds its own options, turns them
into the run's settings and collects one scene:

    own = demos.settings(args)                  # recorded with the set's settings
    demo = demos.collect_scene(settings, slot, scene_seed, variation)  # the run's settings

The `DemoTask` object travels to the worker processes inside each job (it is pickled by its
class's module path), so a task registered at run time (`rgb2dmp.diagrams.tasks.register_task`)
collects there too.
"""

from __future__ import annotations

import abc
import argparse
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rgb2dmp.diagrams.episodes.timing import EpisodeTiming

__all__ = ["DemoTask", "SceneDemo"]


@dataclass
class SceneDemo:
    """One scene's collection.

    Attributes:
        tries: the proposals tried on the scene.
        timing: the last episode's timing.
        sample: when accepted, (image, path_px, meta, target_mask) for `write_sample`: the
            RGB uint8 image, shape (H, W, 3), the path in pixels, shape (N, n_dofs), the
            meta and the target's mask (None but for a sample kind with a mask); None when
            the scene was rejected.
    """

    tries: int
    timing: EpisodeTiming
    sample: tuple | None


class DemoTask(abc.ABC):
    """A task's demo collection for ``rgb2dmp generate-demos``."""

    @abc.abstractmethod
    def add_arguments(self, group: argparse._ArgumentGroup) -> None:
        """Adds the task's own options of generate-demos (read back by `settings`)."""

    @abc.abstractmethod
    def settings(self, args: argparse.Namespace) -> dict:
        """The task's options as JSON-ready settings: recorded with the set's (a set is resumed
        only with the same ones), which `collect_scene` receives.

        Raises:
            InputError: a bad task option.
        """

    @abc.abstractmethod
    def check_scenes(self, scenes: range, tried_by: str) -> None:
        """Refuses a run whose scene seeds (every one it may try, consecutive) leave the
        task's demo seeds (`rgb2dmp.diagrams.episodes.seeds`); `tried_by` names the
        arguments that give them, for the message.

        Raises:
            InputError: a scene outside them.
        """

    @abc.abstractmethod
    def collect_scene(
        self, settings: dict, slot: int, scene_seed: int, variation: int
    ) -> SceneDemo:
        """Collects the demonstration of one scene; runs in a worker process.

        Args:
            settings: the run's settings (JSON-ready), those of `settings` among them.
            slot: the sample's slot index.
            scene_seed: the scene's seed.
            variation: the seed of the demonstrator's variations on this scene.
        """
