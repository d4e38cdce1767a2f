"""What a demonstration sample holds, apart from its files: the image size, the sample's kind
(`SampleKind`: the path's DoFs and units, whether a target mask comes with it), the path's
normalisation and resampling, and the limits a sample's path and mask keep, with their checks
(numpy only: no torch, no Drake, no OpenCV).

`rgb2dmp.system.samples` (the files, their reader and writer) applies the checks on reading and
writing. A check's refusal raises `rgb2dmp.system.errors.InputError` (a ValueError) naming what
is wrong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rgb2dmp.system.dmp_path import decode
from rgb2dmp.system.errors import InputError

__all__ = [
    "GRASP_KIND",
    "GRASP_TASK",
    "IMAGE_SIZE_HW",
    "MIN_PATH_LENGTH_PX",
    "MIN_PATH_POINTS",
    "PATH_MARGIN",
    "SAMPLE_KINDS",
    "WEIGHTS_TOLERANCE_PX",
    "WEIGHTS_TOLERANCE_YAW",
    "XY_KIND",
    "YAW_SCALE",
    "SampleKind",
    "check_path_in_image",
    "check_path_length",
    "check_target_mask",
    "check_yaw_continuous",
    "path_scale",
    "resample_path",
    "sample_kind",
    "weights_mismatch",
]

IMAGE_SIZE_HW = (480, 640)
"""(height, width) in pixels of every dataset image."""

PATH_MARGIN = 0.5
"""How far a sample's path may lie outside the image, as a fraction of the image's width (in x)
and height (in y): every point within [-0.5 W, 1.5 W] x [-0.5 H, 1.5 H], i.e. within
[-0.5, 1.5] in normalised coordinates. A path drawn on the image starts on it (the stem is in
view) and may leave it only by the reach of a sweep; the real set's paths stay inside
(x 208-503 px, y 9.6-316 px). A point farther out is a corrupt or mislabelled sample, and one
such sample dominates both a training loss and an RMSE."""

MIN_PATH_LENGTH_PX = 1.0
"""Shortest path a sample may hold: the length of its x, y polyline in pixels. A path whose
points all lie in one pixel has no direction and no motion: nothing to train on or score.
Honest paths are far longer: the real set's shortest is 114 px, the demonstrator's sweeps' 32.8
px (4800 sweeps over 300 scenes), and a person's drawn path is at least 10 px
(`rgb2dmp.diagrams.annotate.path_fit`)."""

WEIGHTS_TOLERANCE_PX = 32.0
"""Largest distance (pixels, in x, y) between a sample's path and its stored weights' W phi(s)
at the path's N phases; weights farther off belong to another path (or other units: weights
in pixels, or scaled, put W phi(s) hundreds of pixels off). Measured honest discrepancies:
the real set (its paths are samples of W phi(s), K = 8) 0.0007 px; the demonstrator's sweeps
fitted with K = 10 as `rgb2dmp.system.samples.write_sample` fits them, 4800 sweeps over scenes
0-299 at the default and the random viewpoints, 2.30 px; a grasp demo's path is its executed
W phi(s), refitted exactly; a person's strokes through
`rgb2dmp.diagrams.annotate.path_fit.fit_drawn_path` (K = 10): an arc 0.5 px, an arc with 1.5 px
hand jitter 5.1, a right angle 5.8, a sharp V 9.3, a hairpin 11.2, a three-tooth zigzag 19.8.
32 px (5 % of the image's width) is 14 times the demonstrator's worst and 3 times a hairpin's."""

WEIGHTS_TOLERANCE_YAW = 0.05
"""Largest difference (rad) between a grasp path's yaw and its stored weights' 2 pi W phi(s):
the grasp demos' paths are their executed W phi(s) and a person's grasp yaw is constant, both
refitted exactly (below 1e-6 rad); weights of the yaw in degrees or not divided by 2 pi are
radians off."""

MIN_PATH_POINTS = 3
"""Fewest points of a sample's path: more than its two DoFs, as
`rgb2dmp.system.dmp_path.fit_weights` needs (`check_path_shape`)."""

GRASP_TASK = "grasp"
"""``meta.task`` of a grasp sample (`GRASP_KIND`: three DoFs and a target mask)."""

YAW_SCALE = 2.0 * math.pi
"""What a path's yaw (rad) is divided by in its normalised form (the paper's yaw / 2 pi)."""


@dataclass(frozen=True)
class SampleKind:
    """What a sample's path holds and what comes with it.

    Attributes:
        name: "xy" or "grasp".
        dofs: (name, unit) of each column of the path, in order: ("x", "px"), ("y", "px"),
            and for a grasp sample ("yaw", "rad").
        has_mask: whether the sample holds its target's mask (``target_mask.png``) and kind
            (``meta.target_kind``).
    """

    name: str
    dofs: tuple[tuple[str, str], ...]
    has_mask: bool

    @property
    def n_dofs(self) -> int:
        """n, the columns of the path."""
        return len(self.dofs)

    @property
    def dof_names(self) -> tuple[str, ...]:
        """The DoFs' names, e.g. ("x", "y")."""
        return tuple(name for name, _ in self.dofs)

    @property
    def has_yaw(self) -> bool:
        """Whether the path's third column is a yaw (rad, continuous)."""
        return self.dofs[2:3] == (("yaw", "rad"),)


XY_KIND = SampleKind("xy", (("x", "px"), ("y", "px")), has_mask=False)
"""A path in the image: x, y in pixels (the unveil task, the real set)."""
GRASP_KIND = SampleKind("grasp", (("x", "px"), ("y", "px"), ("yaw", "rad")), has_mask=True)
"""A grasp: x, y in pixels and the approach's yaw, with the target's mask and kind."""
SAMPLE_KINDS = (XY_KIND, GRASP_KIND)
"""Every kind a sample can be."""


def sample_kind(meta: dict) -> SampleKind:
    """The kind of a sample with metadata `meta`: `GRASP_KIND` where ``meta.task`` is
    `GRASP_TASK`, else `XY_KIND`."""
    return GRASP_KIND if meta.get("task") == GRASP_TASK else XY_KIND


def path_scale(n_dofs: int, image_size_hw: tuple[int, int] = IMAGE_SIZE_HW) -> np.ndarray:
    """What a path's columns are divided by to normalise it: (width, height) for 2 DoFs,
    (width, height, 2 pi) for 3 (x, y, yaw); shape (n_dofs,)."""
    h, w = image_size_hw
    return np.array([w, h] if n_dofs == 2 else [w, h, YAW_SCALE], dtype=float)


def check_path_in_image(path_px: np.ndarray, what: str) -> None:
    """InputError naming `what` when a path (pixels, shape (N, 2), or (N, 3) with the yaw
    last) has a point farther outside the image than `PATH_MARGIN`."""
    h, w = IMAGE_SIZE_HW
    normalized = path_px[:, :2] / np.array([w, h], dtype=float)
    outside = np.maximum(-normalized, normalized - 1.0).max(axis=1)
    worst = int(np.argmax(outside))
    if outside[worst] > PATH_MARGIN:
        x, y = path_px[worst]
        raise InputError(
            f"{what}: point {worst} ({x:.1f}, {y:.1f}) px lies outside the {w}x{h} image by more "
            f"than the margin of {PATH_MARGIN} of its size (x in [{-PATH_MARGIN * w:g}, "
            f"{(1 + PATH_MARGIN) * w:g}], y in [{-PATH_MARGIN * h:g}, {(1 + PATH_MARGIN) * h:g}])"
        )


def check_path_length(path_px: np.ndarray, what: str) -> None:
    """InputError naming `what` when a path (pixels, shape (N, 2), or (N, 3) with the yaw
    last) is shorter than `MIN_PATH_LENGTH_PX` in x, y."""
    length = float(np.linalg.norm(np.diff(path_px[:, :2], axis=0), axis=1).sum())
    if length < MIN_PATH_LENGTH_PX:
        raise InputError(
            f"{what}: the path is {length:.3g} px long (its points lie within one pixel); a "
            f"path must be at least {MIN_PATH_LENGTH_PX:g} px long"
        )


def weights_mismatch(weights, path_px: np.ndarray, kernel_width_factor: float) -> str | None:
    """Where W phi(s) (weights of the normalised path, shape (n, K)) departs from a path
    (pixels, shape (N, n), at N equally spaced phases) by more than `WEIGHTS_TOLERANCE_PX` in
    x, y or `WEIGHTS_TOLERANCE_YAW` in a grasp path's yaw, in words; None where it does not."""
    n_points, n_dofs = path_px.shape
    decoded = decode(weights, np.linspace(0.0, 1.0, n_points), kernel_width_factor).T
    decoded *= path_scale(n_dofs)
    off_xy = np.linalg.norm(decoded[:, :2] - path_px[:, :2], axis=1)
    i = int(np.argmax(off_xy))
    if off_xy[i] > WEIGHTS_TOLERANCE_PX:
        return (
            f"{off_xy[i]:.4g} px from the path at point {i} (at most {WEIGHTS_TOLERANCE_PX:g} px)"
        )
    if n_dofs == 3:
        off_yaw = np.abs(decoded[:, 2] - path_px[:, 2])
        i = int(np.argmax(off_yaw))
        if off_yaw[i] > WEIGHTS_TOLERANCE_YAW:
            return (
                f"{off_yaw[i]:.4g} rad from the path's yaw at point {i} (at most "
                f"{WEIGHTS_TOLERANCE_YAW:g} rad)"
            )
    return None


def check_yaw_continuous(yaw: np.ndarray, what: str) -> None:
    """InputError naming `what` when a yaw sequence (rad, shape (N,)) steps by more than pi
    between consecutive points: a wrapped, not unwrapped, angle (``numpy.unwrap`` mends it)."""
    steps = np.abs(np.diff(yaw))
    if len(steps) and steps.max() > math.pi:
        i = int(np.argmax(steps))
        raise InputError(
            f"{what}: the yaw jumps by {steps[i]:.3f} rad > pi between points {i} and {i + 1} "
            f"({yaw[i]:.3f} -> {yaw[i + 1]:.3f}); a path's yaw must be continuous (unwrapped)"
        )


def check_target_mask(mask, shape_hw: tuple[int, int], what: str = "mask") -> np.ndarray:
    """The mask as bool, shape `shape_hw` (nonzero = target).

    Args:
        mask: bool or integer array, shape (H, W).
        shape_hw: (H, W) the mask must have (its image's).
        what: the argument's name, for the message.

    Raises:
        InputError: another shape or dtype, or no target pixel at all.
    """
    m = np.asarray(mask)
    if m.shape != tuple(shape_hw) or not (m.dtype == bool or np.issubdtype(m.dtype, np.integer)):
        raise InputError(
            f"{what} must be a bool or integer array of shape {tuple(shape_hw)}; "
            f"got {m.dtype} {m.shape}"
        )
    m = m != 0
    if not m.any():
        raise InputError(f"{what} is empty: no target pixel")
    return m


def resample_path(path, n_points: int) -> np.ndarray:
    """Resamples a path to n_points equally spaced phases, by linear interpolation in s.

    The input's points are taken at equally spaced phases s in [0, 1] (how every dataset path
    is stored). Interpolating the points, rather than decoding the stored DMP weights, is
    chosen because it stays valid after any geometric augmentation (a perspective warp of the
    points is not a linear map of the weights); on the real set (N = 100) it differs from the
    decoded weights by well under a pixel.

    Args:
        path: shape (N, n), N >= 2, n = 2 (x, y) or 3 (x, y, yaw; the yaw is continuous, so it
            interpolates as the coordinates do), any units.
        n_points: number of output points, >= 2.

    Returns:
        Array, shape (n_points, n), first and last points equal to the input's.
    """
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or len(p) < 2:
        raise InputError(f"path must have shape (N >= 2, 2 or 3); got {p.shape}")
    if int(n_points) != n_points or n_points < 2:
        raise InputError(f"n_points must be an integer >= 2; got {n_points}")
    if len(p) == n_points:
        return p.copy()
    s_in = np.linspace(0.0, 1.0, len(p))
    s_out = np.linspace(0.0, 1.0, int(n_points))
    return np.stack([np.interp(s_out, s_in, column) for column in p.T], axis=1)
