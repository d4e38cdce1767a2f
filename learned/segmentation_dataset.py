"""Segmentation data sets: per sample a camera image, its class mask and its object mask (PNG)
with a JSON record, written by ``rgb2dmp generate-segmentation`` from Drake's label images.

Layout: ``DIR/<split>/<sample>/`` (splits ``train``, ``dev``, ``test``; sample folders whose
name starts with "." are ignored) holding

  ================  ==========================================================================
  file              content
  ================  ==========================================================================
  ``rgb.png``       the camera image, 640 x 480 (W x H), 8-bit RGB.
  ``mask.png``      8-bit, one channel: the class index of each pixel
                    (`rgb2dmp.learned.segmenter.CLASSES`: 0 background, 1-4 the target kinds,
                    5 any other object).
  ``objects.png``   8-bit, one channel: 0 where no object is seen, k + 1 where the k-th entry
                    of ``objects`` in ``sample.json`` is.
  ``sample.json``   ``seed`` (the scene seed), ``split``, ``kinds_present`` (sorted kinds
                    with at least one visible pixel), ``objects`` (list of {``name``,
                    ``kind``, ``class``, ``pixels``}), ``target`` ({``name``, ``kind``}),
                    ``classes`` (the class names), ``image_size_hw``, ``viewpoint``,
                    ``camera`` ({``fx``, ``fy``, ``cx``, ``cy``} in pixels, ``X_WC`` the 4 x 4
                    pose of camera C in world W, m), ``robot_pixels`` (pixels of the tool
                    arm and its gripper).
  ================  ==========================================================================

A sample is written into a hidden folder that is then renamed, so an interrupted write never
looks like a sample. The reader validates sizes, dtypes, class indices and the JSON and raises
`rgb2dmp.system.errors.InputError` naming the sample folder.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch

from rgb2dmp.learned.segmenter import CLASSES, resize_image
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import IMAGE_SIZE_HW
from rgb2dmp.system.sample_sets import dataset_roots, hash_sample_files, list_samples

__all__ = [
    "IMAGE_SIZE_HW",
    "SAMPLE_FILES",
    "SegmentationSplit",
    "is_complete_sample",
    "read_segmentation_sample",
    "segmentation_data_hash",
    "write_segmentation_sample",
]

RGB_FILE, MASK_FILE, OBJECTS_FILE, SAMPLE_FILE = "rgb.png", "mask.png", "objects.png", "sample.json"
SAMPLE_FILES = (RGB_FILE, MASK_FILE, OBJECTS_FILE, SAMPLE_FILE)
"""A sample's files."""


def _write_png(path: Path, image: np.ndarray) -> None:
    if not cv2.imwrite(str(path), image):
        raise InputError(f"{path}: cv2 could not write the PNG")


