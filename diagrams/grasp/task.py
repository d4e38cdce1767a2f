"""The grasp task of `rgb2dmp episodes`: a target in clutter, pushed free and grasped.

One episode per scene seed: the clutter scene is generated from the seed with the target's kind
(``--target KIND``, or TARGET_KINDS[seed % 4] so that the kinds come in equal numbers), the
clutter (``--clutter sparse|dense``) and, for the dense one, the shape set (``--shapes
seen|unseen``; both in each record), the policy sees the camera image and the tool arm
executes its 3-DoF DMP (`rgb2dmp.diagrams.grasp.attempts`), with a second attempt after an
empty grasp.

Policies (``--policy``): ``straight`` and ``demonstrator`` (`rgb2dmp.diagrams.grasp.policies`,
planned from the ground truth, replanned on the changed scene before a second attempt), or a
grasp checkpoint folder (`rgb2dmp.diagrams.grasp.checkpoint`: the 4-channel Resnet-DMP and its
segmenter, in a `GraspPerception` that sees only the camera image and the target's kind; it
predicts again from the new image before a second attempt). ``--masks oracle`` gives the
checkpoint's network the label image's target mask instead of the segmenter's (a comparison
row). A checkpoint is refused on scene seeds of the grasp demos or of the segmentation data.

After a grasp the robot looks before it trusts its fingers (`RunGrasp`'s look): the target is
found by the checkpoint's segmenter, its own pixels ignored by rendering its own model (reading
only a `RobotView`), or, for ``--masks oracle`` and the ground-truth policies, in the label
image (`rgb2dmp.diagrams.grasp.target_finders`); a hand seen holding something else sets it aside on
free table before the second attempt. ``--no-look`` leaves the judgement to the finger opening
alone (a comparison row).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from rgb2dmp.diagrams.episodes.fixed_weights_policy import FixedWeightsPolicy
from rgb2dmp.diagrams.episodes.runner import EpisodeTask, mean_timing
from rgb2dmp.diagrams.episodes.seeds import GRASP_DEMO_SEEDS, SEGMENTATION_SEEDS
from rgb2dmp.diagrams.grasp.attempts import RunGrasp
from rgb2dmp.diagrams.grasp.checkpoint import check_mask_source, load_grasp_checkpoint
from rgb2dmp.diagrams.grasp.diagram import MakeGraspDiagram
from rgb2dmp.diagrams.grasp.everyday_shapes import SHAPE_SETS, check_shape_set
from rgb2dmp.diagrams.grasp.policies import plan_grasp
from rgb2dmp.diagrams.grasp.robot_view import RobotView
from rgb2dmp.diagrams.grasp.scene import CLUTTERS
from rgb2dmp.diagrams.grasp.target_finders import OracleTargetFinder, SegmenterTargetFinder
from rgb2dmp.diagrams.station.scenario import Scenario, load_scenario
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import GRASP_KIND
from rgb2dmp.system.target_kinds import TARGET_KINDS, check_target_kind

__all__ = [
    "GraspSpec",
    "GraspTask",
    "add_scene_arguments",
    "check_scene_options",
    "grasp_scenario",
    "RunGraspSpec",
    "episode_target_kind",
    "scene_record",
]


def episode_target_kind(seed: int, target: str | None) -> str:
    """The episode's target kind: `target`, or TARGET_KINDS[seed % 4].

    Raises:
        InputError: a kind that is not one of TARGET_KINDS.
    """
    if target is None:
        return TARGET_KINDS[int(seed) % len(TARGET_KINDS)]
    check_target_kind(target, "--target")
    return target


@dataclass(frozen=True)
class GraspSpec:
    """One grasp episode: the scene seed, the target's kind (one of TARGET_KINDS), where a
    checkpoint policy's target mask comes from (one of MASK_SOURCES; unused by the ground-truth
    policies), whether the robot looks after a grasp, and the scene's clutter (one of
    `scene.CLUTTERS`) and shape set (one of `everyday_shapes.SHAPE_SETS`, "unseen" with the
    dense clutter only; `scene.ClutterSceneConfig`)."""

    seed: int
    target: str
    masks: str = "segmenter"
    look: bool = True
    clutter: str = "sparse"
    shapes: str = "seen"

    def validate(self) -> None:
        """Raises InputError naming the first bad field."""
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise InputError(f"seed must be an integer >= 0; got {self.seed!r}")
        if self.seed < 0:
            raise InputError(f"seed must be >= 0; got {self.seed}")
        episode_target_kind(self.seed, self.target)
        check_mask_source(self.masks, "--masks")
        if not isinstance(self.look, bool):
            raise InputError(f"look must be true or false; got {self.look!r}")
        check_scene_options(self.clutter, self.shapes)


def check_scene_options(clutter, shapes) -> None:
    """Refuses a clutter outside CLUTTERS or a shape set outside SHAPE_SETS (the unseen shapes
    with the dense clutter only).

    Raises:
        InputError: naming ``--clutter`` or ``--shapes``.
    """
    if not isinstance(clutter, str) or clutter not in CLUTTERS:
        raise InputError(f"--clutter must be one of {list(CLUTTERS)}; got {clutter!r}")
    check_shape_set(shapes, "--shapes")
    if shapes != "seen" and clutter != "dense":
        raise InputError(f"--shapes {shapes} are shapes of the dense clutter; add --clutter dense")


def add_scene_arguments(group: argparse._ArgumentGroup) -> None:
    """Adds ``--clutter`` and ``--shapes`` (the scenes' clutter and shape set), checked by
    `check_scene_options`."""
    group.add_argument(
        "--clutter",
        default="sparse",
        help=f"the scenes' clutter, one of {list(CLUTTERS)}: sparse primitives, or everyday "
        "objects touching the target with piles (default sparse)",
    )
    group.add_argument(
        "--shapes",
        default="seen",
        help=f"the dense clutter's shapes, one of {list(SHAPE_SETS)}: the training families "
        "or the held-out ones (default seen)",
    )


def scene_record(spec: GraspSpec) -> dict:
    """What a record or a sample's meta names of the scene beyond its seed: the clutter and
    the shape set."""
    return {"clutter": spec.clutter, "shapes": spec.shapes}


def grasp_scenario(spec: GraspSpec) -> Scenario:
    """The "grasp" Scenario of an episode: its scene seed, target kind, clutter and shapes."""
    spec.validate()
    base = load_scenario("clutter")
    scene = replace(
        base.scene_config, target_kind=spec.target, clutter=spec.clutter, shapes=spec.shapes
    )
    return replace(base, scene_seed=int(spec.seed), scene_config=scene)


def _CurrentScene(grasp, root_context):
    """The station's scene with every object at its pose in `root_context` (ground truth)."""
    info = grasp.station.info
    plant_context = info.plant.GetMyContextFromRoot(root_context)
    objects = [
        dataclasses.replace(
            item,
            pose=info.plant.EvalBodyPoseInWorld(
                plant_context, info.plant.GetBodyByName(item.name, info.scene_instance)
            ),
        )
        for item in info.scene.objects
    ]
    return dataclasses.replace(info.scene, objects=objects)


def _watched(find_target, watch):
    """The finder `find_target` that first calls `watch` with the root context."""

    def Find(root):
        watch(root)
        return find_target(root)

    return Find


def RunGraspSpec(
    policy, spec: GraspSpec, *, meshcat=None, record_html=None, options=None, watch_look=None
):
    """Runs one grasp episode with a ground-truth policy ("straight" or "demonstrator") or a
    loaded grasp checkpoint (`GraspCheckpointPolicy`, masks from ``spec.masks``), with
    `options` (GraspOptions; None for the defaults). `watch_look`, if given, is called with
    the grasp diagram and the root context at each of the look's images, before the finder
    (e.g. to record them).

    Returns:
        (record, result): the JSON-ready record (seed, target, masks, look, success,
        success_attempt, failure, per-attempt finger openings, judgements, slips, looks, set-aside
        spots and weights, timing in s) and the `GraspResult`.
    """
    spec.validate()
    start = time.perf_counter()
    scenario = grasp_scenario(spec)
    learned = not isinstance(policy, str)
    if learned:
        system = policy.Perception(spec.masks)
    else:
        system = FixedWeightsPolicy(np.zeros((3, 10)))
        system.set_name(policy)
    grasp = MakeGraspDiagram(scenario, system, meshcat, options=options)
    info = grasp.station.info
    base_xy = scenario.tool_arm.X_WB.GetDeterministicValue().translation()[:2]
    build_s = time.perf_counter() - start

    def plan(root, scene):
        weights = plan_grasp(policy, scene, base_xy, info.X_WC, info.camera_info)
        system.SetWeights(system.GetMyMutableContextFromRoot(root), weights)

    find_target = None
    if spec.look:
        segmented = learned and spec.masks == "segmenter"
        find_target = (
            SegmenterTargetFinder(RobotView(grasp), policy.segmenter)
            if segmented
            else OracleTargetFinder(grasp)
        )
        if watch_look is not None:
            find_target = _watched(find_target, lambda root: watch_look(grasp, root))
    result = RunGrasp(
        grasp,
        configure=None if learned else lambda root: plan(root, info.scene),
        replan=None if learned else lambda root: plan(root, _CurrentScene(grasp, root)),
        find_target=find_target,
        record_html=record_html,
    )
    timing = result.timing
    timing.build = build_s
    timing.total += build_s
    record = {
        "seed": int(spec.seed),
        "target": spec.target,
        "masks": spec.masks if learned else None,
        "look": spec.look,
        **scene_record(spec),
        "success": bool(result.success),
        "success_attempt": result.success_attempt,
        "failure": result.failure,
        "attempts": [
            {
                "width_closed": round(a.width_closed, 5),
                "held": a.held,
                "success": a.success,
                "slip": None if a.slip is None else round(a.slip, 5),
                "followed": None if a.followed is None else round(a.followed, 4),
                "seen_held": a.seen_held,
                "set_aside": None if a.set_aside is None else np.round(a.set_aside, 4).tolist(),
                "weights": np.round(a.weights, 6).tolist(),
            }
            for a in result.attempts
        ],
        "target_height": round(result.target_height, 4),
        "timing": {
            **{k: round(float(v), 4) for k, v in asdict(timing).items()},
            "real_time_factor": round(float(timing.real_time_factor), 3),
        },
    }
    return record, result


class GraspTask(EpisodeTask):
    """The grasp task (see the module docstring)."""

    name = "grasp"
    policies = ("straight", "demonstrator")
    sample_kind = GRASP_KIND

    def add_arguments(self, group: argparse._ArgumentGroup) -> None:
        group.add_argument(
            "--target",
            default=None,
            help=f"the target's kind, one of {list(TARGET_KINDS)} (default: by seed)",
        )
        group.add_argument(
            "--masks",
            default="segmenter",
            help="a checkpoint's target masks: segmenter (as shipped) or oracle (the label "
            "image's, for comparison)",
        )
        group.add_argument(
            "--no-look",
            dest="look",
            action="store_false",
            help="judge a grasp by the finger opening alone, without the look after the lift "
            "(for comparison)",
        )
        add_scene_arguments(group)

    def specs(self, seeds: range, args: argparse.Namespace) -> list[GraspSpec]:
        target, masks = getattr(args, "target", None), getattr(args, "masks", "segmenter")
        look = getattr(args, "look", True)
        clutter, shapes = getattr(args, "clutter", "sparse"), getattr(args, "shapes", "seen")
        specs = [
            GraspSpec(int(s), episode_target_kind(int(s), target), masks, look, clutter, shapes)
            for s in seeds
        ]
        for spec in specs:
            spec.validate()
        return specs

    def settings(self, args: argparse.Namespace) -> dict:
        return {
            "target": getattr(args, "target", None),
            "masks": getattr(args, "masks", None),
            "look": getattr(args, "look", True),
            "clutter": getattr(args, "clutter", "sparse"),
            "shapes": getattr(args, "shapes", "seen"),
        }

    def check_policy(self, policy: str, seeds: range) -> list[str]:
        if str(policy) in self.policies:
            return []
        if not Path(policy).is_dir():
            raise InputError(
                f"--policy for --task grasp must be one of {list(self.policies)} or a grasp "
                f"checkpoint folder; got {str(policy)!r}"
            )
        self.check_checkpoint_kind(policy)
        load_grasp_checkpoint(policy)
        trained = [GRASP_DEMO_SEEDS, *SEGMENTATION_SEEDS.values()]
        overlap = sorted(s for s in seeds if any(s in r for r in trained))
        if overlap:
            raise InputError(
                f"--seeds {seeds.start}:{seeds.stop} overlaps the grasp demo or segmentation "
                f"scenes (diagrams/episodes/seeds.py): {overlap[:10]}; pick seeds outside them"
            )
        return []

    def load_policy(self, policy: str):
        if str(policy) in self.policies:
            return str(policy)
        return load_grasp_checkpoint(policy)

    def run_episode(self, policy, spec: GraspSpec) -> tuple[dict, np.ndarray]:
        record, result = RunGraspSpec(policy, spec)
        return record, result.image_after

    def label(self, record: dict) -> str:
        attempt = record["success_attempt"]
        return f"seed {record['seed']} {record['target']}: " + (
            f"attempt {attempt}" if attempt else record["failure"]
        )

    def describe(self, record: dict) -> str:
        outcome = (
            f"attempt {record['success_attempt']}"
            if record["success"]
            else f"failure: {record['failure']}"
        )
        return (
            f"target {record['target']}, {outcome}, {len(record['attempts'])} attempt(s) "
            f"({record['timing']['total']:.1f} s)"
        )

    def summary_extras(self, records: list[dict]) -> dict:
        kinds = {
            kind: {
                "n": sum(r["target"] == kind for r in records),
                "successes": sum(r["target"] == kind and r["success"] for r in records),
            }
            for kind in TARGET_KINDS
        }
        return {
            "successes_first_attempt": sum(r["success_attempt"] == 1 for r in records),
            "successes_second_attempt": sum(r["success_attempt"] == 2 for r in records),
            "per_kind": kinds,
            "failures": {
                reason: sum(r["failure"] == reason for r in records)
                for reason in sorted({r["failure"] for r in records if r["failure"]})
            },
            "mean_timing_s": mean_timing(records),
        }
