"""``rgb2dmp generate-segmentation``: segmentation samples rendered from clutter scenes.

    rgb2dmp generate-segmentation --split train|dev|test --n N [--seed S] --out DIR
        [--viewpoint random|default] [--workers W]

Scene seed S + i (0 <= i < N; S defaults to the start of the split's range) goes to
``DIR/<split>/scene_<seed>/`` (`rgb2dmp.learned.segmentation_dataset` format); the seeds must lie
in the split's range of `rgb2dmp.diagrams.seeds.SEGMENTATION_SEEDS`, so the splits never share a
scene. Each scene is the station of ``LoadScenario("clutter")`` at that seed, seen from the
scene's random viewpoint (`rgb2dmp.diagrams.viewpoints.RandomViewpoint`, redrawn where the
camera arm cannot reach it) or the default one, with both arms at the station's start posture
(the tool arm's home). The camera's colour image is the sample's image; its label image (the
render label of a pixel is the index of the body it shows, `station.BodyLabel`) gives each
pixel's object, and the object's kind its class (`rgb2dmp.learned.segmenter.class_of_kind`):
the table, both robots and anything else are background.

The scenes run in ``--workers`` spawned processes, each replaced after ``--tasks-per-worker``
scenes (every built station keeps memory Python cannot free). Resumable: a scene whose folder
holds a complete sample is skipped (a sample is written into a hidden folder, then renamed).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from rgb2dmp.diagrams.worker_pool import WorkerResults
from rgb2dmp.system.errors import InputError

__all__ = ["RenderSegmentationSample", "SampleDir", "WriteSceneSample", "add_arguments", "main"]


def SampleDir(out: Path, split: str, seed: int) -> Path:
    """The folder of scene `seed`'s sample."""
    return Path(out) / split / f"scene_{seed:06d}"


def RenderSegmentationSample(seed: int, viewpoint: str = "random"):
    """Renders clutter scene `seed` and labels its pixels.

    Args:
        seed: the scene seed.
        viewpoint: "random" (the scene's random viewpoint) or "default".

    Returns:
        (rgb (480, 640, 3), mask (480, 640) class indices, objects (480, 640): 0 or k + 1 for
        the k-th entry of the record's ``objects``, the record of ``sample.json`` less
        ``split``), all arrays uint8.
    """
    import rgb2dmp.learned  # noqa: F401 (torch before VTK renders; DEVELOPERS.md)
    from rgb2dmp.diagrams.scenario import LoadScenario
    from rgb2dmp.diagrams.station import BodyLabel, MakeStation
    from rgb2dmp.diagrams.viewpoints import BuildAtViewpoint
    from rgb2dmp.learned.segmenter import CLASSES, class_of_kind

    def Build(config):
        scenario = LoadScenario("clutter", overrides=f"{{scene_seed: {int(seed)}}}")
        scenario.viewpoint = config
        return MakeStation(scenario)

    station, used = BuildAtViewpoint(seed, viewpoint, Build)
    info, diagram = station.info, station.diagram
    context = station.CreateContext()
    color = diagram.GetOutputPort(f"{info.scenario.camera.name}.rgb_image").Eval(context)
    label = diagram.GetOutputPort(f"{info.scenario.camera.name}.label_image").Eval(context)
    rgb = np.array(color.data[:, :, :3], dtype=np.uint8)
    label = np.asarray(label.data[:, :, 0]).astype(np.int64)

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
        "seed": int(seed),
        "kinds_present": sorted({o["kind"] for o in objects if o["pixels"]}),
        "objects": objects,
        "target": {"name": scene.target_name, "kind": scene.target_kind},
        "classes": list(CLASSES),
        "image_size_hw": list(rgb.shape[:2]),
        "viewpoint": used,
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


def WriteSceneSample(job: dict) -> dict:
    """Renders and writes one scene's sample; runs in a worker process.

    Args:
        job: {"seed", "split", "out", "viewpoint"}.

    Returns:
        {"seed", "wall_time" (s), "kinds_present"}.
    """
    from rgb2dmp.learned.segmentation_dataset import write_segmentation_sample

    start = time.perf_counter()
    rgb, mask, objects, record = RenderSegmentationSample(job["seed"], job["viewpoint"])
    record = {"split": job["split"], **record}
    write_segmentation_sample(
        SampleDir(job["out"], job["split"], job["seed"]), rgb, mask, objects, record
    )
    return {
        "seed": job["seed"],
        "wall_time": time.perf_counter() - start,
        "kinds_present": record["kinds_present"],
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from rgb2dmp.diagrams.seeds import SEGMENTATION_SEEDS
    from rgb2dmp.diagrams.viewpoints import VIEWPOINTS

    parser.add_argument(
        "--split", required=True, choices=tuple(SEGMENTATION_SEEDS), help="the split to render"
    )
    parser.add_argument("--n", type=int, required=True, help="number of scenes")
    parser.add_argument(
        "--seed", type=int, default=None, help="first scene seed (default: the split's first)"
    )
    parser.add_argument("--out", type=Path, required=True, help="data set folder")
    parser.add_argument(
        "--viewpoint",
        default="random",
        choices=VIEWPOINTS,
        help="each scene's random camera viewpoint, or the default one (default: random)",
    )
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument(
        "--tasks-per-worker",
        type=int,
        default=40,
        help="scenes a worker renders before it is replaced (bounds its memory)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no tqdm progress bar")


def main(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rgb2dmp.diagrams.seeds import SEGMENTATION_SEEDS
    from rgb2dmp.learned.segmentation_dataset import is_complete_sample

    allowed = SEGMENTATION_SEEDS[args.split]
    for name in ("n", "workers", "tasks_per_worker"):
        if getattr(args, name) < 1:
            raise InputError(f"--{name.replace('_', '-')} must be >= 1; got {getattr(args, name)}")
    first = allowed.start if args.seed is None else int(args.seed)
    seeds = range(first, first + args.n)
    if seeds.start < allowed.start or seeds.stop > allowed.stop:
        raise InputError(
            f"--seed {first} --n {args.n}: the scenes [{seeds.start}, {seeds.stop}) must lie in "
            f"the {args.split} split's seeds [{allowed.start}, {allowed.stop}) (diagrams/seeds.py "
            "SEGMENTATION_SEEDS)"
        )
    (Path(args.out) / args.split).mkdir(parents=True, exist_ok=True)
    jobs = [
        {"seed": s, "split": args.split, "out": str(args.out), "viewpoint": args.viewpoint}
        for s in seeds
        if not is_complete_sample(SampleDir(args.out, args.split, s))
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
    render_times = []
    try:
        with WorkerResults(WriteSceneSample, jobs, args.workers, args.tasks_per_worker) as records:
            for record in records:
                render_times.append(record["wall_time"])
                bar.update(1)
    finally:
        bar.close()
    wall = time.perf_counter() - start
    print(
        f"generate-segmentation: {len(jobs)} scenes in {wall:.0f} s ({wall / len(jobs):.2f} s "
        f"per scene, {np.mean(render_times):.2f} s per scene in a worker)",
        flush=True,
    )
    return 0
