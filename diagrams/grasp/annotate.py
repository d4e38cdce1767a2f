"""The grasp task's part of ``rgb2dmp annotate``: a person's grasp approaches on simulated
clutter tables.

`GraspAnnotation`: one simulated clutter table per seed, its target of kind
`rgb2dmp.diagrams.grasp.task.episode_target_kind` (the scene holds one object of that kind; the page
names it). The person draws the approach of the gripper's finger tips (start away from the
target, end at it: the fingers close on what lies `PAD_SETBACK` behind the tips where the path
ends); the gripper's yaw is constant along the path, the direction from the drawn start to the
drawn end (`fit_grasp_path`), as the ground-truth policies' straight paths have it. A try is one
attempt, executed as `rgb2dmp.diagrams.grasp.task.RunGraspSpec` executes the ground-truth
policies (`RunGrasp` with `grasp_demo_options`: one attempt, a failed try means "draw again");
success is the target grasped and lifted (`GraspResult.success`). A success is stored as the
grasp demos' sample (`grasp_sample`: the executed DMP path W phi(s) with its yaw, the target's
mask, ``meta.policy`` "person") with the failure of each try.

There is no ``--images`` mode: a grasp sample needs its target's mask, which one's own images
lack.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rgb2dmp.diagrams.annotate.annotation import PERSON_POLICY, Annotation, Scene
from rgb2dmp.diagrams.annotate.annotation_task import AnnotationTask
from rgb2dmp.diagrams.annotate.path_fit import fit_grasp_path
from rgb2dmp.diagrams.annotate.simulated import BuiltScene, Executed, SimulatedAnnotation
from rgb2dmp.diagrams.episodes.policy_wiring import rgb_array
from rgb2dmp.diagrams.episodes.seeds import (
    GRASP_DEMO_SEEDS,
    GRASP_PERSON_REFUSED,
    check_person_scenes,
)
from rgb2dmp.diagrams.grasp.attempts import RunGrasp
from rgb2dmp.diagrams.grasp.demos import grasp_demo_options, grasp_sample
from rgb2dmp.diagrams.grasp.diagram import N_DOFS, MakeGraspDiagram
from rgb2dmp.diagrams.grasp.task import GraspSpec, episode_target_kind, grasp_scenario
from rgb2dmp.diagrams.station.grippers import PAD_SETBACK
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.target_kinds import TARGET_KINDS

__all__ = ["GRASP_ANNOTATION", "GraspAnnotation", "GraspAnnotationTask", "grasp_outcome_text"]


def grasp_outcome_text(result, kind: str, success_height: float) -> str:
    """A grasp try's outcome in words: grasped at which attempt, or the failure
    (`GraspResult.failure`), and the target's height.

    Args:
        result: the try's `GraspResult`.
        kind: the target's kind.
        success_height: `GraspOptions.success_height` (m).
    """
    verdict = (
        f"grasped and lifted at attempt {result.success_attempt}"
        if result.success
        else f"not grasped ({result.failure})"
    )
    return (
        f"{verdict}, the {kind}'s lowest point {100 * result.target_height:.1f} cm above the "
        f"table (success: held by both fingers, {100 * success_height:g} cm up)"
    )


class GraspAnnotation(SimulatedAnnotation):
    """The simulated clutter tables of `seeds`, a target of one kind on each (see the module
    docstring).

    Args:
        seeds: scene seeds, none in `seeds.GRASP_PERSON_REFUSED`.
        out, split: as for `Annotation`.
        target: the targets' kind (one of `TARGET_KINDS`), or None for TARGET_KINDS[seed % 4]
            (`episode_target_kind`).

    Raises:
        InputError: refused seeds, an unknown target kind.
    """

    mode = "grasp"
    kept = "grasped"

    def __init__(self, seeds: range, out: Path, split: str, target: str | None = None):
        demos = GRASP_DEMO_SEEDS
        suggested = f"{demos.start}:{demos.start + 100} (GRASP_DEMO_SEEDS)"
        check_person_scenes(seeds, GRASP_PERSON_REFUSED, suggested)
        specs = [GraspSpec(int(s), episode_target_kind(int(s), target)) for s in seeds]
        for spec in specs:
            spec.validate()
        scenes = [
            Scene(f"person_{s.seed:06d}", f"scene seed {s.seed}", seed=s.seed, target=s.target)
            for s in specs
        ]
        super().__init__(scenes, out, split, "grasp")

    def help(self, scene: Scene) -> str:
        kind = scene.target
        return (
            f"Grasp the {kind}: draw the path of the gripper's finger tips across the table, "
            f"from free table away from the {kind} to where the tips stop, about "
            f"{100 * PAD_SETBACK:.0f} cm past its centre (the fingers close on what lies just "
            "behind their tips); what stands in the way is pushed. The robot stands below the "
            "image: approach from below. The gripper points from your path's start to its end "
            "all along (the arrow). Submit executes it in the simulated station (several "
            f"seconds); a grasped and lifted {kind} stores the scene, else draw again."
        )

    def _fit_path(self, points_px) -> tuple[np.ndarray, np.ndarray]:
        return fit_grasp_path(points_px)

    def _BuildScene(self, scene: Scene, meshcat) -> BuiltScene:
        policy = self._PersonPolicy(N_DOFS)
        grasp = MakeGraspDiagram(
            grasp_scenario(GraspSpec(scene.seed, scene.target)),
            policy,
            meshcat,
            options=grasp_demo_options(),
        )
        image = rgb_array(
            grasp.diagram.GetOutputPort("camera.rgb_image").Eval(grasp.CreateContext())
        )
        return BuiltScene(scene.name, grasp, policy, image)

    def _Execute(self, scene: Scene, built: BuiltScene, configure, record_html: Path):
        result = RunGrasp(built.episode, configure=configure, record_html=record_html)
        attempt = result.attempts[0]
        return Executed(
            success=bool(result.success),
            measures={
                "success_attempt": result.success_attempt,
                "failure": result.failure,
                "target_height": round(result.target_height, 4),
                "width_closed": round(attempt.width_closed, 5),
            },
            text=grasp_outcome_text(result, scene.target, built.episode.options.success_height),
            path_px=attempt.path_px[:, :2],
            image_after=result.image_after,
            result=result,
        )

    def _Sample(
        self, scene: Scene, built: BuiltScene, path_px: np.ndarray, executed: Executed, log: dict
    ) -> tuple:
        """The grasp demos' sample of the attempt (`grasp_sample`: its image,
        the executed path, the target's mask) with the tries."""
        image, path, meta, target_mask = grasp_sample(
            executed.result, int(scene.seed), scene.target, PERSON_POLICY
        )
        meta["tries"] = len(log["tries"])
        meta["failure_per_try"] = [t["failure"] for t in log["tries"]]
        return image, path, meta, target_mask


class GraspAnnotationTask(AnnotationTask):
    """``rgb2dmp annotate --task grasp``: `GraspAnnotation` on ``--seeds``."""

    def add_arguments(self, group: argparse._ArgumentGroup) -> None:
        group.add_argument(
            "--target",
            default=None,
            help=f"the target's kind, one of {list(TARGET_KINDS)} (default: by seed)",
        )

    def check_arguments(self, args: argparse.Namespace) -> None:
        if args.images is not None:
            raise InputError(
                "--images stores unveil paths only: a grasp sample needs its target's mask, "
                "which one's own images lack; give --seeds for simulated grasp scenes"
            )

    def make_annotation(
        self, args: argparse.Namespace, seeds: range | None, out: Path, split: str
    ) -> Annotation:
        return GraspAnnotation(seeds, out, split, args.target)


GRASP_ANNOTATION = GraspAnnotationTask()
"""The grasp task's `AnnotationTask` (its `Task.annotation`)."""
