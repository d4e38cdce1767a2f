"""The network's image preprocessing: centre-crop by the short side, resize to a square.

All geometry is a 3x3 matrix mapping source pixel coordinates (x right, y down, pixel centres
at integers) to output pixel coordinates, so that it composes with augmentation homographies.
"""

from __future__ import annotations

import cv2
import numpy as np


def center_crop_resize_matrix(height: int, width: int, size: int) -> np.ndarray:
    """Matrix mapping (x, y) pixels of an H x W image to the size x size centre crop."""
    if height <= 0 or width <= 0 or size <= 0:
        raise ValueError(f"image size and output size must be > 0; got {height}x{width}, {size}")
    side = min(height, width)
    scale = size / side
    x0, y0 = (width - side) / 2.0, (height - side) / 2.0
    # Pixel centres: output u = (x + 0.5 - x0) * scale - 0.5.
    return np.array(
        [
            [scale, 0.0, (0.5 - x0) * scale - 0.5],
            [0.0, scale, (0.5 - y0) * scale - 0.5],
            [0.0, 0.0, 1.0],
        ]
    )


def warp(image: np.ndarray, matrix: np.ndarray, size: int) -> np.ndarray:
    """Applies a 3x3 source->output pixel matrix, output size x size, border replicated."""
    return cv2.warpPerspective(
        image, matrix, (size, size), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )


def center_crop_resize(image: np.ndarray, size: int) -> np.ndarray:
    """Centre-crops an (H, W, C) image by its short side and resizes it to (size, size, C)."""
    if image.ndim != 3:
        raise ValueError(f"image must have shape (H, W, C); got {image.shape}")
    h, w = image.shape[:2]
    return warp(image, center_crop_resize_matrix(h, w, size), size)


def apply_to_points(matrix: np.ndarray, points_xy: np.ndarray) -> np.ndarray:
    """Applies a 3x3 matrix (homography) to points, shape (N, 2) in pixels."""
    p = np.asarray(points_xy, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2); got {p.shape}")
    q = np.c_[p, np.ones(len(p))] @ np.asarray(matrix, dtype=float).T
    return q[:, :2] / q[:, 2:3]
