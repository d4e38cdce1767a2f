"""The grasp task's demos for ``rgb2dmp generate-demos`` (paper Section V-B).

A slot's scene is the clutter table of its scene seed with the target kind
TARGET_KINDS[seed % 4] (`rgb2dmp.diagrams.grasp.task`), every scene seed in
`seeds.GRASP_DEMO_SEEDS`. The ground-truth demonstrator (`rgb2dmp.diagrams.grasp.policies`)
plans one push-then-grasp path, which is executed (`RunGrasp`, one attempt; ``--attempts 2``:
a second, replanned on the scene the first left, after the look has set aside what a failed
first attempt held, as in an episode); the scene is kept only if an attempt grasps and lifts
the target (ground truth), that attempt's path lies in the image and the target is seen, else
the slot tries its next scene. The sample (a grasp sample of ``system.samples``), of the
attempt that grasped: the captured image its path was planned on, the executed DMP path in
pixels with its image yaw, the target's mask from the label image (ground truth), and in
``meta`` the scene seed, the target kind, the clutter and the shape set (``--clutter``,
``--shapes``: `rgb2dmp.diagrams.grasp.task.add_scene_arguments`), the policy and the outcome
(``success_attempt`` names the attempt).
"""

from __future__ import annotations

import argparse

import numpy as np

from rgb2dmp.diagrams.episodes.demos import DemoTask, SceneDemo
from rgb2dmp.diagrams.episodes.seeds import check_demo_scenes
from rgb2dmp.diagrams.grasp.options import GraspOptions
from rgb2dmp.diagrams.grasp.task import (
    GraspSpec,
    RunGraspSpec,
    add_scene_arguments,
    check_scene_options,
    episode_target_kind,
    scene_record,
)
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import GRASP_TASK, IMAGE_SIZE_HW

__all__ = ["DEMO_ATTEMPTS", "grasp_demo_options", "GraspDemos", "grasp_sample"]


DEMO_ATTEMPTS = (1, 2)
"""The attempts a grasp demo may take (``--attempts``)."""


def grasp_demo_options(attempts: int = 1):
    """The GraspOptions a grasp demo is executed with: `attempts` attempts (one of
    DEMO_ATTEMPTS), the target's mask recorded for the sample."""
    return GraspOptions(max_attempts=attempts, record_target_mask=True)


def _sample_attempt(result):
    """The attempt a grasp sample is of: the one that grasped, else the first."""
    return result.attempts[(result.success_attempt or 1) - 1]


def grasp_sample(
    result, scene_seed: int, target_kind: str, policy: str, scene: dict | None = None
) -> tuple:
    """The grasp sample of the attempt that grasped, else of the first (see the module
    docstring).

    Args:
        result: the episode's `GraspResult`, run with ``record_target_mask``.
        scene_seed: its scene seed.
        target_kind: its target's kind.
        policy: ``meta.policy``.
        scene: the scene's clutter and shape set (`task.scene_record`), put in the meta;
            None records neither (a sample without them is of the sparse clutter).

    Returns:
        (image, path_px, meta, target_mask) for `write_sample`: the image the attempt's path
        was planned on, its DMP path in pixels, shape (N, 3), the yaw unwrapped, the meta
        (task, scene seed, target kind, the `scene` keys, policy, outcome) and the target's
        mask.
    """
    attempt = _sample_attempt(result)
    meta = {
        "task": GRASP_TASK,
        "scene_seed": scene_seed,
        "target_kind": target_kind,
        **(scene or {}),
        "policy": policy,
        "outcome": {
            "success_attempt": result.success_attempt,
            "width_closed": round(attempt.width_closed, 5),
            "slip": None if attempt.slip is None else round(attempt.slip, 5),
            "target_height": round(result.target_height, 4),
        },
    }
    path = np.column_stack([attempt.path_px[:, :2], np.unwrap(attempt.path_px[:, 2])])
    return attempt.image, path, meta, attempt.target_mask


class GraspDemos(DemoTask):
    """The grasp demonstrator's attempts on a scene (see the module docstring); its options
    are the scenes' clutter and shape set and the attempts."""

    def add_arguments(self, group: argparse._ArgumentGroup) -> None:
        add_scene_arguments(group)
        group.add_argument(
            "--attempts",
            type=int,
            default=1,
            help="the demonstrator's attempts a scene, 1 or 2: the second replanned after the "
            "look set aside what the first held; the sample is the attempt that grasped "
            "(default 1)",
        )

    def settings(self, args: argparse.Namespace) -> dict:
        clutter, shapes = getattr(args, "clutter", "sparse"), getattr(args, "shapes", "seen")
        check_scene_options(clutter, shapes)
        attempts = getattr(args, "attempts", 1)
        if attempts not in DEMO_ATTEMPTS:
            raise InputError(f"--attempts must be one of {list(DEMO_ATTEMPTS)}; got {attempts}")
        return {"clutter": clutter, "shapes": shapes, "attempts": attempts}

    def check_scenes(self, scenes: range, tried_by: str) -> None:
        check_demo_scenes("grasp", "GRASP_DEMO_SEEDS", scenes, tried_by)

    def collect_scene(
        self, settings: dict, slot: int, scene_seed: int, variation: int
    ) -> SceneDemo:
        """The demonstrator is deterministic: `variation` is unused."""
        kind = episode_target_kind(scene_seed, None)
        spec = GraspSpec(scene_seed, kind, clutter=settings["clutter"], shapes=settings["shapes"])
        options = grasp_demo_options(settings["attempts"])
        _, result = RunGraspSpec("demonstrator", spec, options=options)
        if not result.success:
            return SceneDemo(1, result.timing, None)
        attempt = _sample_attempt(result)
        h, w = IMAGE_SIZE_HW
        ends = attempt.path_px[[0, -1], :2]
        inside = bool(np.all((ends >= 0) & (ends < [w, h])))
        if not (inside and attempt.target_mask.any()):
            return SceneDemo(1, result.timing, None)
        sample = grasp_sample(result, scene_seed, kind, "demonstrator", scene_record(spec))
        return SceneDemo(1, result.timing, sample)
