"""``rgb2dmp generate-segmentation``: segmentation samples rendered from clutter scenes.

    rgb2dmp generate-segmentation --split train|dev|test --n N [--seed S] --out DIR
        [--scenes home|look] [--viewpoint random|default] [--clutter sparse|dense]
        [--shapes seen|unseen] [--workers W]

Scene seed S + i (0 <= i < N; S defaults to the start of the split's range) goes to
``DIR/<split>/scene_<seed>/`` (`rgb2dmp.learned.segmentation_dataset` format); the seeds must lie
in the split's range of `rgb2dmp.diagrams.episodes.seeds.SEGMENTATION_SEEDS`, so the splits never
share a scene.

``--scenes home`` (the default): each scene is the station of ``load_scenario("clutter")`` at
that seed, seen from the scene's random viewpoint (`rgb2dmp.diagrams.station.viewpoint.
random_viewpoint`, redrawn where the camera arm cannot reach it) or the default one, with both
arms at the station's start posture (the tool arm's home). The camera's colour image is the
sample's image; its label image (the render label of a pixel is the index of the body it
shows, `station.camera.BodyLabel`) gives each pixel's object, and the object's kind its class
(`rgb2dmp.learned.segmenter.class_of_kind`): the table, both robots and anything else are
background.

``--scenes look``: each scene is a grasp episode (`RenderLookSamples`: a ground-truth grasp,
`look_policy`) and its samples are the images of the look after a held grasp, the lifted hand
holding what it grasped, in ``DIR/<split>/look_<seed>_<1|2>/``; what the segmenter must read
in the shipped policy's look, which the home scenes never show. An episode whose grasp held
nothing leaves a hidden ``.look_<seed>_none`` file instead.

``--clutter`` and ``--shapes`` choose the scenes' clutter and shape set
(`rgb2dmp.diagrams.grasp.task.add_scene_arguments`), recorded in each ``sample.json``; a folder's
samples are resumed only with the clutter and shapes they were rendered with (a record without
them is of the sparse clutter's seen shapes).

The scenes run in ``--workers`` spawned processes, each replaced after ``--tasks-per-worker``
scenes (every built station keeps memory Python cannot free). Resumable: a scene whose folder
holds a complete sample (or a look scene's marker) is skipped (a sample is written into a
hidden folder, then renamed).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from rgb2dmp.diagrams.episodes.seeds import SEGMENTATION_SEEDS
from rgb2dmp.diagrams.episodes.worker_pool import worker_results
from rgb2dmp.diagrams.grasp.task import (
    GraspSpec,
    RunGraspSpec,
    add_scene_arguments,
    check_scene_options,
    episode_target_kind,
)
from rgb2dmp.diagrams.station.camera import BodyLabel
from rgb2dmp.diagrams.station.scenario import load_scenario
from rgb2dmp.diagrams.station.station import MakeStation
from rgb2dmp.diagrams.station.viewpoint import VIEWPOINTS, build_at_viewpoint
from rgb2dmp.learned.segmentation_dataset import (
    SAMPLE_FILE,
    is_complete_sample,
    write_segmentation_sample,
)
from rgb2dmp.learned.segmenter import CLASSES, class_of_kind
from rgb2dmp.system.errors import InputError

__all__ = [
    "look_policy",
    "look_sample_dir",
    "RenderLookSamples",
    "RenderSegmentationSample",
    "SCENES",
    "sample_dir",
    "write_scene_sample",
    "add_arguments",
    "main",
]

SCENES = ("home", "look")
"""What the samples show (``--scenes``; see the module docstring)."""


def sample_dir(out: Path, split: str, seed: int) -> Path:
    """The folder of scene `seed`'s sample."""
    return Path(out) / split / f"scene_{seed:06d}"


