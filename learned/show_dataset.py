"""``rgb2dmp show-dataset DIR --out PNG``: a grid of dataset samples with their paths drawn.

Each tile is one sample's image (optionally augmented as in training, at full size) with its
path (orange, from ``trajectory_px_xy``), the path decoded from its stored DMP weights (thin
cyan, not shown when augmented: augmentation moves the points, not the stored weights), the
start (green ring) and the end (red dot), and the sample's name.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from rgb2dmp.learned.augment import Augmentation
from rgb2dmp.system.dmp_path import decode
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import list_samples
from rgb2dmp.system.samples import DemoSample, load_sample

TILE_WH = (320, 240)
COLUMNS = 4


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", type=Path, help="dataset directory (holds <split>/<sample>/)")
    parser.add_argument("--out", type=Path, required=True, help="PNG to write")
    parser.add_argument("--split", default="train", help="split to show (default train)")
    parser.add_argument("--n", type=int, default=12, help="number of samples (default 12)")
    parser.add_argument("--seed", type=int, default=0, help="picks samples and augmentations")
    parser.add_argument(
        "--augment", action="store_true", help="apply the default training augmentation"
    )


def draw_tile(
    sample: DemoSample, image: np.ndarray, path_px: np.ndarray, show_dmp: bool
) -> np.ndarray:
    """Draws the path (its xy; a grasp path's yaw is not drawn) on an RGB image and shrinks it
    to one tile (RGB, TILE_WH)."""
    h, w = image.shape[:2]
    sx, sy = TILE_WH[0] / w, TILE_WH[1] / h
    tile = cv2.resize(image, TILE_WH, interpolation=cv2.INTER_AREA)
    shift = 4  # sub-pixel drawing: coordinates in 1/16 px

    def pts(p):
        xy = np.asarray(p)[:, :2]
        return np.round(xy * [sx, sy] * (1 << shift)).astype(np.int32).reshape(-1, 1, 2)

    if show_dmp:
        s = np.linspace(0.0, 1.0, 200)
        dmp = decode(sample.weights[:2], s, sample.kernel_width_factor).T * [w, h]
        cv2.polylines(tile, [pts(dmp)], False, (0, 200, 255), 1, cv2.LINE_AA, shift)
    cv2.polylines(tile, [pts(path_px)], False, (255, 140, 0), 2, cv2.LINE_AA, shift)
    start, end = pts(path_px[:1])[0, 0], pts(path_px[-1:])[0, 0]
    cv2.circle(tile, tuple(int(v) for v in start), 6 << shift, (0, 200, 0), 2, cv2.LINE_AA, shift)
    cv2.circle(tile, tuple(int(v) for v in end), 3 << shift, (220, 0, 0), -1, cv2.LINE_AA, shift)
    label = f"{sample.name} ({sample.scene})"
    cv2.rectangle(tile, (0, 0), (TILE_WH[0], 16), (0, 0, 0), -1)
    cv2.putText(tile, label, (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1)
    return tile


def render_grid(
    root, split: str, n: int, seed: int = 0, augmentation: Augmentation | None = None
) -> tuple[np.ndarray, list[str]]:
    """Grid image (RGB) of n samples of a split picked with the seed, and their names."""
    if n < 1:
        raise InputError(f"n must be >= 1; got {n}")
    dirs = list_samples(root, split)
    if not dirs:
        raise InputError(f"split {split!r}: no samples in {Path(root) / split}")
    rng = np.random.default_rng(seed)
    picked = sorted(rng.choice(len(dirs), size=min(n, len(dirs)), replace=False))
    tiles, names = [], []
    for k, i in enumerate(picked):
        sample = load_sample(dirs[i])
        image, path = sample.image, sample.path_px
        if augmentation is not None:
            image, path = augmentation(
                image, path, np.random.default_rng([seed, k]), multi_target=sample.multi_target
            )
        tiles.append(draw_tile(sample, image, path, show_dmp=augmentation is None))
        names.append(sample.name)
    blank = np.full_like(tiles[0], 255)
    tiles += [blank] * (-len(tiles) % COLUMNS)
    rows = [np.hstack(tiles[r : r + COLUMNS]) for r in range(0, len(tiles), COLUMNS)]
    return np.vstack(rows), names


def main(args: argparse.Namespace) -> int:
    if args.out.suffix.lower() != ".png":
        raise InputError(
            f"--out {args.out}: the grid is written as PNG; give a path ending in .png"
        )
    aug = Augmentation() if args.augment else None
    grid, names = render_grid(args.dir, args.split, args.n, args.seed, aug)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(args.out), cv2.cvtColor(grid, cv2.COLOR_RGB2BGR)):
        raise InputError(f"--out {args.out}: could not write the PNG")
    what = "augmented " if aug else ""
    print(f"wrote {args.out}: {len(names)} {what}samples of {args.dir}/{args.split}")
    return 0
