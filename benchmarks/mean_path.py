"""The blind baseline's path: the point-wise mean of a demo set's paths, as a path file.

Every path of the split (pixels, at equally spaced phases; resampled to 100 phases where it
has another count, `rgb2dmp.system.sample_kinds.resample_path`) is averaged point by point. The
result, a JSON list of 100 [x, y] points, is a policy of ``rgb2dmp episodes --task unveil
--policy path:FILE.json`` (`rgb2dmp.diagrams.episodes.path_policy`): a person's typical path,
run on every scene, blind to the image. ``examples/paths/real_mean_path.json`` is the real
set's train mean.

With ``--against SPLIT`` it prints the mean path's RMSE (px) to each path of that split:
sqrt(mean over the 100 phases of the squared distance), its mean, standard deviation, least
and largest.

Usage: .venv/bin/python benchmarks/mean_path.py --data DIR --split train --out FILE.json
    [--against dev]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import XY_KIND, resample_path
from rgb2dmp.system.sample_sets import list_samples
from rgb2dmp.system.samples import load_sample

N_POINTS = 100
"""Points of the mean path (the real set's N)."""


def split_paths(data: str | Path, split: str) -> np.ndarray:
    """The xy paths of a split, resampled to N_POINTS phases, px, shape (n, N_POINTS, 2).

    Raises:
        InputError: a missing split, an empty one, or a sample that is not an xy path.
    """
    paths = []
    for sample_dir in list_samples(data, split):
        sample = load_sample(sample_dir)
        if sample.kind is not XY_KIND:
            raise InputError(f"sample {sample.name} is a {sample.kind.name} sample, not an xy path")
        paths.append(resample_path(sample.path_px, N_POINTS))
    if not paths:
        raise InputError(f"split {split!r} of {data} holds no sample")
    return np.stack(paths)


def path_rmse_px(path: np.ndarray, paths: np.ndarray) -> np.ndarray:
    """RMSE (px) of `path` (N, 2) to each of `paths` (n, N, 2) over the N phases, shape (n,)."""
    return np.sqrt(np.mean(np.sum((paths - path) ** 2, axis=2), axis=1))


def path_file_text(path: np.ndarray) -> str:
    """A path (N, 2) px as a path file's JSON: one [x, y] point a line, to 1e-4 px."""
    points = ",\n".join(f"  [{x:.4f}, {y:.4f}]" for x, y in path)
    return f"[\n{points}\n]\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True, help="demo set folder")
    parser.add_argument("--split", default="train", help="split averaged (default train)")
    parser.add_argument("--out", type=Path, required=True, help="new path file (.json)")
    parser.add_argument("--against", default=None, help="split to print the RMSE against")
    args = parser.parse_args(argv)
    try:
        paths = split_paths(args.data, args.split)
        mean = paths.mean(axis=0)
        against = None if args.against is None else split_paths(args.data, args.against)
        with open(args.out, "x", encoding="utf-8") as f:
            f.write(path_file_text(mean))
    except InputError as error:
        raise SystemExit(f"mean_path: {error}") from None
    except FileExistsError:
        raise SystemExit(f"mean_path: --out {args.out} exists; give a new file") from None
    print(f"wrote {args.out}: the mean of {len(paths)} {args.split} paths of {args.data}")
    if against is not None:
        rmse = path_rmse_px(mean, against)
        print(
            f"RMSE to the {len(rmse)} {args.against} paths: mean {rmse.mean():.1f} px "
            f"(sd {rmse.std():.1f}, least {rmse.min():.1f}, largest {rmse.max():.1f})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
