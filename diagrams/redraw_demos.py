"""Redraw a demo set's paths with other sweep parameters, from each demo's ground truth.

A simulated demo records its scene seed, the camera's pose and intrinsics, the tool's plane and
the sweep it executed (`meta`, see `rgb2dmp.diagrams.demonstrator`). The sweep's path is a
function of those alone (`ProposeSweep`), so a demo set can be redrawn for a demonstrator with
other nominal parameters without simulating again: each sample keeps its image and its side and
gets the nominal sweep of that side with the given parameters. Before redrawing, the recorded
sweep is redrawn too and must reproduce the recorded path (within `MAX_REPRODUCTION_PX`);
otherwise the scene or the camera cannot be rebuilt from the meta, and the command fails naming
the sample.

With `--first-side RULE` each sample's side is the one `PreferredSide` picks by that rule in its
scene and camera (the default scenario's tool arm): a sample already on that side is copied as
it is (its executed sweep, when no parameter is changed), one on the other side gets the rule
side's nominal sweep. With rule "neighbours" every sample's meta also records
`neighbour_balance` (`NeighbourHingeBalance`: how many more of the other leaves hinge near the
stem on image right than on left), the label `rgb2dmp train-side` learns from the image.

The redrawn paths are labels of the new demonstrator's first sweep, not executed: their success
is not measured (`meta.redrawn.executed` is false; `tries`, `visible_stem_fraction` and the
other fields of the meta still describe the recorded demo). The closed-loop success of a
network trained on them is what `rgb2dmp episodes` measures.

Usage: rgb2dmp redraw-demos --data data/unveil_sim_camera --out data/unveil_sim_camera_rr13
       [--radius-ratio 1.3 ...] [--first-side neighbours] [--workers 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import multiprocessing
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from rgb2dmp.diagrams.demonstrator import (
    FIRST_SIDE_RULES,
    SWEEP_CHANGE_FIELDS,
    NominalSweep,
    SweepParams,
)
from rgb2dmp.diagrams.generate_demos import SPLITS

MAX_REPRODUCTION_PX = 1.0
"""Largest pixel distance allowed between a recorded path and its redrawing from the meta."""


def RedrawPaths(meta: dict, sweeps: list, sample: str = "sample") -> list[np.ndarray]:
    """The paths (pixels, shape (100, 2) each) of `sweeps` (SweepParams) in the scene and
    camera of a demo's meta.

    Raises:
        ValueError: the meta lacks a field the scene or the camera needs (naming it).
    """
    from pydrake.math import RigidTransform

    from rgb2dmp.diagrams.demonstrator import ProposeSweep
    from rgb2dmp.diagrams.vine_scene import MakeVineScene

    for key in ("scene_seed", "camera", "tool_plane_p_WP"):
        if key not in meta:
            raise ValueError(f"{sample}: meta has no {key!r}; not a simulated unveil demo")
    camera = meta["camera"]
    intrinsics = tuple(float(camera[k]) for k in ("fx", "fy", "cx", "cy"))
    X_WC = RigidTransform(np.asarray(camera["X_WC"], dtype=float))
    scene = MakeVineScene(int(meta["scene_seed"]))
    plane_point = meta["tool_plane_p_WP"]
    return [ProposeSweep(scene, X_WC, intrinsics, plane_point, p)[0] for p in sweeps]


@functools.cache
def _DefaultToolBase() -> tuple[float, float, float]:
    """The default unveil scenario's tool arm base (world, m), loaded once per process."""
    from rgb2dmp.diagrams.scenario import LoadScenario

    X_WB = LoadScenario("unveil").tool_arm.X_WB.GetDeterministicValue()
    return tuple(float(v) for v in X_WB.translation())


def _SceneAndCamera(meta: dict):
    from pydrake.math import RigidTransform

    from rgb2dmp.diagrams.vine_scene import MakeVineScene

    X_WC = RigidTransform(np.asarray(meta["camera"]["X_WC"], dtype=float))
    return MakeVineScene(int(meta["scene_seed"])), X_WC


def RuleSide(meta: dict, rule: str) -> int:
    """The side (+1: image right) `PreferredSide` picks by `rule` in a demo's scene and camera,
    with the default unveil scenario's tool arm."""
    from rgb2dmp.diagrams.demonstrator import PreferredSide

    scene, X_WC = _SceneAndCamera(meta)
    return PreferredSide(scene, X_WC, np.array(_DefaultToolBase()), rule)


def RecordedBalance(meta: dict) -> int:
    """`NeighbourHingeBalance` in a demo's scene and camera."""
    from rgb2dmp.diagrams.demonstrator import NeighbourHingeBalance

    return NeighbourHingeBalance(*_SceneAndCamera(meta))


