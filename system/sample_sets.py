"""Sets of demonstration samples on disk: the splits of a dataset directory
(``DIR/<split>/<sample>/``, each sample in the format of `rgb2dmp.system.samples`), their
samples, the real set's location and a hash over a set's files (no torch, no Drake)."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from pathlib import Path

from rgb2dmp.system.errors import InputError
from rgb2dmp.system.samples import DEMO_FILE, IMAGE_FILE, MASK_FILE

__all__ = [
    "SPLITS",
    "dataset_hash",
    "dataset_roots",
    "default_real_data_root",
    "hash_sample_files",
    "list_samples",
]

SPLITS = ("train", "dev", "test")
"""The splits a demo set is made of, in this order."""


def default_real_data_root() -> Path:
    """The real demo set: ``$RGB2DMP_REAL_DATA``, else ``<repo>/../shared/datasets/unveil_real``."""
    env = os.environ.get("RGB2DMP_REAL_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[1].parent / "shared" / "datasets" / "unveil_real"


def list_samples(root, split: str) -> list[Path]:
    """Sample directories of one split, sorted by name.

    Args:
        root: dataset directory (holds one directory per split).
        split: e.g. ``"train"``, ``"dev"``, ``"test"``.

    Raises:
        InputError: if ``root`` or ``root/split`` is not a directory.
    """
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"dataset directory {root} does not exist")
    split_dir = root / split
    if not split_dir.is_dir():
        have = sorted(p.name for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
        raise InputError(f"split {split!r}: {split_dir} is not a directory (splits there: {have})")
    return sorted(p for p in split_dir.iterdir() if p.is_dir() and not p.name.startswith("."))


def dataset_roots(root) -> list[Path]:
    """One dataset directory or a sequence of them, as a non-empty list of Paths.

    Raises:
        InputError: none given, or one folder given twice (by any spelling of its path): its
            samples would count twice.
    """
    roots = [root] if isinstance(root, (str, Path)) else list(root)
    if not roots or any(str(r) == "" for r in roots):
        raise InputError(f"no dataset directory given (got {root!r})")
    roots = [Path(r) for r in roots]
    seen: dict[Path, Path] = {}
    for r in roots:
        key = r.resolve()
        if key in seen:
            raise InputError(
                f"dataset directory {r} is given twice (also as {seen[key]}): its samples would "
                "count twice"
            )
        seen[key] = r
    return roots


def dataset_hash(root, splits: str | Sequence[str]) -> str:
    """sha256 (hex) over the relative names and bytes of every sample file in the splits (a
    grasp sample's target mask after its image).

    Args:
        root: a dataset directory, or a sequence of them (hashed in order; one directory
            hashes as itself).
        splits: the split names.
    """

    def files(sample_dir: Path) -> tuple[str, ...]:
        mask = (MASK_FILE,) if (sample_dir / MASK_FILE).is_file() else ()
        return (DEMO_FILE, IMAGE_FILE, *mask)

    return hash_sample_files(root, splits, files)


def hash_sample_files(root, splits: str | Sequence[str], files) -> str:
    """sha256 (hex) over the relative names and bytes of the files `files(sample_dir)` (names,
    in order) of every sample in the splits of one dataset directory or of a sequence of them
    (hashed in order, each name prefixed with its position; one directory hashes as itself).

    Raises:
        InputError: a sample lacks one of its files.
    """
    splits = [splits] if isinstance(splits, str) else list(splits)
    roots = dataset_roots(root)
    digest = hashlib.sha256()
    for position, root_dir in enumerate(roots):
        prefix = f"{position}:" if len(roots) > 1 else ""
        for split in splits:
            for sample_dir in list_samples(root_dir, split):
                for name in files(sample_dir):
                    f = sample_dir / name
                    if not f.is_file():
                        raise InputError(f"sample {sample_dir}: missing {name}")
                    digest.update(f"{prefix}{split}/{sample_dir.name}/{name}\n".encode())
                    digest.update(f.read_bytes())
    return digest.hexdigest()
