"""A fixed pixel path as a policy: ``--policy path:FILE.json`` of ``rgb2dmp episodes``.

FILE.json holds one JSON list of ``[x, y]`` points in pixels of the 640 x 480 image (x right,
y down, x in [0, 640], y in [0, 480]), at least 2, finite, taken at equally spaced phases s in
[0, 1] as a sample's ``trajectory_px_xy`` is (`rgb2dmp.system.samples`). The path is the
piecewise-linear curve through them in s, resampled to N_PATH_POINTS phases and fitted to DMP
weights (`weights_from_pixel_path`); a `FixedWeightsPolicy` of those weights runs it on every
scene as it is, blind to the image.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rgb2dmp.diagrams.episodes.fixed_weights_policy import weights_from_pixel_path
from rgb2dmp.system.dmp_path import decode
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import IMAGE_SIZE_HW, WEIGHTS_TOLERANCE_PX, resample_path

__all__ = [
    "N_PATH_POINTS",
    "PATH_POLICY_PREFIX",
    "PathPolicy",
    "is_path_policy",
    "read_path_policy",
]

PATH_POLICY_PREFIX = "path:"
"""What a ``--policy`` of a path file starts with."""

N_PATH_POINTS = 100
"""Phases the file's path is resampled to before the fit (the real set's N)."""

_MAX_FILE_BYTES = 10_000_000
"""Largest path file read (a path of 100 points takes about 4 kB)."""


@dataclass(frozen=True)
class PathPolicy:
    """A path file read and fitted (`read_path_policy`).

    Attributes:
        name: the ``--policy``, ``path:<file>``.
        path_px: the path resampled to N_PATH_POINTS phases, pixels, shape (N_PATH_POINTS, 2).
        weights: its DMP weights W, shape (2, K), normalised image coordinates (row 0
            x / width, row 1 y / height; `FixedWeightsPolicy`).
        fit_error_px: the largest distance (pixels) of W phi(s) from `path_px`.
    """

    name: str
    path_px: np.ndarray
    weights: np.ndarray
    fit_error_px: float


def is_path_policy(policy) -> bool:
    """Whether a ``--policy`` names a path file (starts with PATH_POLICY_PREFIX)."""
    return str(policy).startswith(PATH_POLICY_PREFIX)


def _read_points(file: Path, what: str) -> list:
    """The JSON value of `file` (one line of InputError naming `what` where it is not JSON)."""
    try:
        if file.stat().st_size > _MAX_FILE_BYTES:
            raise InputError(f"{what}: the file is over {_MAX_FILE_BYTES} bytes; not a path file")
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{what}: no such file") from None
    except UnicodeDecodeError:
        raise InputError(f"{what}: not a UTF-8 JSON file") from None
    except OSError as error:
        raise InputError(f"{what}: cannot be read ({error.strerror or error})") from None
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError) as error:
        raise InputError(f"{what}: not JSON ({str(error)[:200]})") from None


def _checked_points(value, what: str) -> np.ndarray:
    """The points of a path file's JSON value, shape (M, 2), checked as the module docstring
    says (one line of InputError naming `what` and the first bad point)."""
    expected = "a JSON list of at least 2 [x, y] points (pixels)"
    if not isinstance(value, list) or len(value) < 2:
        raise InputError(f"{what}: expected {expected}; got {type(value).__name__} {value!r:.80}")
    for i, point in enumerate(value):
        numbers = isinstance(point, list) and len(point) == 2
        if not numbers or any(isinstance(c, bool) or not isinstance(c, int | float) for c in point):
            raise InputError(f"{what}: point {i} is {point!r:.80}; expected {expected}")
    with np.errstate(over="ignore"):
        points = np.array(value, dtype=float)
    height, width = IMAGE_SIZE_HW
    bad = ~np.isfinite(points).all(axis=1)
    bad |= np.any((points < 0) | (points > [width, height]), axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(
            f"{what}: point {i} {value[i]!r:.80} is not in the {width}x{height} image "
            f"(finite, x in [0, {width}], y in [0, {height}])"
        )
    return points


def read_path_policy(policy: str, n_kernels: int) -> PathPolicy:
    """Reads and fits the path file of ``--policy path:FILE.json`` (the module docstring).

    Args:
        policy: ``path:`` followed by the file's path.
        n_kernels: K of the fitted DMP.

    Returns:
        The path and its weights.

    Raises:
        InputError: one line naming the ``--policy``: no such file, not JSON, not a list of
            at least 2 [x, y] points, a non-finite point or one outside the image, or a path
            the DMP of K kernels misses by more than WEIGHTS_TOLERANCE_PX.
    """
    if not is_path_policy(policy):
        raise InputError(f"--policy {policy!r} does not start with {PATH_POLICY_PREFIX!r}")
    file = Path(str(policy)[len(PATH_POLICY_PREFIX) :])
    what = f"--policy {policy}"
    points = _checked_points(_read_points(file, what), what)
    height, width = IMAGE_SIZE_HW
    path = resample_path(points, N_PATH_POINTS)
    weights = weights_from_pixel_path(path, (width, height), n_kernels)
    decoded = decode(weights, np.linspace(0.0, 1.0, N_PATH_POINTS)).T * [width, height]
    error = float(np.linalg.norm(decoded - path, axis=1).max())
    if error > WEIGHTS_TOLERANCE_PX:
        raise InputError(
            f"{what}: a DMP of {n_kernels} kernels misses the path by {error:.1f} px (over "
            f"{WEIGHTS_TOLERANCE_PX:g}); give a smoother path"
        )
    return PathPolicy(str(policy), path, weights, error)
