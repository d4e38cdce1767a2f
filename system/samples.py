"""One demonstration sample on disk: its files, a validating reader and an atomic writer (numpy
and OpenCV: no torch, no Drake, so the simulators and the training machines both read and write
samples through it). A sample's kind, the limits on its path and mask and their checks are
`rgb2dmp.system.sample_kinds`.

Layout: ``DIR/<split>/<sample>/rgb.png`` and ``DIR/<split>/<sample>/demo.json``
(`rgb2dmp.system.sample_sets` lists the splits and their samples). Sample directories whose
name starts with "." are ignored (``write_sample`` writes there first and then renames, so an
interrupted write never looks like a sample).

``rgb.png``: 640 x 480 (W x H), 8-bit, 3 channels (stored as PNG, i.e. BGR in cv2 terms; the
reader returns RGB).

A sample's kind (`SampleKind`, `sample_kind`) comes from its ``meta.task``: a grasp sample
(``meta.task == "grasp"``, `GRASP_KIND`, paper Section V-B) has three DoFs, x, y and the yaw
(rad) of the gripper's approach axis in the image, from image +x towards image +y
(``atan2(dy, dx)`` in pixels, y down), continuous along the path (unwrapped: no step larger
than pi); its target's mask is ``target_mask.png`` (8-bit grey, 640 x 480, 0 or 255, not
empty) and ``meta.target_kind`` one of `rgb2dmp.system.target_kinds.TARGET_KINDS`. Any other
sample (the real set has no ``meta.task``) is an xy path (`XY_KIND`).

``demo.json`` (the real set's keys, plus optional ones; the real set in
``../shared/datasets/unveil_real`` loads through this reader unchanged):

  ============================  ============================================================
  key                           meaning
  ============================  ============================================================
  ``image_size_hw``             ``[480, 640]``: image height and width in pixels.
  ``scene``                     ``"single_grapebunch"`` or ``"multi_grapebunch"`` (any str).
  ``mp.n_kernels``              K, kernels per DoF.
  ``mp.kernel_width_factor``    a_h (``rgb2dmp.system.dmp_path``), 1.5 by default.
  ``mp.centers``                ``"linspace(0, 1, n_kernels)"`` (informative only).
  ``mp.weights_normalized_xy``  W, shape (n, K), n = 2 DoFs (3 for a grasp sample):
                                y(s) = W phi(s); row 0 is x / width, row 1 is y / height (image
                                coordinates, origin top-left, y down), row 2 yaw / (2 pi);
                                W phi(s) within `WEIGHTS_TOLERANCE_PX` (and
                                `WEIGHTS_TOLERANCE_YAW`) of the path at its N phases.
  ``trajectory_px_xy``          the path, shape (N, n), N >= 3, ``[[x, y], ...]`` in pixels
                                (``[[x, y, yaw], ...]``, yaw in rad, for a grasp sample),
                                sampled at N equally spaced phases s in [0, 1] (the real set
                                has N = 100 samples of W phi(s)); every point within
                                `PATH_MARGIN` of the image, at least `MIN_PATH_LENGTH_PX`
                                long in x, y.
  ``trajectory_normalized_xy``  optional (written by ``write_sample``): the same path, shape
                                (N, n), as (x / width, y / height[, yaw / (2 pi)]).
  ``meta``                      optional dict, all keys optional: ``scene_seed`` (int),
                                ``task`` (e.g. ``"unveil"``; ``"grasp"`` makes a grasp
                                sample), ``camera`` {``fx``, ``fy``, ``cx``, ``cy`` (pixels),
                                ``X_WC`` (4 x 4 pose of camera C in world W, metres)},
                                ``task_plane`` {``p_WP`` (point, metres), ``n_W`` (unit
                                normal)}, ``target_kind`` (grasp task), ``n_bunches`` (int),
                                ``tries`` (demonstrator attempts), ...
  ============================  ============================================================

On load every sample is validated; a missing file, an unreadable or wrongly sized image, a
malformed JSON, a wrong shape, a non-finite number, a path farther outside the image than
`PATH_MARGIN` or shorter than `MIN_PATH_LENGTH_PX`, weights that do not reproduce the path
(`WEIGHTS_TOLERANCE_PX`), a grasp path whose yaw jumps by more than pi or a missing or empty
target mask raises `rgb2dmp.system.errors.InputError` (a ValueError) naming the sample
directory and what is wrong.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from rgb2dmp.system.dmp_path import DEFAULT_KERNEL_WIDTH_FACTOR, fit_weights
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import (
    GRASP_KIND,
    GRASP_TASK,
    IMAGE_SIZE_HW,
    MIN_PATH_POINTS,
    SampleKind,
    check_path_in_image,
    check_path_length,
    check_target_mask,
    check_yaw_continuous,
    path_scale,
    sample_kind,
    weights_mismatch,
)
from rgb2dmp.system.target_kinds import check_target_kind

__all__ = [
    "DEMO_FILE",
    "IMAGE_FILE",
    "MASK_FILE",
    "DemoSample",
    "is_complete_sample",
    "load_sample",
    "write_sample",
]

IMAGE_FILE = "rgb.png"
DEMO_FILE = "demo.json"
MASK_FILE = "target_mask.png"
# Tolerance (pixels; rad for a yaw) between trajectory_px_xy and trajectory_normalized_xy times
# `path_scale`.
_NORMALIZED_TOLERANCE_PX = 0.01


@dataclass
class DemoSample:
    """One demonstration: an image and the path drawn on it.

    Attributes:
        name: ``"<split>/<sample>"``.
        image: RGB image, uint8, shape (480, 640, 3).
        path_px: path in pixels (x right, y down), float, shape (N, n), at N equally spaced
            phases in [0, 1]; n = 2, or 3 for a grasp sample (third column the yaw, rad).
        image_size_hw: (height, width) in pixels.
        weights: DMP weights of the normalised path, shape (n, K).
        kernel_width_factor: a_h of those weights.
        scene: scene label, e.g. ``"single_grapebunch"``.
        meta: optional metadata (see the module docstring); empty for the real set.
        target_mask: a grasp sample's target mask, bool, shape (480, 640); else None.
    """

    name: str
    image: np.ndarray
    path_px: np.ndarray
    image_size_hw: tuple[int, int]
    weights: np.ndarray
    kernel_width_factor: float
    scene: str
    meta: dict = field(default_factory=dict)
    target_mask: np.ndarray | None = None

    @property
    def kind(self) -> SampleKind:
        """The sample's kind, from its ``meta.task`` (`sample_kind`)."""
        return sample_kind(self.meta)

    @property
    def n_dofs(self) -> int:
        """n: 2 (x, y) or 3 (x, y, yaw; a grasp sample)."""
        return self.path_px.shape[1]

    @property
    def path_normalized(self) -> np.ndarray:
        """The path as (x / width, y / height[, yaw / (2 pi)]), shape (N, n)."""
        return self.path_px / path_scale(self.n_dofs, self.image_size_hw)

    @property
    def multi_target(self) -> bool:
        """True when the scene has several bunches (``meta["n_bunches"]`` or the scene label)."""
        if "n_bunches" in self.meta:
            return int(self.meta["n_bunches"]) > 1
        return self.scene.startswith("multi")


