"""The torch Dataset of demonstration samples (`DemoDataset`): network inputs and normalised
paths, augmented online, for training and evaluation.

The samples are read through `rgb2dmp.system.samples` (the format),
`rgb2dmp.system.sample_kinds` (a sample's kind) and `rgb2dmp.system.sample_sets` (splits,
listing). A split is of one `SampleKind`; the kind chooses the items: a kind with a target mask
gives 4-channel images (`rgb2dmp.learned.grasp_input`), any other 3 (RGB) or 1 (grey); the path
has the kind's DoFs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np
import torch

from rgb2dmp.learned.grasp_input import grasp_channels, grasp_input
from rgb2dmp.learned.preprocess import center_crop_resize_matrix, warp
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import (
    IMAGE_SIZE_HW,
    SAMPLE_KINDS,
    SampleKind,
    path_scale,
    resample_path,
)
from rgb2dmp.system.sample_sets import dataset_roots, list_samples
from rgb2dmp.system.samples import DemoSample, load_sample
from rgb2dmp.system.viewpoint import augment_view, view_features

if TYPE_CHECKING:
    from rgb2dmp.learned.augment import Augmentation

__all__ = [
    "DemoDataset",
    "canonical_yaw",
    "checkpoint_kind",
    "input_channels",
    "sample_view_features",
]


def input_channels(kind: SampleKind, grayscale: bool = False) -> int:
    """Channels of the network input for samples of `kind`: 4 for a kind with a target mask
    (the RGB image with the target's disc, plus the disc: `rgb2dmp.learned.grasp_input`), else
    1 with `grayscale`, else 3."""
    if kind.has_mask:
        return 4
    return 1 if grayscale else 3


def checkpoint_kind(config: dict[str, Any]) -> SampleKind | None:
    """The sample kind a checkpoint's network reads: the one of its ``n_dofs`` whose input has
    its ``in_channels`` (`input_channels` under its ``grayscale``); None where no kind has."""
    for kind in SAMPLE_KINDS:
        channels = input_channels(kind, bool(config.get("grayscale")))
        if (kind.n_dofs, channels) == (config.get("n_dofs"), config.get("in_channels")):
            return kind
    return None


def canonical_yaw(path_px: np.ndarray) -> np.ndarray:
    """A grasp path (N, 3) with its yaw shifted by the multiple of 2 pi that puts its first
    point's yaw in [-pi, pi]; a 2-DoF path as it is. A yaw and the same yaw plus 2 pi are one
    direction, but not one regression target: a horizontal flip maps yaw to pi - yaw (an
    approach at -pi/2 to 3 pi / 2), so without this a flipped copy's label lies a full turn
    from the unflipped one's."""
    path_px = np.asarray(path_px, dtype=float)
    if path_px.shape[1] != 3:
        return path_px
    turns = np.round(path_px[0, 2] / (2.0 * math.pi))
    return np.c_[path_px[:, :2], path_px[:, 2] - turns * 2.0 * math.pi]


def _first_try(sample: DemoSample, where: str) -> bool:
    tries = sample.meta.get("tries")
    if isinstance(tries, bool) or not isinstance(tries, int) or tries < 1:
        raise InputError(
            f"sample {sample.name} in {where}: first_try_only needs meta.tries (the "
            f"demonstrator's attempts, an integer >= 1); got {tries!r}"
        )
    return tries == 1


def sample_view_features(sample: DemoSample) -> np.ndarray:
    """The view features of a sample's camera (`rgb2dmp.system.viewpoint.view_features`) from
    ``meta.camera`` {``fx``, ``fy``, ``cx``, ``cy``, ``X_WC``} and ``meta.task_plane``
    {``p_WP``, ``n_W``}, shape (3,).

    Raises:
        ValueError: naming the sample, when either is missing or malformed.
    """
    try:
        camera = sample.meta["camera"]
        intrinsics = tuple(float(camera[k]) for k in ("fx", "fy", "cx", "cy"))
        X_WC = np.asarray(camera["X_WC"], dtype=float)
        plane = sample.meta["task_plane"]
        size_wh = (sample.image.shape[1], sample.image.shape[0])
        return view_features(X_WC, intrinsics, size_wh, plane["p_WP"], plane["n_W"])
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(
            f"sample {sample.name}: view features need meta.camera {{fx, fy, cx, cy, X_WC}} "
            f"and meta.task_plane {{p_WP, n_W}}: {type(e).__name__}: {e}"
        ) from None


class DemoDataset(torch.utils.data.Dataset):
    """A split as a torch Dataset of network inputs and normalised paths, augmented online.

    All samples are loaded (and validated) once into memory. Item ``i`` is sample
    ``i % n_samples``; with ``copies`` > 1 each sample appears ``copies`` times per epoch, each
    with its own augmentation. The randomness of item ``i`` comes from
    ``numpy.random.default_rng([seed, epoch, i])`` only, so an epoch's items are the same
    whatever the number or order of DataLoader workers. Call ``set_epoch`` before iterating an
    epoch (with ``persistent_workers=False``, the default, workers copy the dataset at the start
    of each epoch and so see the new epoch).

    Args:
        root: dataset directory, or a sequence of them (their samples are pooled, in order).
        split: split name.
        n_points: N, points of the returned path (resampled with ``resample_path``).
        input_size: S, side of the square network input in pixels.
        augmentation: online augmentation, or None for the centre crop + resize only.
        copies: items per sample per epoch, >= 1.
        seed: base seed.
        grayscale: return one channel (luma) instead of RGB.
        first_try_only: keep only the samples whose demonstrator unveiled the stem at its first
            sweep (``meta["tries"] == 1``); a sample without ``tries`` is an error.
        view_features: also return each sample's view features (`sample_view_features`; a
            sample without its camera is an error), moved with the image by its augmentation
            (`rgb2dmp.system.viewpoint.augment_view`).

    A split's samples are of one kind (`kind`, a `rgb2dmp.system.sample_kinds.SampleKind`). Items
    are dicts: ``"image"`` uint8 tensor (C, S, S), C = `in_channels`: 3 (RGB) or 1 (the
    augmentation, centre crop and resize applied as one warp), or for a kind with a target
    mask 4 (`rgb2dmp.learned.grasp_input.grasp_channels` of the warped image and target mask);
    ``"path"`` float32 tensor (n, N), n the kind's DoFs: x / 640 and y / 480 in the original
    (uncropped) image frame after augmentation (and the yaw / (2 pi)); ``"index"``: int; with
    ``view_features``, ``"view"`` float32 tensor (3,).
    """

    def __init__(
        self,
        root,
        split: str,
        *,
        n_points: int = 50,
        input_size: int = 224,
        augmentation: Augmentation | None = None,
        copies: int = 1,
        seed: int = 0,
        grayscale: bool = False,
        first_try_only: bool = False,
        view_features: bool = False,
    ):
        super().__init__()
        if int(n_points) != n_points or n_points < 2:
            raise InputError(f"n_points must be an integer >= 2; got {n_points}")
        if int(input_size) != input_size or input_size < 1:
            raise InputError(f"input_size must be an integer >= 1; got {input_size}")
        if int(copies) != copies or copies < 1:
            raise InputError(f"copies must be an integer >= 1; got {copies}")
        if augmentation is not None and not callable(augmentation):
            raise InputError(f"augmentation must be an Augmentation or None; got {augmentation!r}")
        self.roots = dataset_roots(root)
        self.split = split
        self.n_points = int(n_points)
        self.input_size = int(input_size)
        self.augmentation = augmentation
        self.copies = int(copies)
        self.seed = int(seed)
        self.grayscale = bool(grayscale)
        self.epoch = 0
        self.samples = [load_sample(d) for r in self.roots for d in list_samples(r, split)]
        where = ", ".join(str(r / split) for r in self.roots)
        if first_try_only:
            self.samples = [s for s in self.samples if _first_try(s, where)]
        if not self.samples:
            kept = " at their first try" if first_try_only else ""
            raise InputError(f"split {split!r}: no samples{kept} in {where}")
        first = self.samples[0]
        self.kind = first.kind
        odd = [s for s in self.samples if s.kind != self.kind]
        if odd:
            raise InputError(
                f"split {split!r} in {where} mixes sample kinds: {first.name} is of kind "
                f"{self.kind.name}, {odd[0].name} of kind {odd[0].kind.name}"
            )
        if self.kind.has_mask and self.grayscale:
            raise InputError(
                f"split {split!r}: {self.kind.name} samples need RGB (4 channels with their "
                "target mask), not grey"
            )
        if self.kind.has_mask and view_features:
            raise InputError(
                f"split {split!r}: view features (--view-features) are for samples without a "
                f"target mask; these are {self.kind.name} samples"
            )
        self.views = None
        if view_features:
            self.views = np.stack([sample_view_features(s) for s in self.samples])
        h, w = IMAGE_SIZE_HW
        self._scale_xy = np.array([w, h], dtype=float)
        self._path_scale = path_scale(self.n_dofs)
        self._crop = center_crop_resize_matrix(h, w, self.input_size)

    @property
    def n_samples(self) -> int:
        return len(self.samples)

    @property
    def n_dofs(self) -> int:
        """n of every path: the kind's DoFs."""
        return self.kind.n_dofs

    @property
    def in_channels(self) -> int:
        """C of every item's image (`input_channels`)."""
        return input_channels(self.kind, self.grayscale)

    def set_epoch(self, epoch: int) -> None:
        """Selects the epoch whose augmentations ``__getitem__`` draws."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return self.n_samples * self.copies

    def __getitem__(self, index: int) -> dict:
        index = int(index)
        if not 0 <= index < len(self):
            raise IndexError(f"index {index} out of range for a dataset of {len(self)}")
        sample = self.samples[index % self.n_samples]
        matrix = None
        if self.augmentation is None and self.kind.has_mask:
            image = grasp_input(sample.image, sample.target_mask, self._crop, self.input_size)
            path_px = sample.path_px
        elif self.augmentation is None:
            image = warp(sample.image, self._crop, self.input_size)
            path_px = sample.path_px
        else:
            rng = np.random.default_rng([self.seed, self.epoch, index])
            image, path_px, *rest = self.augmentation(
                sample.image,
                sample.path_px,
                rng,
                multi_target=sample.multi_target,
                output_size=self.input_size,
                return_matrix=True,
                mask=sample.target_mask,
            )
            matrix = rest[-1]
            if self.kind.has_mask:
                try:
                    image = grasp_channels(image, rest[0])
                except InputError as e:  # a target too small to survive the resize
                    raise InputError(f"sample {sample.name}, item {index}: {e}") from None
        if self.grayscale:
            image = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)[:, :, None]
        path = resample_path(canonical_yaw(path_px), self.n_points) / self._path_scale
        item = {
            "image": torch.from_numpy(np.ascontiguousarray(image.transpose(2, 0, 1))),
            "path": torch.from_numpy(np.ascontiguousarray(path.T, dtype=np.float32)),
            "index": index,
        }
        if self.views is not None:
            view = self.views[index % self.n_samples]
            if matrix is not None:
                view = augment_view(view, matrix, self._scale_xy)
            item["view"] = torch.from_numpy(view.astype(np.float32))
        return item