def _LabelledSample(info, rgb, label, extra: dict):
    """The sample of one camera image of a station (its StationInfo `info`): (rgb, class mask,
    object mask, record) from the colour image (H, W, 3) and Drake's label image (H, W) as in
    RenderSegmentationSample; `extra` goes into the record after ``seed``."""
    rgb = np.array(rgb, dtype=np.uint8)
    label = np.asarray(label).astype(np.int64)
    plant, scene = info.plant, info.scene
    # Lookup tables from a label (body index; negative labels: nothing there) to the
    # pixel's class and object.
    size = max(plant.num_bodies(), int(label.max()) + 1)
    to_class, to_object = np.zeros(size, np.uint8), np.zeros(size, np.uint8)
    objects = []
    for k, item in enumerate(scene.objects):
        value = BodyLabel(plant, plant.GetBodyByName(item.name, info.scene_instance))
        to_class[value], to_object[value] = class_of_kind(item.kind), k + 1
        objects.append({"name": item.name, "kind": item.kind, "class": class_of_kind(item.kind)})
    seen = label >= 0
    mask, object_mask = np.zeros(label.shape, np.uint8), np.zeros(label.shape, np.uint8)
    mask[seen], object_mask[seen] = to_class[label[seen]], to_object[label[seen]]
    counts = np.bincount(object_mask.ravel(), minlength=len(objects) + 1)
    for k, entry in enumerate(objects):
        entry["pixels"] = int(counts[k + 1])
    robot = [
        BodyLabel(plant, plant.get_body(b))
        for instance in (info.tool_arm, info.tool_gripper)
        for b in plant.GetBodyIndices(instance)
    ]
    record = {
        "seed": int(info.scenario.scene_seed),
        **extra,
        "kinds_present": sorted({o["kind"] for o in objects if o["pixels"]}),
        "objects": objects,
        "target": {"name": scene.target_name, "kind": scene.target_kind},
        "classes": list(CLASSES),
        "image_size_hw": list(rgb.shape[:2]),
        "camera": {
            "fx": info.camera_info.focal_x(),
            "fy": info.camera_info.focal_y(),
            "cx": info.camera_info.center_x(),
            "cy": info.camera_info.center_y(),
            "X_WC": info.X_WC.GetAsMatrix4().tolist(),
        },
        "robot_pixels": int(np.isin(label, robot).sum()),
    }
    return rgb, mask, object_mask, record


def RenderSegmentationSample(
    seed: int, viewpoint: str = "random", clutter: str = "sparse", shapes: str = "seen"
):
    """Renders clutter scene `seed` and labels its pixels.

    Args:
        seed: the scene seed.
        viewpoint: "random" (the scene's random viewpoint) or "default".
        clutter, shapes: the scene's clutter and shape set (`scene.ClutterSceneConfig`).

    Returns:
        (rgb (480, 640, 3), mask (480, 640) class indices, objects (480, 640): 0 or k + 1 for
        the k-th entry of the record's ``objects``, the record of ``sample.json`` less
        ``split``), all arrays uint8.
    """

    check_scene_options(clutter, shapes)
    overrides = (
        f"{{scene_seed: {int(seed)}, scene_config: {{clutter: {clutter}, shapes: {shapes}}}}}"
    )

    def Build(config):
        scenario = load_scenario("clutter", overrides=overrides)
        scenario.viewpoint = config
        return MakeStation(scenario)

    station, used = build_at_viewpoint(seed, viewpoint, Build)
    info, diagram = station.info, station.diagram
    context = station.CreateContext()
    color = diagram.GetOutputPort(f"{info.scenario.camera.name}.rgb_image").Eval(context)
    label = diagram.GetOutputPort(f"{info.scenario.camera.name}.label_image").Eval(context)
    extra = {"viewpoint": used, "clutter": clutter, "shapes": shapes}
    return _LabelledSample(info, color.data[:, :, :3], label.data[:, :, 0], extra)


