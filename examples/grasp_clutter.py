"""One closed-loop grasp in clutter in Drake, headless, with the shipped grasp policy.

The pipeline, step by step: a cluttered table whose target (named by its kind) stands among
neighbours (the scenario; ``--clutter dense`` by default: everyday objects touching the target,
piles of two; ``sparse``: the primitives a few cm apart); the segmenter finds the target's mask
in the camera image; its minimum enclosing circle, masked out of the image and given as a fourth
channel, goes into the 4-channel Resnet-DMP (the clutter's shipped checkpoint, CHECKPOINTS),
which outputs a 3-DoF DMP: the gripper's path in the image and its yaw; the grasp diagram
projects the path onto the table and drives the tool arm along it at a fixed height, pushing the
clutter aside, then closes the fingers until their force limit, judges the grasp from the finger
opening and lifts; an empty grasp runs the DMP reversed, takes a new image and tries once more.
The success (the target held by both fingers 5 cm above the table through the 1 s hold, within
30 degrees of upright) comes from the ground truth, never read by the policy.

Writes episode.html (the Meshcat recording; open it in a browser), before.png (the image the
network saw, with the target's circle and the path drawn; a circle at the path's start) and
after.png (the camera at the end) into --out, a new or empty folder; without --out, into the
next free out/grasp/NNN/. The last stdout line is one JSON object.

Usage: .venv/bin/python examples/grasp_clutter.py [--seed S] [--target KIND]
    [--clutter dense|sparse] [--shapes seen|unseen] [--checkpoint DIR] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np
from pydrake.geometry import Meshcat

from rgb2dmp.diagrams.episodes.example_files import draw_path, out_folder
from rgb2dmp.diagrams.grasp.checkpoint import load_grasp_checkpoint
from rgb2dmp.diagrams.grasp.task import (
    GraspSpec,
    RunGraspSpec,
    check_scene_options,
    episode_target_kind,
)
from rgb2dmp.learned.grasp_input import enclosing_circle
from rgb2dmp.system.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
CHECKPOINTS = {
    "dense": ROOT / "learned" / "checkpoints" / "grasp_dense_resnet18",
    "sparse": ROOT / "learned" / "checkpoints" / "grasp_sim_resnet18",
}
"""The shipped grasp policy of each clutter."""
DEFAULT_SEEDS = {"dense": 130202, "sparse": 130200}
"""Per clutter, a scene of `seeds.GRASP_TEST_SEEDS` (no model was trained or chosen on it) whose
target the clutter's shipped policy grasps at its first attempt."""

SHIPPED_RATE = "see README.md for the shipped policy's success on 80 new scenes"


def DrawGrasp(rgb: np.ndarray, path_px: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """`draw_path` with the target's enclosing circle (green) drawn too."""
    image = draw_path(rgb, path_px)
    if mask is not None and mask.any():
        x, y, r = enclosing_circle(mask)
        cv2.circle(image, (round(x), round(y)), round(r), (0, 200, 0), 2, cv2.LINE_AA)
    return image


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--seed", type=int, default=None, help="scene seed (default: the clutter's DEFAULT_SEEDS)"
    )
    parser.add_argument(
        "--target", default=None, help="the target's kind: mug, can, box or ball (default: by seed)"
    )
    parser.add_argument(
        "--clutter", default="dense", help="the clutter, dense or sparse (default dense)"
    )
    parser.add_argument(
        "--shapes", default="seen", help="dense clutter's shapes, seen or unseen (default seen)"
    )
    parser.add_argument(
        "--checkpoint", type=Path, default=None, help="checkpoint folder (default: the clutter's)"
    )
    parser.add_argument("--out", type=Path, default=None, help="new or empty folder")
    args = parser.parse_args(argv)
    check_scene_options(args.clutter, args.shapes)
    args.seed = DEFAULT_SEEDS[args.clutter] if args.seed is None else args.seed
    args.checkpoint = args.checkpoint or CHECKPOINTS[args.clutter]
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0; got {args.seed}")
    target = episode_target_kind(args.seed, args.target)
    spec = GraspSpec(args.seed, target, clutter=args.clutter, shapes=args.shapes)
    policy = load_grasp_checkpoint(args.checkpoint)
    out = out_folder(ROOT, "grasp", args.out)

    print(
        f"scene seed {args.seed}: a {spec.target} among the {args.clutter} clutter on the table",
        flush=True,
    )
    print(
        "image -> segmenter -> target circle -> 4-channel Resnet-DMP -> x, y, yaw on the table "
        "-> push and grasp, force-limited closing, lift (2 attempts at most)",
        flush=True,
    )
    record, result = RunGraspSpec(policy, spec, meshcat=Meshcat(), record_html=out / "episode.html")

    before, after = out / "before.png", out / "after.png"
    if result.attempts:
        first = result.attempts[0]
        mask = policy.segmenter.target_mask(first.image, spec.target)
        cv2.imwrite(str(before), DrawGrasp(first.image, first.path_px, mask))
    else:  # the target was not found: the image as seen
        cv2.imwrite(str(before), cv2.cvtColor(result.image_after, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(after), cv2.cvtColor(result.image_after, cv2.COLOR_RGB2BGR))
    outcome = (
        f"success at attempt {result.success_attempt}"
        if result.success
        else f"failure ({result.failure})"
    )
    print(
        f"{outcome}: the {spec.target} {result.target_height * 100:.1f} cm above the table at "
        f"the end; {SHIPPED_RATE}",
        flush=True,
    )
    print(f"wrote {result.record_html}, {before}, {after}", flush=True)
    summary = {
        "success": result.success,
        "success_attempt": result.success_attempt,
        "failure": result.failure,
        "seed": args.seed,
        "target": spec.target,
        "clutter": args.clutter,
        "shapes": args.shapes,
        "checkpoint": str(args.checkpoint),
        "attempts": len(result.attempts),
        "target_height_m": round(result.target_height, 4),
        "wall_time_s": round(result.timing.total, 2),
        "recording_html": result.record_html,
        "before_png": str(before),
        "after_png": str(after),
    }
    print(json.dumps(summary), flush=True)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except InputError as error:
        print(f"grasp_clutter.py: error: {error}", file=sys.stderr)
        sys.exit(2)
