"""A task of a few lines for the registry's tests (`rgb2dmp.diagrams.tasks.register_task("fake",
"fake_task")`): episodes and demos that are deterministic functions of the seed, no simulation.

Episodes: scene seed s succeeds when (s + --fake-offset) is even; the record carries the worker's
process id and whether the task was registered there; the frame is a grey image of value s.
Demos: scene seed s is accepted when (s + --fake-offset) is even; the sample is a seeded noise
image and a straight path across it. Its demo scenes are FAKE_DEMO_SEEDS. It has no station,
annotation or benchmark runner of its own: the commands it runs through never ask for them.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass

import numpy as np

from rgb2dmp.diagrams import tasks
from rgb2dmp.diagrams.episodes.demos import DemoTask, SceneDemo
from rgb2dmp.diagrams.episodes.runner import EpisodeTask, mean_timing
from rgb2dmp.diagrams.episodes.timing import EpisodeTiming
from rgb2dmp.system.errors import InputError

FAKE_DEMO_SEEDS = range(0, 100)
"""The scene seeds the fake demos take."""


def _Timing(seed: int) -> EpisodeTiming:
    """A made-up timing of scene `seed` (s)."""
    return EpisodeTiming(capture=0.01, simulation=0.02, total=0.03, simulated=0.1 * (seed % 3 + 1))


@dataclass(frozen=True)
class FakeSpec:
    seed: int
    offset: int


class FakeEpisodes(EpisodeTask):
    name = "fake"
    policies = ("fake",)

    def add_arguments(self, group):
        group.add_argument("--fake-offset", type=int, default=0)

    def specs(self, seeds, args):
        return [FakeSpec(int(s), args.fake_offset) for s in seeds]

    def settings(self, args):
        return {"fake_offset": args.fake_offset}

    def check_policy(self, policy, seeds):
        if policy != "fake":
            raise InputError(f"--policy must be 'fake'; got {policy!r}")
        return []

    def load_policy(self, policy):
        return {"pid": os.getpid(), "registered": "fake" in tasks.TASK_MODULES}

    def run_episode(self, policy, spec):
        timing = _Timing(spec.seed)
        record = {
            "seed": spec.seed,
            "success": (spec.seed + spec.offset) % 2 == 0,
            **policy,
            "timing": {**asdict(timing), "real_time_factor": timing.real_time_factor},
        }
        return record, np.full((48, 64, 3), spec.seed % 256, np.uint8)

    def label(self, record):
        return f"seed {record['seed']}"

    def describe(self, record):
        return f"worker {record['pid']}"

    def summary_extras(self, records):
        return {"mean_timing_s": mean_timing(records)}


def FakeSample(scene_seed: int) -> tuple:
    """The fake demo of a scene: (image, path_px, meta, None) for `write_sample`."""
    image = np.random.default_rng(scene_seed).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    t = np.linspace(0.0, 1.0, 50)[:, None]
    path = (1 - t) * [100.0 + scene_seed, 100.0] + t * [500.0, 380.0]
    return image, path, {"scene_seed": scene_seed, "policy": "fake"}, None


class FakeDemos(DemoTask):
    def add_arguments(self, group):
        group.add_argument("--fake-offset", type=int, default=0)

    def settings(self, args):
        return {"fake_offset": args.fake_offset}

    def check_scenes(self, scenes, tried_by):
        if not (FAKE_DEMO_SEEDS.start <= scenes.start and scenes.stop <= FAKE_DEMO_SEEDS.stop):
            raise InputError(f"fake scene seeds lie in [0, 100); {tried_by} leave them")

    def collect_scene(self, settings, slot, scene_seed, variation):
        accepted = (scene_seed + settings["fake_offset"]) % 2 == 0
        return SceneDemo(1, _Timing(scene_seed), FakeSample(scene_seed) if accepted else None)


TASK = tasks.Task(
    name="fake",
    layout=None,
    episodes=FakeEpisodes(),
    demos=FakeDemos(),
    annotation=None,
    benchmark=tasks.EpisodeBenchmark(policy="fake", seeds=range(4, 6), rtf_goal=1.0),
)
