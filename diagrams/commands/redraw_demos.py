"""Redraw a demo set's paths for another first-side rule, from each demo's ground truth.

A simulated demo records its scene seed, the camera's pose and intrinsics, the tool's plane and
the sweep it executed (`meta`, see `rgb2dmp.diagrams.unveil.demonstrator`). The sweep's path is a
function of those alone (`propose_sweep`), so a demo set can be redrawn for a demonstrator with
another first-side rule without simulating again. With ``--first-side RULE`` each sample's side
is the one `preferred_side` picks by that rule in its scene and camera (the default scenario's
tool arm): a sample already on that side is copied as it is (its executed sweep), one on the
other side gets the rule side's nominal sweep. Before redrawing, the recorded sweep is redrawn
too and must reproduce the recorded path (within `MAX_REPRODUCTION_PX`); otherwise the scene or
the camera cannot be rebuilt from the meta, and the command fails naming the sample. With rule
"neighbours" every sample's meta also records `neighbour_balance` (`neighbour_hinge_balance`: how
many more of the other leaves hinge near the stem on image right than on left), the label
`rgb2dmp train-side` learns from the image.

The redrawn paths are labels of the new demonstrator's first sweep, not executed: their success
is not measured (`meta.redrawn.executed` is false; `tries`, `visible_stem_fraction` and the
other fields of the meta still describe the recorded demo). The closed-loop success of a
network trained on them is what `rgb2dmp episodes` measures.

Usage: rgb2dmp redraw-demos --data data/unveil_sim_camera --out data/unveil_sim_neighbours
       --first-side neighbours [--workers 2]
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
from pydrake.math import RigidTransform
from tqdm import tqdm

from rgb2dmp.diagrams.station.scenario import load_scenario
from rgb2dmp.diagrams.unveil.demonstrator import (
    FIRST_SIDE_RULES,
    SweepParams,
    neighbour_hinge_balance,
    nominal_sweep,
    preferred_side,
    propose_sweep,
)
from rgb2dmp.diagrams.unveil.vine_config import VINES, VineSceneConfig
from rgb2dmp.diagrams.unveil.vines import make_unveil_scene
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import resample_path
from rgb2dmp.system.sample_sets import SPLITS, list_samples
from rgb2dmp.system.samples import load_sample, write_sample

MAX_REPRODUCTION_PX = 1.0
"""Largest pixel distance allowed between a recorded path and its redrawing from the meta."""

_META_KEYS = ("sweep", "scene_seed", "camera", "tool_plane_p_WP")
"""The meta fields a redrawing reads."""


def _check_meta(meta: dict, sample: str) -> None:
    for key in _META_KEYS:
        if key not in meta:
            raise InputError(f"{sample}: meta has no {key!r}; not a simulated unveil demo")


def redraw_paths(meta: dict, sweeps: list, sample: str = "sample") -> list[np.ndarray]:
    """The paths (pixels, shape (100, 2) each) of `sweeps` (SweepParams) in the scene and
    camera of a demo's meta.

    Raises:
        InputError: the meta lacks a field the scene or the camera needs (naming it).
    """
    _check_meta(meta, sample)
    camera = meta["camera"]
    intrinsics = tuple(float(camera[k]) for k in ("fx", "fy", "cx", "cy"))
    scene, X_WC = _scene_and_camera(meta)
    plane_point = meta["tool_plane_p_WP"]
    return [propose_sweep(scene, X_WC, intrinsics, plane_point, p)[0] for p in sweeps]


@functools.cache
def _default_tool_base() -> tuple[float, float, float]:
    """The default unveil scenario's tool arm base (world, m), loaded once per process."""
    X_WB = load_scenario("unveil").tool_arm.X_WB.GetDeterministicValue()
    return tuple(float(v) for v in X_WB.translation())


def _vine(meta: dict) -> str:
    """The demo's vine (`VineSceneConfig.vine`); "sparse" for demos older than the mock-up."""
    vine = meta.get("vine", "sparse")
    if vine not in VINES:
        raise InputError(f"meta vine {vine!r} is not one of {list(VINES)}")
    return vine


def _scene_and_camera(meta: dict):
    X_WC = RigidTransform(np.asarray(meta["camera"]["X_WC"], dtype=float))
    scene = make_unveil_scene(int(meta["scene_seed"]), VineSceneConfig(vine=_vine(meta)))
    return scene, X_WC