def _check_target_meta(meta: dict, what: str) -> None:
    if "target_kind" not in meta:
        raise InputError(f"{what}: a {GRASP_KIND.name} sample needs meta.target_kind")
    check_target_kind(meta["target_kind"], f"{what}: meta.target_kind")


def _fail(sample_dir: Path, what: str) -> InputError:
    return InputError(f"sample {sample_dir}: {what}")


def _array(sample_dir: Path, value: Any, key: str, shape: tuple) -> np.ndarray:
    """Converts a JSON value to a finite float array; None in ``shape`` matches any length."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise _fail(sample_dir, f"{key} is not a numeric array ({e})") from None
    if a.ndim != len(shape) or any(
        s is not None and s != n for s, n in zip(shape, a.shape, strict=True)
    ):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise _fail(sample_dir, f"{key} must have shape {want}; got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise _fail(sample_dir, f"{key} contains non-finite values (NaN or inf)")
    return a


def _read_png(sample_dir: Path, name: str, missing: str) -> np.ndarray:
    """The image file `name` of a sample as stored (cv2.IMREAD_UNCHANGED); `missing` is the
    message where it is not there."""
    path = sample_dir / name
    if not path.is_file():
        raise _fail(sample_dir, missing)
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise _fail(sample_dir, f"{name} is not a readable image")
    return image


def _read_image(sample_dir: Path) -> np.ndarray:
    bgr = _read_png(sample_dir, IMAGE_FILE, f"missing {IMAGE_FILE}")
    h, w = IMAGE_SIZE_HW
    if bgr.dtype != np.uint8 or bgr.ndim != 3 or bgr.shape[2] != 3:
        raise _fail(
            sample_dir,
            f"{IMAGE_FILE} must be 8-bit with 3 channels; got dtype {bgr.dtype}, shape {bgr.shape}",
        )
    if bgr.shape[:2] != (h, w):
        raise _fail(sample_dir, f"{IMAGE_FILE} must be {w}x{h}; got {bgr.shape[1]}x{bgr.shape[0]}")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _read_mask(sample_dir: Path) -> np.ndarray:
    missing = f"a {GRASP_KIND.name} sample needs {MASK_FILE}; it is missing"
    grey = _read_png(sample_dir, MASK_FILE, missing)
    if grey.dtype != np.uint8 or grey.shape != IMAGE_SIZE_HW:
        raise _fail(
            sample_dir,
            f"{MASK_FILE} must be 8-bit grey of shape {IMAGE_SIZE_HW}; got {grey.dtype} "
            f"{grey.shape}",
        )
    if not np.isin(grey, (0, 255)).all():
        raise _fail(sample_dir, f"{MASK_FILE} must hold only 0 and 255")
    try:
        return check_target_mask(grey, IMAGE_SIZE_HW, MASK_FILE)
    except InputError as e:
        raise _fail(sample_dir, str(e)) from None


def _read_json(sample_dir: Path) -> dict:
    path = sample_dir / DEMO_FILE
    if not path.is_file():
        raise _fail(sample_dir, f"missing {DEMO_FILE}")
    try:
        demo = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise _fail(sample_dir, f"{DEMO_FILE} is malformed JSON ({e})") from None
    if not isinstance(demo, dict):
        raise _fail(sample_dir, f"{DEMO_FILE} must hold a JSON object; got {type(demo).__name__}")
    return demo


def load_sample(sample_dir) -> DemoSample:
    """Reads and validates one sample directory.

    Args:
        sample_dir: ``DIR/<split>/<sample>``.

    Returns:
        The sample, named ``"<split>/<sample>"``.

    Raises:
        InputError: naming the sample directory and what is wrong.
    """
    sample_dir = Path(sample_dir)
    if not sample_dir.is_dir():
        raise _fail(sample_dir, "is not a directory")
    demo = _read_json(sample_dir)
    for key in ("image_size_hw", "scene", "mp", "trajectory_px_xy"):
        if key not in demo:
            raise _fail(sample_dir, f"{DEMO_FILE} lacks key {key!r}")
    size_hw = _array(sample_dir, demo["image_size_hw"], "image_size_hw", (2,))
    if tuple(size_hw) != IMAGE_SIZE_HW:
        raise _fail(sample_dir, f"image_size_hw must be {list(IMAGE_SIZE_HW)}; got {size_hw}")
    if not isinstance(demo["scene"], str):
        raise _fail(sample_dir, f"scene must be a string; got {demo['scene']!r}")
    mp = demo["mp"]
    if not isinstance(mp, dict):
        raise _fail(sample_dir, "mp must be a JSON object")
    for key in ("n_kernels", "weights_normalized_xy"):
        if key not in mp:
            raise _fail(sample_dir, f"mp lacks key {key!r}")
    n_kernels = mp["n_kernels"]
    if not isinstance(n_kernels, int) or isinstance(n_kernels, bool) or n_kernels < 2:
        raise _fail(sample_dir, f"mp.n_kernels must be an integer >= 2; got {n_kernels!r}")
    a_h = mp.get("kernel_width_factor", DEFAULT_KERNEL_WIDTH_FACTOR)
    if not isinstance(a_h, (int, float)) or not math.isfinite(a_h) or a_h <= 0:
        raise _fail(sample_dir, f"mp.kernel_width_factor must be a number > 0; got {a_h!r}")
    meta = demo.get("meta", {})
    if not isinstance(meta, dict):
        raise _fail(sample_dir, f"meta must be a JSON object; got {type(meta).__name__}")
    kind = sample_kind(meta)
    if kind.has_mask:
        _check_target_meta(meta, f"sample {sample_dir}")
    n_dofs = kind.n_dofs
    weights = _array(
        sample_dir, mp["weights_normalized_xy"], "mp.weights_normalized_xy", (n_dofs, n_kernels)
    )
    path_px = _array(sample_dir, demo["trajectory_px_xy"], "trajectory_px_xy", (None, n_dofs))
    if len(path_px) < MIN_PATH_POINTS:
        raise _fail(
            sample_dir,
            f"trajectory_px_xy needs >= {MIN_PATH_POINTS} points; got {len(path_px)}",
        )
    check_path_in_image(path_px, f"sample {sample_dir}: trajectory_px_xy")
    check_path_length(path_px, f"sample {sample_dir}: trajectory_px_xy")
    if kind.has_yaw:
        check_yaw_continuous(path_px[:, 2], f"sample {sample_dir}: trajectory_px_xy")
    mismatch = weights_mismatch(weights, path_px, a_h)
    if mismatch:
        raise _fail(
            sample_dir,
            f"mp.weights_normalized_xy do not fit trajectory_px_xy: W phi(s) lies {mismatch}",
        )
    if "trajectory_normalized_xy" in demo:
        norm = _array(
            sample_dir,
            demo["trajectory_normalized_xy"],
            "trajectory_normalized_xy",
            (len(path_px), n_dofs),
        )
        err = np.abs(norm * path_scale(n_dofs) - path_px).max()
        if err > _NORMALIZED_TOLERANCE_PX:
            raise _fail(
                sample_dir,
                f"trajectory_normalized_xy disagrees with trajectory_px_xy by {err:.3g} px",
            )
    image = _read_image(sample_dir)
    return DemoSample(
        name=f"{sample_dir.parent.name}/{sample_dir.name}",
        image=image,
        path_px=path_px,
        image_size_hw=IMAGE_SIZE_HW,
        weights=weights,
        kernel_width_factor=float(a_h),
        scene=demo["scene"],
        meta=meta,
        target_mask=_read_mask(sample_dir) if kind.has_mask else None,
    )


def is_complete_sample(sample_dir) -> bool:
    """Whether `sample_dir` holds a sample that loads (`load_sample`)."""
    sample_dir = Path(sample_dir)
    if not (sample_dir / DEMO_FILE).is_file() or not (sample_dir / IMAGE_FILE).is_file():
        return False
    try:
        load_sample(sample_dir)
    except ValueError:
        return False
    return True


def write_sample(
    sample_dir,
    image: np.ndarray,
    path_px,
    n_kernels: int = 10,
    meta: dict | None = None,
    *,
    scene: str | None = None,
    kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR,
    overwrite: bool = False,
    target_mask=None,
) -> Path:
    """Writes one sample (``rgb.png`` + ``demo.json``, + ``target_mask.png`` for a grasp
    sample), atomically.

    The DMP weights are fitted (least squares, ``rgb2dmp.system.dmp_path.fit_weights``) to the
    normalised path with its points at equally spaced phases. The files are written to a hidden
    sibling directory which is then renamed, so a crash never leaves a half-written sample.

    Args:
        sample_dir: ``DIR/<split>/<sample>``.
        image: RGB image, uint8, shape (480, 640, 3).
        path_px: path in pixels, shape (N, 2), N >= 3, at equally spaced phases, within
            `PATH_MARGIN` of the image, at least `MIN_PATH_LENGTH_PX` long; for a grasp
            sample (N, 3), the third column the yaw (rad, continuous: see the module
            docstring).
        n_kernels: K of the stored weights.
        meta: JSON-serialisable metadata (see the module docstring); ``task: "grasp"`` and
            ``target_kind`` make a grasp sample.
        scene: scene label; default ``"clutter"`` for a grasp sample, else
            ``"multi_grapebunch"`` if ``meta["n_bunches"] > 1``, else ``"single_grapebunch"``.
        kernel_width_factor: a_h of the fitted weights.
        overwrite: replace an existing sample directory instead of raising.
        target_mask: a grasp sample's target mask, bool or integer (nonzero = target), shape
            (480, 640), not empty; None for any other sample.

    Returns:
        ``sample_dir`` as a Path.

    Raises:
        InputError: on a wrongly shaped image or path, a path farther outside the image than
            `PATH_MARGIN` or shorter than `MIN_PATH_LENGTH_PX`, a path its fitted weights do
            not follow (`weights_mismatch`), a grasp sample without its kind or mask or with a
            yaw that jumps by more than pi, a mask for another sample, or if the sample exists
            and not ``overwrite``.
    """
    sample_dir = Path(sample_dir)
    h, w = IMAGE_SIZE_HW
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.shape != (h, w, 3):
        raise InputError(
            f"image must be uint8 with shape {(h, w, 3)}; got {image.dtype} {image.shape}"
        )
    meta = {} if meta is None else dict(meta)
    kind = sample_kind(meta)
    n_dofs = kind.n_dofs
    path_px = np.asarray(path_px, dtype=float)
    if path_px.ndim != 2 or path_px.shape[1] != n_dofs or len(path_px) < MIN_PATH_POINTS:
        raise InputError(
            f"path_px must have shape (N >= {MIN_PATH_POINTS}, {n_dofs}) ({kind.name} sample: "
            f"{', '.join(kind.dof_names)}); got {path_px.shape}"
        )
    if not np.all(np.isfinite(path_px)):
        raise InputError("path_px contains non-finite values (NaN or inf)")
    check_path_in_image(path_px, "path_px")
    check_path_length(path_px, "path_px")
    if kind.has_yaw:
        check_yaw_continuous(path_px[:, 2], "path_px")
    if kind.has_mask:
        _check_target_meta(meta, "meta")
        if target_mask is None:
            raise InputError(f"target_mask: a {kind.name} sample needs its target's mask")
        target_mask = check_target_mask(target_mask, IMAGE_SIZE_HW, "target_mask")
    elif target_mask is not None:
        raise InputError(
            f"target_mask is only for a {GRASP_KIND.name} sample (meta.task {GRASP_TASK!r})"
        )
    if scene is None:
        if kind is GRASP_KIND:
            scene = "clutter"
        else:
            many = int(meta.get("n_bunches", 1)) > 1
            scene = "multi_grapebunch" if many else "single_grapebunch"
    if sample_dir.exists() and not overwrite:
        raise InputError(f"sample_dir {sample_dir} exists (pass overwrite=True to replace it)")
    normalized = path_px / path_scale(n_dofs)
    weights = fit_weights(normalized.T, n_kernels, kernel_width_factor=kernel_width_factor)
    mismatch = weights_mismatch(weights, path_px, kernel_width_factor)
    if mismatch:
        raise InputError(
            f"path_px: its DMP fit with n_kernels = {n_kernels} lies {mismatch}; the reader "
            "would refuse the sample (give a smoother path or more kernels)"
        )
    demo = {
        "image_size_hw": [h, w],
        "scene": scene,
        "mp": {
            "n_kernels": int(n_kernels),
            "kernel_width_factor": float(kernel_width_factor),
            "centers": "linspace(0, 1, n_kernels)",
            "weights_normalized_xy": weights.tolist(),
        },
        "trajectory_px_xy": path_px.tolist(),
        "trajectory_normalized_xy": normalized.tolist(),
        "meta": meta,
    }
    text = json.dumps(demo, indent=1, allow_nan=False)
    sample_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = sample_dir.parent / f".{sample_dir.name}.tmp-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        if not cv2.imwrite(str(tmp / IMAGE_FILE), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
            raise InputError(f"sample_dir {sample_dir}: cv2 could not write {IMAGE_FILE}")
        grey = None if target_mask is None else np.where(target_mask, 255, 0).astype(np.uint8)
        if grey is not None and not cv2.imwrite(str(tmp / MASK_FILE), grey):
            raise InputError(f"sample_dir {sample_dir}: cv2 could not write {MASK_FILE}")
        (tmp / DEMO_FILE).write_text(text, encoding="utf-8")
        if sample_dir.exists():
            shutil.rmtree(sample_dir)
        os.replace(tmp, sample_dir)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    return sample_dir
