"""The grasp task's demos for ``rgb2dmp generate-demos`` (paper Section V-B).

A slot's scene is the clutter table of its scene seed with the target kind
TARGET_KINDS[seed % 4] (`rgb2dmp.diagrams.grasp.task`), every scene seed in
`seeds.GRASP_DEMO_SEEDS`. The ground-truth demonstrator (`rgb2dmp.diagrams.grasp.policies`)
plans one push-then-grasp path, which is executed (`RunGrasp`, one attempt); the scene is kept
only if that grasps and lifts the target (ground truth), its path lies in the image and the
target is seen, else the slot tries its next scene. The sample (a grasp sample of
``system.samples``): the captured image the path was planned on, the executed DMP path in
pixels with its image yaw, the target's mask from the label image (ground truth), and in
``meta`` the scene seed, the target kind, the clutter and the shape set (``--clutter``,
``--shapes``: `rgb2dmp.diagrams.grasp.task.add_scene_arguments`), the policy and the outcome.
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
from rgb2dmp.system.sample_kinds import GRASP_TASK, IMAGE_SIZE_HW

__all__ = ["grasp_demo_options", "GraspDemos", "grasp_sample"]


def grasp_demo_options():
    """The GraspOptions a grasp demo is executed with: one attempt, the target's mask
    recorded for the sample."""
    return GraspOptions(max_attempts=1, record_target_mask=True)


def grasp_sample(
    result, scene_seed: int, target_kind: str, policy: str, scene: dict | None = None
) -> tuple:
    """The grasp sample of an episode's first attempt (see the module docstring).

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
    attempt = result.attempts[0]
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
    """The grasp demonstrator's one attempt a scene (see the module docstring); its options
    are the scenes' clutter and shape set."""

    def add_arguments(self, group: argparse._ArgumentGroup) -> None:
        add_scene_arguments(group)

    def settings(self, args: argparse.Namespace) -> dict:
        clutter, shapes = getattr(args, "clutter", "sparse"), getattr(args, "shapes", "seen")
        check_scene_options(clutter, shapes)
        return {"clutter": clutter, "shapes": shapes}

    def check_scenes(self, scenes: range, tried_by: str) -> None:
        check_demo_scenes("grasp", "GRASP_DEMO_SEEDS", scenes, tried_by)

    def collect_scene(
        self, settings: dict, slot: int, scene_seed: int, variation: int
    ) -> SceneDemo:
        """The demonstrator is deterministic: `variation` is unused."""
        kind = episode_target_kind(scene_seed, None)
        spec = GraspSpec(scene_seed, kind, clutter=settings["clutter"], shapes=settings["shapes"])
        _, result = RunGraspSpec("demonstrator", spec, options=grasp_demo_options())
        attempt = result.attempts[0]
        h, w = IMAGE_SIZE_HW
        ends = attempt.path_px[[0, -1], :2]
        inside = bool(np.all((ends >= 0) & (ends < [w, h])))
        if not (result.success and inside and attempt.target_mask.any()):
            return SceneDemo(1, result.timing, None)
        sample = grasp_sample(result, scene_seed, kind, "demonstrator", scene_record(spec))
        return SceneDemo(1, result.timing, sample)