def rule_side(meta: dict, rule: str) -> int:
    """The side (+1: image right) `preferred_side` picks by `rule` in a demo's scene and camera,
    with the default unveil scenario's tool arm."""
    scene, X_WC = _scene_and_camera(meta)
    return preferred_side(scene, X_WC, np.array(_default_tool_base()), rule)


def recorded_balance(meta: dict) -> int:
    """`neighbour_hinge_balance` in a demo's scene and camera."""
    return neighbour_hinge_balance(*_scene_and_camera(meta))


def redraw_sample(job: dict) -> dict:
    """Redraws one sample into its output folder; runs in a worker process.

    Args:
        job: {"sample_dir", "out_dir", "source", "first_side" (a rule of FIRST_SIDE_RULES)}.

    Returns:
        {"sample", "side", "new_side", "reproduction_px", "moved_px"}: the recorded path's
        reproduction error and the largest distance between the old and the new path (pixels).

    Raises:
        InputError: a meta without the fields, or whose recorded path it does not reproduce.
    """
    sample_dir = Path(job["sample_dir"])
    sample = load_sample(sample_dir)
    meta = dict(sample.meta)
    name = str(sample_dir)
    _check_meta(meta, name)
    old = SweepParams(**meta["sweep"])  # propose_sweep validates it
    rule = job["first_side"]
    side = rule_side(meta, rule)
    if rule == "neighbours":
        meta["neighbour_balance"] = recorded_balance(meta)
    if side == old.side:
        shutil.copytree(sample_dir, job["out_dir"])
        if rule == "neighbours":  # the same sample, its meta with the balance
            demo_file = Path(job["out_dir"]) / "demo.json"
            demo = json.loads(demo_file.read_text(encoding="utf-8"))
            demo["meta"] = meta
            demo_file.write_text(json.dumps(demo, indent=1, allow_nan=False), encoding="utf-8")
        return {"sample": name, "side": old.side, "new_side": side}
    new = nominal_sweep(side, _vine(meta))
    recorded = resample_path(sample.path_px, 100)
    reproduced, path_px = redraw_paths(meta, [old, new], name)
    error = float(np.max(np.linalg.norm(reproduced - recorded, axis=1)))
    if error > MAX_REPRODUCTION_PX:
        raise InputError(
            f"{name}: the recorded sweep redrawn from the meta is {error:.2f} px off the "
            f"recorded path (at most {MAX_REPRODUCTION_PX}); the scene or camera differ"
        )
    meta["sweep"] = dataclasses.asdict(new)
    meta["redrawn"] = {
        "source": job["source"],
        "sweep_before": dataclasses.asdict(old),
        "executed": False,
        "first_side": rule,
    }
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
    parser.add_argument(
        "--first-side",
        choices=FIRST_SIDE_RULES,
        required=True,
        help="each sample's side by this rule of the demonstrator (preferred_side)",
    )
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")


def main(args: argparse.Namespace) -> int:
    if args.workers < 1:
        raise InputError(f"--workers must be >= 1; got {args.workers}")
    if args.first_side not in FIRST_SIDE_RULES:
        raise InputError(f"--first-side must be one of {FIRST_SIDE_RULES}; got {args.first_side!r}")
    data, out = Path(args.data), Path(args.out)
    if not data.is_dir():
        raise InputError(f"--data {data} is not a folder")
    if out.exists():
        raise InputError(f"--out {out} exists; redraw into a new folder")
    jobs = [
        {
            "sample_dir": str(sample_dir),
            "out_dir": str(out / split / sample_dir.name),
            "source": str(data / split / sample_dir.name),
            "first_side": args.first_side,
        }
        for split in SPLITS
        if (data / split).is_dir()
        for sample_dir in list_samples(data, split)
    ]
    if not jobs:
        raise InputError(f"--data {data} has no samples in {SPLITS}")
    print(
        f"redraw-demos: {len(jobs)} samples of {data} -> {out}, first side {args.first_side}",
        flush=True,
    )
    start = time.perf_counter()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    records = []
    with multiprocessing.get_context("spawn").Pool(min(args.workers, len(jobs))) as pool:
        for record in tqdm(
            pool.imap_unordered(redraw_sample, jobs), total=len(jobs), unit="demo", file=sys.stderr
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
