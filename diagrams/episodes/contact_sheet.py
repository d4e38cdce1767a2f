"""A contact sheet of episodes: their final camera frames in a grid, framed by the outcome."""

from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["THUMBNAIL_WH", "contact_sheet", "thumbnail"]

THUMBNAIL_WH = (213, 160)
"""(width, height) of a sheet's cell image (pixels): a third of a 640 x 480 frame."""

_SUCCESS_RGB = (0, 170, 0)
_FAILURE_RGB = (210, 0, 0)


def thumbnail(rgb: np.ndarray) -> np.ndarray:
    """`rgb` (uint8, shape (H, W, 3)) resized to THUMBNAIL_WH."""
    return cv2.resize(rgb, THUMBNAIL_WH, interpolation=cv2.INTER_AREA)


def contact_sheet(
    labels: list[str], successes: list[bool], thumbnails: list[np.ndarray], columns: int = 0
) -> np.ndarray:
    """A grid of images, framed green (success) or red (failure), each labelled below.

    Args:
        labels: one short text per image (e.g. "seed 7001: 1.00").
        successes: the outcome of each image's episode.
        thumbnails: RGB uint8 images of one size, shape (h, w, 3).
        columns: images per row; 0 for about the square root of the count.

    Returns:
        The RGB sheet, uint8.

    Raises:
        ValueError: no images, or lists of different lengths.
    """
    n = len(thumbnails)
    if not n or len(labels) != n or len(successes) != n:
        raise ValueError("labels, successes and thumbnails must be non-empty and of one length")
    h, w = thumbnails[0].shape[:2]
    columns = columns or max(1, math.ceil(math.sqrt(n)))
    rows = math.ceil(n / columns)
    border, label_h = 5, 18
    cell_w, cell_h = w + 2 * border, h + 2 * border + label_h
    sheet = np.full((rows * cell_h, columns * cell_w, 3), 255, dtype=np.uint8)
    for k, (label, success, thumb) in enumerate(zip(labels, successes, thumbnails, strict=True)):
        r, c = divmod(k, columns)
        y0, x0 = r * cell_h, c * cell_w
        colour = _SUCCESS_RGB if success else _FAILURE_RGB
        sheet[y0 : y0 + h + 2 * border, x0 : x0 + cell_w] = colour
        sheet[y0 + border : y0 + border + h, x0 + border : x0 + border + w] = thumb
        cv2.putText(
            sheet,
            label,
            (x0 + border, y0 + h + 2 * border + label_h - 5),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.45,
            colour,
            1,
            cv2.LINE_AA,
        )
    return sheet
