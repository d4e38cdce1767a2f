"""``rgb2dmp vary-grasp-demos``: scene variants of grasp demonstrations, the paper's manual
augmentation (Section V-B; `rgb2dmp.diagrams.grasp.scene_variants`).

    rgb2dmp vary-grasp-demos --data DEMOS --out DIR --seed S [--min 5] [--max 20]
        [--splits train,dev,test] [--workers W]

Every grasp sample ``DEMOS/<split>/<name>`` serves N variants, N drawn in [--min, --max] from
(S, the sample's scene seed), on its scene rebuilt from the seed with its clutter and shape set
(``meta.clutter``, ``meta.shapes``; a sample without them is of the sparse clutter's seen
shapes); variant k goes to ``DIR/<split>/<name>_v<k:02d>`` with the demo's path, the
variant's image and target mask, and in ``meta`` the demo's meta plus ``variant_of``
("<split>/<name>"), ``variant`` (k), ``variant_seed`` (S) and ``edits``. A variant keeps its
demo's split, so a demo's scene never serves two splits; every split folder of DEMOS is made
in DIR, empty where not varied. Train on both folders (``rgb2dmp train --data DEMOS DIR``).

A demo of a second attempt (``meta.outcome.success_attempt`` 2, ``generate-demos --attempts
2``) is skipped and counted in the summary line: its image is of the scene the first attempt
left, which its seed does not rebuild.

Resumable: a demo whose N variants are all complete is skipped (the rendering is deterministic:
the same seed gives the same variants).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from rgb2dmp.diagrams.episodes.worker_pool import worker_results
from rgb2dmp.diagrams.grasp.scene_variants import RenderVariants
from rgb2dmp.diagrams.grasp.task import check_scene_options
from rgb2dmp.system.arguments import check_at_least
from rgb2dmp.system.atomic_files import check_output_folder
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import GRASP_TASK
from rgb2dmp.system.sample_sets import list_samples
from rgb2dmp.system.samples import is_complete_sample, load_sample, write_sample

__all__ = ["variant_count", "vary_demo", "add_arguments", "main"]


def variant_count(seed: int, scene_seed: int, low: int, high: int) -> int:
    """N of a demo: uniform in [low, high], from (seed, scene_seed)."""
    return int(np.random.default_rng([int(seed), int(scene_seed)]).integers(low, high + 1))


def _of_first_attempt(meta: dict) -> bool:
    """Whether a grasp demo's sample is of its first attempt (``meta.outcome.success_attempt``
    1, or no outcome recorded): its image is then of the scene its seed rebuilds."""
    outcome = meta.get("outcome")
    attempt = outcome.get("success_attempt") if isinstance(outcome, dict) else None
    return attempt in (None, 1)


def _variant_dir(out: Path, split: str, name: str, k: int) -> Path:
    return out / split / f"{name}_v{k:02d}"


def vary_demo(job: dict) -> dict:
    """Renders and writes one demo's variants; runs in a worker process.

    Args:
        job: {"sample_dir", "split", "out", "seed", "n"}.

    Returns:
        {"name", "n", "edits" (total), "wall_time" (s)}.
    """
    start = time.perf_counter()
    demo = load_sample(job["sample_dir"])
    meta = demo.meta
    _, variants = RenderVariants(
        meta["scene_seed"],
        meta["target_kind"],
        demo.path_px,
        job["n"],
        job["seed"],
        clutter=meta.get("clutter", "sparse"),
        shapes=meta.get("shapes", "seen"),
    )
    edits = 0
    for k, variant in enumerate(variants):
        edits += len(variant["edits"])
        write_sample(
            _variant_dir(Path(job["out"]), job["split"], Path(job["sample_dir"]).name, k),
            variant["rgb"],
            demo.path_px,
            demo.weights.shape[1],
            {
                **meta,
                "variant_of": demo.name,
                "variant": k,
                "variant_seed": job["seed"],
                "edits": variant["edits"],
            },
            kernel_width_factor=demo.kernel_width_factor,
            overwrite=True,
            target_mask=variant["target_mask"],
        )
    return {
        "name": demo.name,
        "n": len(variants),
        "edits": edits,
        "wall_time": time.perf_counter() - start,
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", type=Path, required=True, help="grasp demo set folder")
    parser.add_argument("--out", type=Path, required=True, help="folder of the variants")
    parser.add_argument("--seed", type=int, required=True, help="seed of the variants")
    parser.add_argument("--min", type=int, default=5, help="fewest variants a demo (default 5)")
    parser.add_argument("--max", type=int, default=20, help="most variants a demo (default 20)")
    parser.add_argument("--splits", default="train,dev,test", help="splits to vary")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument(
        "--tasks-per-worker",
        type=int,
        default=20,
        help="demos a worker varies before it is replaced (bounds its memory)",
    )


def main(args: argparse.Namespace) -> int:
    check_at_least(args, {"seed": 0, "workers": 1, "tasks_per_worker": 1})
    if not 0 <= args.min <= args.max:
        raise InputError(
            f"--min and --max must satisfy 0 <= min <= max; got {args.min}, {args.max}"
        )
    data, out = Path(args.data), check_output_folder(args.out, "--out")
    if not data.is_dir():
        raise InputError(f"--data {data} is not a folder")
    if data.resolve() == out.resolve():
        raise InputError(f"--out {out} is the demo set itself; give another folder")
    splits = [s for s in args.splits.split(",") if s]
    if not splits:
        raise InputError(f"--splits must name at least one split; got {args.splits!r}")
    jobs, done, skipped, total = [], 0, 0, 0
    for split in splits:
        for sample_dir in list_samples(data, split):
            meta = load_sample(sample_dir).meta
            if meta.get("task") != GRASP_TASK:
                raise InputError(
                    f"{sample_dir} is not a grasp sample (meta.task {meta.get('task')!r})"
                )
            scene_seed = meta.get("scene_seed")
            if isinstance(scene_seed, bool) or not isinstance(scene_seed, int) or scene_seed < 0:
                raise InputError(
                    f"{sample_dir}: meta.scene_seed must be its scene's seed (an integer >= 0) "
                    f"to render the scene's variants; got {scene_seed!r}"
                )
            try:
                check_scene_options(meta.get("clutter", "sparse"), meta.get("shapes", "seen"))
            except InputError as error:
                raise InputError(
                    f"{sample_dir}: meta.clutter and meta.shapes must name its scene ({error})"
                ) from None
            if not _of_first_attempt(meta):
                skipped += 1
                continue
            n = variant_count(args.seed, scene_seed, args.min, args.max)
            total += n
            if all(
                is_complete_sample(_variant_dir(out, split, sample_dir.name, k)) for k in range(n)
            ):
                done += 1
                continue
            jobs.append(
                {
                    "sample_dir": str(sample_dir),
                    "split": split,
                    "out": str(out),
                    "seed": args.seed,
                    "n": n,
                }
            )
    # Made once every sample passed (a refusal makes no folder). The demo set's splits all exist
    # in the output (empty where not varied), so that the two folders pool as one data set
    # (`rgb2dmp train --data DEMOS DIR`).
    for split_dir in sorted(p for p in data.iterdir() if p.is_dir() and not p.name.startswith(".")):
        (out / split_dir.name).mkdir(parents=True, exist_ok=True)
    print(
        f"vary-grasp-demos: {total} variants of {done + len(jobs)} demos ({args.splits}) in {out}; "
        f"{done} demos already complete, {len(jobs)} to vary with {args.workers} worker(s); "
        f"{skipped} demos of a second attempt skipped (their seeds do not rebuild their scenes)",
        flush=True,
    )
    if not jobs:
        return 0
    start = time.perf_counter()
    rendered = 0
    bar = tqdm(total=len(jobs), unit="demo", file=sys.stderr, dynamic_ncols=True)
    try:
        with worker_results(vary_demo, jobs, args.workers, args.tasks_per_worker) as results:
            for record in results:
                rendered += record["n"]
                bar.set_postfix(variants=rendered)
                bar.update(1)
    finally:
        bar.close()
    wall = time.perf_counter() - start
    print(
        f"vary-grasp-demos: {rendered} variants of {len(jobs)} demos in {wall:.0f} s "
        f"({wall / max(rendered, 1):.2f} s per variant)",
        flush=True,
    )
    return 0
