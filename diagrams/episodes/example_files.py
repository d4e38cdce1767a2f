"""What the examples write: the numbered output folder of a run and the path drawn on the image
the policy saw."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from rgb2dmp.diagrams.episodes.runner import check_out_folder

__all__ = ["draw_path", "out_folder"]


def draw_path(rgb: np.ndarray, path_px: np.ndarray) -> np.ndarray:
    """A BGR copy of `rgb` with the path (pixels, shape (N, 2) or more columns, the first two
    x and y) drawn in red; a circle at its start."""
    image = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    points = np.round(np.asarray(path_px)[:, :2]).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(image, [points], False, (0, 0, 255), 2, cv2.LINE_AA)
    cv2.circle(image, tuple(int(v) for v in points[0, 0]), 6, (0, 0, 255), 2, cv2.LINE_AA)
    return image


def out_folder(root: Path, task: str, out: Path | None) -> Path:
    """`out` checked new or empty and writable (`check_out_folder`), or without it the next free
    ``root/out/<task>/NNN/`` (001, 002, ...), so a second run never overwrites the first."""
    if out is None:
        runs = [int(p.name) for p in (Path(root) / "out" / task).glob("[0-9][0-9][0-9]")]
        out = Path(root) / "out" / task / f"{max(runs, default=0) + 1:03d}"
    return check_out_folder(out)
