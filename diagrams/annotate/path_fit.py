"""A drawn path checked and fitted: the DMP of a person's path (`rgb2dmp annotate`).

A drawn path: the pointer's points in image pixels (x right, y down, continuous coordinates in
which pixel (u, v) covers [u, u + 1) x [v, v + 1), as `rgb2dmp.system.pinhole` measures
Drake's images), in drawing order. `fit_drawn_path` checks it and resamples it to N_PATH_POINTS
points equally spaced along its length (the DMP's phase then runs at a constant speed along the
drawn curve, whatever the pointer's event rate); the DMP weights (K = N_KERNELS) are fitted to
those points, as `write_sample` fits them. `fit_grasp_path` adds a constant yaw, the direction
from the drawn start to the drawn end.
"""

from __future__ import annotations

import numpy as np

from rgb2dmp.diagrams.episodes.fixed_weights_policy import weights_from_pixel_path
from rgb2dmp.system.dmp_path import fit_weights, kernel_matrix
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import IMAGE_SIZE_HW

__all__ = [
    "MAX_PATH_POINTS",
    "MIN_CHORD_PX",
    "MIN_DRAWN_CHORD_PX",
    "MIN_PATH_LENGTH_PX",
    "N_KERNELS",
    "N_PATH_POINTS",
    "fit_drawn_path",
    "fit_grasp_path",
]

N_PATH_POINTS = 100
"""Points of a stored path (the real set's N)."""

N_KERNELS = 10
"""K of the DMP fitted to a drawn path (the paper's, the demonstrators')."""

MAX_PATH_POINTS = 20000
"""Most pointer points a drawn path may have (a minute of drawing at 300 events per second)."""

MIN_PATH_LENGTH_PX = 10.0
"""Shortest drawn path (pixels along it): a click or a twitch is not a path."""

MIN_CHORD_PX = 1.0
"""Least distance (pixels) between the fitted path's start and end: the tool's orientation is
set by the start -> end direction (`rgb2dmp.diagrams.unveil.episode.MIN_CHORD_PX`, the same
value)."""

MIN_DRAWN_CHORD_PX = 10.0
"""Least distance (pixels) between a drawn path's start and end (`fit_drawn_path`): the end is the
DMP's goal and the start -> end direction the tool's orientation (unveil: the fingers' line;
grasp: the gripper's yaw, `fit_grasp_path`), which a closed loop lacks."""


def fit_drawn_path(points_px) -> tuple[np.ndarray, np.ndarray]:
    """A drawn path checked, resampled along its length and fitted (see the module docstring).

    Args:
        points_px: the pointer's points, pixels, shape (M, 2), in drawing order, on the
            640 x 480 image (x in [0, 640], y in [0, 480]).

    Returns:
        (path_px, weights): the path, shape (N_PATH_POINTS, 2) pixels, its first and last
        points the drawn ones; its DMP weights W, shape (2, N_KERNELS), normalised image
        coordinates (row 0 x / width, row 1 y / height).

    Raises:
        InputError: fewer than 2 or more than MAX_PATH_POINTS points, a non-finite or
            off-image point, a path shorter than MIN_PATH_LENGTH_PX, a drawn start and end
            under MIN_DRAWN_CHORD_PX apart (a closed loop), or a fitted path whose start and
            end are under MIN_CHORD_PX apart.
    """
    h, w = IMAGE_SIZE_HW
    points = np.asarray(points_px, dtype=float)
    if points.size == 0:
        points = points.reshape(0, 2)
    if points.ndim != 2 or points.shape[1] != 2:
        raise InputError(f"path must be a list of [x, y] points; got shape {points.shape}")
    if len(points) < 2:
        raise InputError(f"path has {len(points)} point(s); draw a path of at least 2 points")
    if len(points) > MAX_PATH_POINTS:
        raise InputError(f"path has {len(points)} points; at most {MAX_PATH_POINTS} are taken")
    if not np.all(np.isfinite(points)):
        raise InputError("path has a non-finite coordinate (NaN or infinity)")
    off = np.any((points < 0) | (points > [w, h]), axis=1)
    if off.any():
        i = int(np.argmax(off))
        x, y = points[i]
        raise InputError(
            f"path point {i} ({x:.1f}, {y:.1f}) px is off the {w}x{h} image "
            f"(x in [0, {w}], y in [0, {h}])"
        )
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    moved = np.r_[True, steps > 0]
    along = np.r_[0.0, np.cumsum(steps[steps > 0])]
    if along[-1] < MIN_PATH_LENGTH_PX:
        raise InputError(
            f"path is {along[-1]:.1f} px long; draw a path at least {MIN_PATH_LENGTH_PX:g} px long"
        )
    drawn_chord = float(np.linalg.norm(points[-1] - points[0]))
    if drawn_chord < MIN_DRAWN_CHORD_PX:
        raise InputError(
            f"the path's start and end are {drawn_chord:.1f} px apart: a closed loop gives no "
            "goal or direction (the end is the goal, start -> end the tool's orientation); end "
            f"the path at least {MIN_DRAWN_CHORD_PX:g} px from its start"
        )
    at = np.linspace(0.0, along[-1], N_PATH_POINTS)
    path = np.stack([np.interp(at, along, column) for column in points[moved].T], axis=1)
    scale = np.array([w, h], dtype=float)
    weights = fit_weights((path / scale).T, N_KERNELS)
    ends = (weights @ kernel_matrix([0.0, 1.0], N_KERNELS)).T * scale
    chord = float(np.linalg.norm(ends[1] - ends[0]))
    if chord < MIN_CHORD_PX:
        raise InputError(
            f"the fitted path's start and end are {chord:.2f} px apart (under {MIN_CHORD_PX:g}); "
            "draw a path that ends away from its start"
        )
    return path, weights


def fit_grasp_path(points_px) -> tuple[np.ndarray, np.ndarray]:
    """A drawn grasp approach checked, resampled and fitted as a 3-DoF grasp path.

    The x, y of the path are `fit_drawn_path`'s; its third DoF, the gripper's image yaw, is
    constant: the direction from the drawn start to the drawn end (atan2(dy, dx) in pixels,
    from image +x towards +y), as the ground-truth policies' straight paths have it
    (`rgb2dmp.diagrams.grasp.policies`).

    Args:
        points_px: the pointer's points, as for `fit_drawn_path`.

    Returns:
        (path_px, weights): the path, shape (N_PATH_POINTS, 3) (x px, y px, yaw rad); its DMP
        weights W, shape (3, N_KERNELS) (x / width, y / height, yaw / 2 pi;
        `weights_from_pixel_path`).

    Raises:
        InputError: a path `fit_drawn_path` refuses (among them a drawn start and end under
            MIN_DRAWN_CHORD_PX apart: no direction to approach along).
    """
    h, w = IMAGE_SIZE_HW
    path_xy, _ = fit_drawn_path(points_px)
    dx, dy = path_xy[-1] - path_xy[0]
    yaw = np.full(len(path_xy), np.arctan2(dy, dx))
    path = np.column_stack([path_xy, yaw])
    return path, weights_from_pixel_path(path, (w, h), N_KERNELS)