def write_segmentation_sample(
    sample_dir: str | Path,
    rgb: np.ndarray,
    mask: np.ndarray,
    objects: np.ndarray,
    record: dict[str, Any],
) -> Path:
    """Writes one sample (see the module docstring) into a hidden sibling folder renamed to
    `sample_dir` at the end (replacing one there), so an interrupted write leaves no sample.

    Args:
        sample_dir: ``DIR/<split>/<sample>`` (created).
        rgb: the image, uint8, shape (480, 640, 3).
        mask: class indices, uint8, shape (480, 640), each < len(CLASSES).
        objects: object indices, uint8, shape (480, 640): 0 none, k + 1 ``record["objects"][k]``.
        record: the JSON object of ``sample.json``.

    Raises:
        InputError: wrongly shaped or typed arrays, class or object indices out of range.
    """
    h, w = IMAGE_SIZE_HW
    checks = (("rgb", rgb, (h, w, 3)), ("mask", mask, (h, w)), ("objects", objects, (h, w)))
    for name, array, shape in checks:
        if array.dtype != np.uint8 or array.shape != shape:
            raise InputError(
                f"{name} must be uint8 of shape {shape}; got {array.dtype} {array.shape}"
            )
    if mask.max() >= len(CLASSES) or objects.max() > len(record["objects"]):
        raise InputError("mask or objects holds an index beyond CLASSES or record['objects']")
    sample_dir = Path(sample_dir)
    sample_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = sample_dir.parent / f".{sample_dir.name}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        _write_png(tmp / RGB_FILE, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        _write_png(tmp / MASK_FILE, mask)
        _write_png(tmp / OBJECTS_FILE, objects)
        (tmp / SAMPLE_FILE).write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
        shutil.rmtree(sample_dir, ignore_errors=True)
        os.replace(tmp, sample_dir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return sample_dir


def _fail(sample_dir: Path, what: str) -> InputError:
    return InputError(f"segmentation sample {sample_dir}: {what}")


def _read_record(sample_dir: Path) -> dict[str, Any]:
    path = sample_dir / SAMPLE_FILE
    if not path.is_file():
        raise _fail(sample_dir, f"missing {SAMPLE_FILE}")
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise _fail(sample_dir, f"{SAMPLE_FILE} is not valid JSON ({error})") from None
    if not isinstance(record, dict) or not isinstance(record.get("objects"), list):
        raise _fail(sample_dir, f"{SAMPLE_FILE} must be an object with a list 'objects'")
    if record.get("classes") != list(CLASSES):
        raise _fail(sample_dir, f"classes {record.get('classes')} are not {list(CLASSES)}")
    return record


def is_complete_sample(sample_dir: str | Path) -> bool:
    """True when the folder holds every file and a readable ``sample.json``."""
    sample_dir = Path(sample_dir)
    if not all((sample_dir / name).is_file() for name in SAMPLE_FILES):
        return False
    try:
        _read_record(sample_dir)
    except InputError:
        return False
    return True


def _read_png(sample_dir: Path, name: str, flags: int, shape: tuple[int, ...]) -> np.ndarray:
    image = cv2.imread(str(sample_dir / name), flags)
    if image is None:
        raise _fail(sample_dir, f"missing or unreadable {name}")
    if image.dtype != np.uint8 or image.shape != shape:
        raise _fail(sample_dir, f"{name} must be uint8 of shape {shape}; got {image.shape}")
    return image


def read_segmentation_sample(sample_dir: str | Path):
    """One sample: (rgb (480, 640, 3), mask (480, 640), objects (480, 640), record).

    Raises:
        InputError: a missing or unreadable file, a wrong size, indices out of range.
    """
    sample_dir = Path(sample_dir)
    record = _read_record(sample_dir)
    h, w = IMAGE_SIZE_HW
    bgr = _read_png(sample_dir, RGB_FILE, cv2.IMREAD_COLOR, (h, w, 3))
    mask = _read_png(sample_dir, MASK_FILE, cv2.IMREAD_UNCHANGED, (h, w))
    objects = _read_png(sample_dir, OBJECTS_FILE, cv2.IMREAD_UNCHANGED, (h, w))
    if mask.max() >= len(CLASSES):
        raise _fail(sample_dir, f"{MASK_FILE} holds class {mask.max()} >= {len(CLASSES)}")
    if objects.max() > len(record["objects"]):
        raise _fail(sample_dir, f"{OBJECTS_FILE} holds object {objects.max()} beyond 'objects'")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), mask, objects, record


def segmentation_data_hash(root, splits) -> str:
    """sha256 (hex) over the relative names and bytes of every sample file of the splits, of
    one data set or of a sequence of them (`rgb2dmp.system.sample_sets.hash_sample_files`)."""
    return hash_sample_files(root, splits, lambda sample_dir: SAMPLE_FILES)


@dataclass
class SegmentationSplit:
    """One split in memory.

    Attributes:
        names: the sample folders' names (``<data set>/<sample>`` when read from several).
        inputs: the images resized to the network's input, uint8, shape (N, 3, h, w).
        labels: the class masks resized alike (nearest), int64, shape (N, h, w).
        masks: the full-size class masks, uint8, shape (N, 480, 640) (None unless `full`).
        objects: the full-size object masks, uint8, shape (N, 480, 640) (None unless `full`).
        records: the ``sample.json`` objects.
    """

    names: list[str]
    inputs: torch.Tensor
    labels: torch.Tensor
    masks: np.ndarray | None
    objects: np.ndarray | None
    records: list[dict[str, Any]]

    @classmethod
    def load(cls, root, split: str, input_hw: tuple[int, int], *, full: bool = True):
        """Reads every sample of `split` of one data set, or of a sequence of them in order
        (`full`: keep the full-size masks too).

        Raises:
            InputError: no samples, or a sample the reader refuses.
        """
        roots = dataset_roots(root)
        dirs = [d for r in roots for d in list_samples(r, split)]
        if not dirs:
            raise InputError(f"split {split!r} of {root} holds no samples")
        inputs, labels, masks, objects, records = [], [], [], [], []
        hw = (int(input_hw[0]), int(input_hw[1]))
        for sample_dir in dirs:
            rgb, mask, obj, record = read_segmentation_sample(sample_dir)
            inputs.append(resize_image(rgb, hw).transpose(2, 0, 1))
            labels.append(cv2.resize(mask, hw[::-1], interpolation=cv2.INTER_NEAREST))
            if full:
                masks.append(mask)
                objects.append(obj)
            records.append(record)
        return cls(
            names=[f"{d.parent.parent.name}/{d.name}" if len(roots) > 1 else d.name for d in dirs],
            inputs=torch.from_numpy(np.stack(inputs)),
            labels=torch.from_numpy(np.stack(labels).astype(np.int64)),
            masks=np.stack(masks) if full else None,
            objects=np.stack(objects) if full else None,
            records=records,
        )

    def __len__(self) -> int:
        return len(self.names)
