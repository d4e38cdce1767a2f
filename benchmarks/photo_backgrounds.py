"""Photographs no model trained on, for ``--background-images DIR``: copied from the sample
images that installed Python packages ship, nothing downloaded.

Sources, each where its package is installed: scikit-image's ``skimage/data`` (the ``test``
extra installs it; its wheel carries the images) and matplotlib's ``mpl-data/sample_data`` (a
dependency). Only the photographs of a scene are taken (`PHOTOGRAPHS`): no drawings, charts,
test patterns, microscopy or near-duplicates. Each is copied as ``<package>_<name>``; a file
already there with the same bytes is kept, one with other bytes is refused.

Usage: .venv/bin/python benchmarks/photo_backgrounds.py --out DIR
"""

from __future__ import annotations

import argparse
import importlib.util
import shutil
from pathlib import Path

PHOTOGRAPHS = {
    "skimage": (
        "data",
        (
            "astronaut.png",
            "brick.png",
            "camera.png",
            "chelsea.png",
            "coffee.png",
            "coins.png",
            "grass.png",
            "gravel.png",
            "hubble_deep_field.jpg",
            "moon.png",
            "motorcycle_left.png",
            "rocket.jpg",
            "text.png",
        ),
    ),
    "matplotlib": ("mpl-data/sample_data", ("grace_hopper.jpg",)),
}
"""Package -> (its folder of sample images, the photographs there)."""


def package_folder(package: str) -> Path | None:
    """The folder of an installed package, found without importing it; None where absent."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(next(iter(spec.submodule_search_locations)))


def copy_photographs(out: Path) -> dict[str, int]:
    """Copies PHOTOGRAPHS of the installed packages into `out` (created).

    Returns:
        Package -> the photographs copied or already there (0: not installed, or a package
        version without them).

    Raises:
        SystemExit: a file of `out` with a photograph's name and other bytes.
    """
    out.mkdir(parents=True, exist_ok=True)
    counts = {}
    for package, (folder, names) in PHOTOGRAPHS.items():
        root = package_folder(package)
        sources = [] if root is None else [root / folder / n for n in names]
        sources = [source for source in sources if source.is_file()]
        for source in sources:
            target = out / f"{package}_{source.name}"
            if target.exists() and target.read_bytes() != source.read_bytes():
                raise SystemExit(f"photo_backgrounds: {target} exists with other bytes")
            if not target.exists():
                shutil.copyfile(source, target)
        counts[package] = len(sources)
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="folder for the photographs")
    args = parser.parse_args(argv)
    counts = copy_photographs(args.out)
    for package, n in counts.items():
        if n == 0:
            print(f"note: {package} is not installed or ships none of its photographs")
    total = sum(counts.values())
    if total == 0:
        raise SystemExit("photo_backgrounds: no photographs found; pip install -e '.[test]'")
    each = ", ".join(f"{package} {n}" for package, n in counts.items())
    print(f"{total} photographs in {args.out} ({each})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