def look_policy(seed: int) -> str:
    """The ground-truth grasp policy of look scene `seed`: the demonstrator and `straight` in
    turn by ``seed // 4`` (so that each takes every target kind, ``seed % 4``)."""
    return ("demonstrator", "straight")[(int(seed) // 4) % 2]


def RenderLookSamples(seed: int, clutter: str = "sparse", shapes: str = "seen"):
    """The look's images of a grasp episode on clutter scene `seed` (of `clutter` and `shapes`)
    and their labels.

    The episode is `rgb2dmp.diagrams.grasp.task.RunGraspSpec` with `look_policy(seed)`, the
    target kind TARGET_KINDS[seed % 4], from the episode's own viewpoint: after a held first
    grasp the robot looks (the lifted hand, then the hand carried back), and each image is
    labelled as RenderSegmentationSample's are (the held object keeps its kind's class; the
    robot is background).

    Returns:
        A list (empty when no grasp held anything) of (rgb, mask, objects, record) as
        RenderSegmentationSample returns, the record with ``viewpoint`` "episode",
        ``look_image`` (1 or 2) and ``grasp_policy``.
    """
    policy = look_policy(seed)
    spec = GraspSpec(int(seed), episode_target_kind(seed, None), clutter=clutter, shapes=shapes)
    samples = []

    def Watch(grasp, root):
        diagram = grasp.diagram
        extra = {"viewpoint": "episode", "clutter": clutter, "shapes": shapes}
        extra.update(look_image=len(samples) + 1, grasp_policy=policy)
        samples.append(
            _LabelledSample(
                grasp.station.info,
                diagram.GetOutputPort("camera.rgb_image").Eval(root).data[:, :, :3],
                diagram.GetOutputPort("camera.label_image").Eval(root).data[:, :, 0],
                extra,
            )
        )

    RunGraspSpec(policy, spec, watch_look=Watch)
    return samples


def look_sample_dir(out: Path, split: str, seed: int, image: int) -> Path:
    """The folder of look scene `seed`'s sample of look image `image` (1 or 2)."""
    return Path(out) / split / f"look_{seed:06d}_{image}"


def _no_look_marker(out: Path, split: str, seed: int) -> Path:
    """The hidden file that says look scene `seed`'s episode held nothing (no images)."""
    return Path(out) / split / f".look_{seed:06d}_none"


def _look_done(out: Path, split: str, seed: int) -> bool:
    return is_complete_sample(look_sample_dir(out, split, seed, 1)) or (
        _no_look_marker(out, split, seed).is_file()
    )


def write_scene_sample(job: dict) -> dict:
    """Renders and writes one scene's samples; runs in a worker process.

    Args:
        job: {"seed", "split", "out", "scenes" ("home" or "look"), "viewpoint"} and
            optionally "clutter" and "shapes" (default "sparse", "seen").

    Returns:
        {"seed", "wall_time" (s), "kinds_present", "samples" (the number written)}.
    """
    start = time.perf_counter()
    split, out, seed = job["split"], job["out"], job["seed"]
    clutter, shapes = job.get("clutter", "sparse"), job.get("shapes", "seen")
    if job["scenes"] == "home":
        rgb, mask, objects, record = RenderSegmentationSample(
            seed, job["viewpoint"], clutter, shapes
        )
        samples = [(sample_dir(out, split, seed), rgb, mask, objects, record)]
    else:
        samples = [
            (look_sample_dir(out, split, seed, record["look_image"]), rgb, mask, objects, record)
            for rgb, mask, objects, record in RenderLookSamples(seed, clutter, shapes)
        ]
    for folder, rgb, mask, objects, record in samples:
        write_segmentation_sample(folder, rgb, mask, objects, {"split": split, **record})
    if not samples:
        _no_look_marker(out, split, seed).write_text("the grasp held nothing: no look\n")
    return {
        "seed": seed,
        "wall_time": time.perf_counter() - start,
        "kinds_present": sorted({k for *_, r in samples for k in r["kinds_present"]}),
        "samples": len(samples),
    }


def _check_resumed_scenes(out, split: str, done, look: bool, clutter: str, shapes: str) -> None:
    """Refuses a run over complete samples of another clutter or shape set (a record without
    them is of the sparse clutter's seen shapes).

    Raises:
        InputError: naming the first such sample.
    """
    for seed in done:
        folder = look_sample_dir(out, split, seed, 1) if look else sample_dir(out, split, seed)
        if not (folder / SAMPLE_FILE).is_file():  # a look scene that held nothing
            continue
        record = json.loads((folder / SAMPLE_FILE).read_text(encoding="utf-8"))
        theirs = (record.get("clutter", "sparse"), record.get("shapes", "seen"))
        if theirs != (clutter, shapes):
            raise InputError(
                f"--out {out}: {folder.name} was rendered with --clutter {theirs[0]} --shapes "
                f"{theirs[1]}, not --clutter {clutter} --shapes {shapes}; give another folder"
            )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--split", required=True, choices=tuple(SEGMENTATION_SEEDS), help="the split to render"
    )
    parser.add_argument("--n", type=int, required=True, help="number of scenes")
    parser.add_argument(
        "--seed", type=int, default=None, help="first scene seed (default: the split's first)"
    )
    parser.add_argument("--out", type=Path, required=True, help="data set folder")
    parser.add_argument(
        "--scenes",
        default="home",
        choices=SCENES,
        help="home: the arms at their start posture; look: the look's images of a grasp "
        "episode (default: home)",
    )
    parser.add_argument(
        "--viewpoint",
        default=None,
        choices=VIEWPOINTS,
        help="home scenes: each scene's random camera viewpoint, or the default one (default: "
        "random); look scenes are seen from the episode's (default) viewpoint",
    )
    add_scene_arguments(parser)
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument(
        "--tasks-per-worker",
        type=int,
        default=40,
        help="scenes a worker renders before it is replaced (bounds its memory)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no tqdm progress bar")


def main(args: argparse.Namespace) -> int:
    allowed = SEGMENTATION_SEEDS[args.split]
    for name in ("n", "workers", "tasks_per_worker"):
        if getattr(args, name) < 1:
            raise InputError(f"--{name.replace('_', '-')} must be >= 1; got {getattr(args, name)}")
    first = allowed.start if args.seed is None else int(args.seed)
    seeds = range(first, first + args.n)
    if seeds.start < allowed.start or seeds.stop > allowed.stop:
        raise InputError(
            f"--seed {first} --n {args.n}: the scenes [{seeds.start}, {seeds.stop}) must lie in "
            f"the {args.split} split's seeds [{allowed.start}, {allowed.stop}) "
            "(diagrams/episodes/seeds.py SEGMENTATION_SEEDS)"
        )
    look = args.scenes == "look"
    if look and args.viewpoint is not None:
        raise InputError(
            f"--viewpoint {args.viewpoint}: look scenes are seen from the grasp episode's own "
            "viewpoint; leave --viewpoint out with --scenes look"
        )
    viewpoint = args.viewpoint or "random"
    clutter, shapes = getattr(args, "clutter", "sparse"), getattr(args, "shapes", "seen")
    check_scene_options(clutter, shapes)

    def Done(seed: int) -> bool:
        if look:
            return _look_done(args.out, args.split, seed)
        return is_complete_sample(sample_dir(args.out, args.split, seed))

    done = [s for s in seeds if Done(s)]
    _check_resumed_scenes(args.out, args.split, done, look, clutter, shapes)
    (Path(args.out) / args.split).mkdir(parents=True, exist_ok=True)
    jobs = [
        {
            "seed": s,
            "split": args.split,
            "out": str(args.out),
            "scenes": args.scenes,
            "viewpoint": viewpoint,
            "clutter": clutter,
            "shapes": shapes,
        }
        for s in seeds
        if s not in done
    ]
    print(
        f"generate-segmentation: {args.split} scenes [{seeds.start}, {seeds.stop}) in "
        f"{args.out}; {len(seeds) - len(jobs)} already complete, {len(jobs)} to render with "
        f"{args.workers} worker(s)",
        flush=True,
    )
    if not jobs:
        return 0
    start = time.perf_counter()
    bar = tqdm(total=len(jobs), unit="scene", file=sys.stderr, disable=args.no_progress)
    render_times, written = [], 0
    try:
        with worker_results(
            write_scene_sample, jobs, args.workers, args.tasks_per_worker
        ) as records:
            for record in records:
                render_times.append(record["wall_time"])
                written += record["samples"]
                bar.update(1)
    finally:
        bar.close()
    wall = time.perf_counter() - start
    print(
        f"generate-segmentation: {len(jobs)} scenes, {written} samples in {wall:.0f} s "
        f"({wall / len(jobs):.2f} s per scene, {np.mean(render_times):.2f} s per scene in a "
        "worker)",
        flush=True,
    )
    return 0