def RedrawSample(job: dict) -> dict:
    """Redraws one sample into its output folder; runs in a worker process.

    Args:
        job: {"sample_dir", "out_dir", "changes" (SweepParams fields to set), "source",
            "first_side" (a rule of FIRST_SIDE_RULES, or None to keep each sample's side)}.

    Returns:
        {"sample", "side", "new_side", "reproduction_px", "moved_px"}: the recorded path's
        reproduction error and the largest distance between the old and the new path (pixels).

    Raises:
        ValueError: the recorded path is not reproduced from the meta.
    """
    from rgb2dmp.learned.dataset import load_sample, resample_path, write_sample

    sample_dir = Path(job["sample_dir"])
    sample = load_sample(sample_dir)
    meta = dict(sample.meta)
    name = str(sample_dir)
    if "sweep" not in meta:
        raise ValueError(f"{name}: meta has no 'sweep'; not a simulated unveil demo")
    old = SweepParams(**meta["sweep"])  # ProposeSweep validates it
    rule = job.get("first_side")
    side = old.side if rule is None else RuleSide(meta, rule)
    if rule == "neighbours":
        meta["neighbour_balance"] = RecordedBalance(meta)
    if rule is not None and side == old.side and not job["changes"]:
        shutil.copytree(sample_dir, job["out_dir"])
        if rule == "neighbours":  # the same sample, its meta with the balance
            demo_file = Path(job["out_dir"]) / "demo.json"
            demo = json.loads(demo_file.read_text(encoding="utf-8"))
            demo["meta"] = meta
            demo_file.write_text(json.dumps(demo, indent=1, allow_nan=False), encoding="utf-8")
        return {"sample": name, "side": old.side, "new_side": side}
    new = NominalSweep(side, **job["changes"])
    recorded = resample_path(sample.path_px, 100)
    reproduced, path_px = RedrawPaths(meta, [old, new], name)
    error = float(np.max(np.linalg.norm(reproduced - recorded, axis=1)))
    if error > MAX_REPRODUCTION_PX:
        raise ValueError(
            f"{name}: the recorded sweep redrawn from the meta is {error:.2f} px off the "
            f"recorded path (at most {MAX_REPRODUCTION_PX}); the scene or camera differ"
        )
    meta["sweep"] = dataclasses.asdict(new)
    meta["redrawn"] = {
        "source": job["source"],
        "sweep_before": dataclasses.asdict(old),
        "executed": False,
    }
    if rule is not None:
        meta["redrawn"]["first_side"] = rule
    write_sample(
        Path(job["out_dir"]),
        sample.image,
        path_px,
        sample.weights.shape[1],
        meta,
        scene=sample.scene,
        kernel_width_factor=sample.kernel_width_factor,
    )
    return {
        "sample": name,
        "side": int(old.side),
        "new_side": int(side),
        "reproduction_px": error,
        "moved_px": float(np.max(np.linalg.norm(path_px - recorded, axis=1))),
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", required=True, type=Path, help="simulated unveil demo set")
    parser.add_argument("--out", required=True, type=Path, help="new dataset folder (not there)")
    for field in SWEEP_CHANGE_FIELDS:
        parser.add_argument(
            f"--{field.replace('_', '-')}",
            type=float,
            default=None,
            help=f"the sweep's {field} (default: the demonstrator's nominal)",
        )
    parser.add_argument(
        "--first-side",
        choices=FIRST_SIDE_RULES,
        default=None,
        help="each sample's side by this rule of the demonstrator (default: its own side)",
    )
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")


def main(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rgb2dmp.learned.dataset import list_samples

    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1; got {args.workers}")
    data, out = Path(args.data), Path(args.out)
    if not data.is_dir():
        raise ValueError(f"--data {data} is not a folder")
    if out.exists():
        raise ValueError(f"--out {out} exists; redraw into a new folder")
    changes = {f: getattr(args, f) for f in SWEEP_CHANGE_FIELDS if getattr(args, f) is not None}
    NominalSweep(1, **changes)  # fails early on a bad value
    first_side = args.first_side
    jobs = [
        {
            "sample_dir": str(sample_dir),
            "out_dir": str(out / split / sample_dir.name),
            "changes": changes,
            "source": str(data / split / sample_dir.name),
            "first_side": first_side,
        }
        for split in SPLITS
        if (data / split).is_dir()
        for sample_dir in list_samples(data, split)
    ]
    if not jobs:
        raise ValueError(f"--data {data} has no samples in {SPLITS}")
    print(
        f"redraw-demos: {len(jobs)} samples of {data} -> {out}, sweep {changes}, "
        f"first side {first_side or 'as recorded'}",
        flush=True,
    )
    start = time.perf_counter()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    records = []
    with multiprocessing.get_context("spawn").Pool(min(args.workers, len(jobs))) as pool:
        for record in tqdm(
            pool.imap_unordered(RedrawSample, jobs), total=len(jobs), unit="demo", file=sys.stderr
        ):
            records.append(record)
    redrawn = [r for r in records if "moved_px" in r]
    flipped = sum(r["new_side"] != r["side"] for r in records)
    reproduction = max((r["reproduction_px"] for r in redrawn), default=0.0)
    moved = float(np.median([r["moved_px"] for r in redrawn])) if redrawn else 0.0
    print(
        f"redrew {len(redrawn)} of {len(records)} samples ({flipped} to the other side, "
        f"{len(records) - len(redrawn)} copied) in {time.perf_counter() - start:.0f} s; "
        f"recorded paths reproduced within {reproduction:.2f} px; paths moved by {moved:.1f} px "
        "(median of the largest distance)",
        flush=True,
    )
    return 0
