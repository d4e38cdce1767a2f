"""``rgb2dmp annotate --images``: one scene per PNG file of a folder (e.g. a real camera's
640 x 480 images), nothing executed: a drawn unveil path is stored at once. (A grasp sample
needs its target's mask, which one's own images lack: grasp scenes are simulated.)
"""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np

from rgb2dmp.diagrams.annotate.annotation import PERSON_POLICY, Annotation, Scene
from rgb2dmp.diagrams.annotate.path_fit import fit_drawn_path
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import IMAGE_SIZE_HW

__all__ = ["ImageAnnotation"]


class ImageAnnotation(Annotation):
    """The page on one's own images (see the module docstring): each PNG of a folder, an
    unveil path stored at once.

    Args:
        images: a folder of 640 x 480 PNG files (``*.png``, any case; hidden files ignored),
            shown in name order; a sample is named by its file's stem.
        out, split: as for `Annotation`.

    Raises:
        InputError: no such folder, no PNG in it, two files with one stem, or a file that is
            not a readable 640 x 480 image.
    """

    mode = "images"

    def __init__(self, images: Path, out: Path, split: str):
        images = Path(images)
        if not images.is_dir():
            raise InputError(f"--images {images} is not a folder")
        files = sorted(
            p
            for p in images.iterdir()
            if p.is_file() and p.suffix.lower() == ".png" and not p.name.startswith(".")
        )
        if not files:
            raise InputError(f"--images {images} holds no PNG file")
        stems = [p.stem for p in files]
        twice = sorted({s for s in stems if stems.count(s) > 1})
        if twice:
            raise InputError(f"--images {images}: several files named {twice[0]!r}.png")
        h, w = IMAGE_SIZE_HW
        for path in files:
            size = _png_size(path)
            if size != (w, h):
                got = "not a readable PNG" if size is None else f"{size[0]}x{size[1]}"
                raise InputError(f"--images: {path} must be a {w}x{h} PNG; it is {got}")
        scenes = [Scene(p.stem, f"image {p.name}", image_file=p) for p in files]
        super().__init__(scenes, out, split, "unveil")

    def help(self, scene: Scene) -> str:
        return (
            "Draw the unveiling path (start by the stem, at the top of the bunch). Submit "
            "stores it and shows the next image."
        )

    def image(self, scene: Scene) -> np.ndarray:
        bgr = cv2.imread(str(scene.image_file), cv2.IMREAD_COLOR)
        if bgr is None or bgr.shape[:2] != IMAGE_SIZE_HW:
            raise InputError(f"{scene.image_file} is no longer a readable 640x480 PNG")
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def submit(self, name: str, points_px) -> dict:
        start = time.perf_counter()
        scene = self._check_current(name)
        path_px, _ = fit_drawn_path(points_px)
        meta = {
            "task": self.task,
            "policy": PERSON_POLICY,
            "source_image": scene.image_file.name,
            "tries": 1,
        }
        stored_as = self._store(scene, self.image(scene), path_px, meta)
        return {
            "scene": scene.name,
            "label": scene.label,
            "try": 1,
            "success": True,
            "stored_as": stored_as,
            "seconds": round(time.perf_counter() - start, 3),
        }


def _png_size(path: Path) -> tuple[int, int] | None:
    """(width, height) from a PNG's header; None when it is not a PNG."""
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
