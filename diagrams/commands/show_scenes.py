"""``rgb2dmp show-scenes``: real unveil images beside renders of simulated scenes, one PNG.

The left half of the sheet holds ``--count`` real images of ``--real DIR/--split`` (the first
by folder name, or a seeded choice with ``--pick-seed``), each labelled with its folder; the
right half one render per scene seed of ``--seeds A:B`` at the default viewpoint (the real
set's), each labelled with its seed, vine and, with ``--background-images``, photograph
(`rgb2dmp.diagrams.unveil.scene_sheet`). Below them, and printed, a likeness table: per set
the mean and standard deviation of crude image statistics (leaf-green and near-white
fractions, the green pixels' mean HSV, Canny edge density); ``--stats FILE.json`` also writes
them with every image's values. Existing output files are refused, not replaced.

Usage: rgb2dmp show-scenes --seeds 0:6 [--real DIR] [--split train] [--count 6] [--pick-seed S]
       [--vine sparse|mockup] [--background white|busy|shapes | --background-images DIR]
       --out sheet.png [--stats stats.json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2

from rgb2dmp.diagrams.episodes.seeds import parse_seeds
from rgb2dmp.diagrams.unveil.backgrounds import PHOTO_BACKGROUND, PROCEDURAL_BACKGROUNDS
from rgb2dmp.diagrams.unveil.scene_sheet import (
    MAX_SIDE_IMAGES,
    STAT_DEFINITIONS,
    RenderUnveilScene,
    image_stats,
    likeness_rows,
    real_images,
    scene_sheet,
    set_summary,
)
from rgb2dmp.diagrams.unveil.task import (
    UnveilSpec,
    add_scene_arguments,
    checked_background_images,
    scene_record,
    unveil_scenario,
)
from rgb2dmp.system.arguments import check_at_least
from rgb2dmp.system.atomic_files import check_output_folder, write_atomic, write_text_atomic
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import default_real_data_root


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--real",
        type=Path,
        default=default_real_data_root(),
        help="real dataset directory, holds <split>/<sample>/rgb.png (default: %(default)s)",
    )
    parser.add_argument("--split", default="train", help="real split to show (default train)")
    parser.add_argument("--count", type=int, default=6, help="real images (default 6)")
    parser.add_argument(
        "--pick-seed", type=int, default=None, help="picks the real images (default: first by name)"
    )
    parser.add_argument("--seeds", required=True, help="scene seeds A:B to render (B exclusive)")
    parser.add_argument("--background", default="white", choices=PROCEDURAL_BACKGROUNDS)
    add_scene_arguments(parser)
    parser.add_argument("--out", type=Path, required=True, help="new PNG to write")
    parser.add_argument("--stats", type=Path, default=None, help="new JSON of the statistics")


def _check_new_file(path: Path, flag: str, suffix: str) -> None:
    """Refuses `path` unless it ends in `suffix`, does not exist and its folder can be made."""
    if path.suffix.lower() != suffix:
        raise InputError(f"{flag} {path}: give a path ending in {suffix}")
    if path.exists():
        raise InputError(f"{flag} {path} exists; give a new path")
    check_output_folder(path.parent, flag)


def main(args: argparse.Namespace) -> int:
    check_at_least(args, {"count": 1})
    seeds = parse_seeds(args.seeds)
    for flag, n in (("--count", args.count), ("--seeds", len(seeds))):
        if n > MAX_SIDE_IMAGES:
            raise InputError(f"{flag}: at most {MAX_SIDE_IMAGES} images a side; got {n}")
    _check_new_file(args.out, "--out", ".png")
    if args.stats is not None:
        _check_new_file(args.stats, "--stats", ".json")
        if args.stats.resolve() == args.out.resolve():
            raise InputError(f"--stats {args.stats} is the --out file")
    if not args.real.is_dir():
        raise InputError(f"--real {args.real} is not a folder (of <split>/<sample>/rgb.png)")
    real = real_images(args.real, args.split, args.count, args.pick_seed)
    folder = checked_background_images(args)
    background = args.background if folder is None else PHOTO_BACKGROUND
    specs = [
        UnveilSpec(s, "default", background, vine=args.vine, background_images=folder)
        for s in seeds
    ]
    scenarios = [unveil_scenario(spec) for spec in specs]  # every scene refused before a render
    sim, scenes = [], [scene_record(spec) for spec in specs]
    for seed, scenario, scene in zip(seeds, scenarios, scenes, strict=True):
        start = time.perf_counter()
        photo = "" if scene["background_image"] is None else f", {scene['background_image']}"
        sim.append((f"seed {seed}, {args.vine}{photo}", RenderUnveilScene(scenario)))
        print(f"rendered seed {seed} ({time.perf_counter() - start:.1f} s)", flush=True)

    real_stats = [image_stats(rgb) for _, rgb in real]
    sim_stats = [image_stats(rgb) for _, rgb in sim]
    real_summary, sim_summary = set_summary(real_stats), set_summary(sim_stats)
    table = likeness_rows(real_summary, sim_summary)
    titles = (
        f"real: {args.real.name}/{args.split}",
        f"sim: vine {args.vine}, background {background}, default view",
    )
    sheet = scene_sheet(real, sim, titles, table)
    png = cv2.imencode(".png", cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))[1].tobytes()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, lambda tmp: tmp.write_bytes(png))
    if args.stats is not None:
        record = {
            "real": {
                "dir": str(args.real),
                "split": args.split,
                "pick_seed": args.pick_seed,
                "images": {name: s for (name, _), s in zip(real, real_stats, strict=True)},
                "summary": real_summary,
            },
            "sim": {
                "vine": args.vine,
                "background": background,
                "background_images": folder,
                "viewpoint": "default",
                "images": {
                    str(s): {**v, **scene}
                    for s, v, scene in zip(seeds, sim_stats, scenes, strict=True)
                },
                "summary": sim_summary,
            },
            "definitions": STAT_DEFINITIONS,
        }
        args.stats.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(args.stats, json.dumps(record, indent=1) + "\n")
    widths = [max(len(row[i]) for row in table) for i in range(3)]
    for row in table:
        print("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip())
    written = args.out if args.stats is None else f"{args.out} and {args.stats}"
    print(f"wrote {written}: {len(real)} real images, {len(sim)} renders")
    return 0
