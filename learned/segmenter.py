"""Semantic segmentation of the clutter table: which pixels show a mug, can, box, ball or another
object, from the RGB image alone; the grasp task takes its target's mask from it.

The network is a small U-Net trained from scratch (no pretrained weights; nothing downloads):

    image (B, 3, h, w), uint8 or [0, 1] float, h and w multiples of 16
      -> stem: 3 x 3 convolution of stride 2 (BatchNorm, ReLU), ``stem`` channels
      -> encoder: four levels of two 3 x 3 convolutions (BatchNorm, ReLU) of ``widths``
         channels, 2 x 2 max-pool between them (at 1/2, 1/4, 1/8, 1/16 of the input)
      -> decoder: 2 x 2 transposed convolution up, concatenation with the encoder's level,
         two 3 x 3 convolutions, back to 1/2 of the input
      -> 1 x 1 convolution to len(CLASSES) logits, bilinearly upsampled to (h, w).

The stride-2 stem is what makes it trainable on a 2-core CPU: the full-resolution level of a
plain U-Net costs most of its time (docs/experiments.md gives the training throughputs), while
the objects stay 10 px or more in radius on the half-resolution grid (a 3.3 cm ball seen from
1 m is about 20 px in radius in the 640 x 480 image).

`Segmenter` runs a trained network on camera images (`predict`: the class of every pixel at the
image's size) and gives a target's mask (`target_mask`: the largest connected component of the
pixels of its kind, OpenCV).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812 (torch's convention)
from torch.nn.utils.fusion import fuse_conv_bn_eval

from rgb2dmp.learned.network_base import NetworkBase, double_conv
from rgb2dmp.learned.resnet_dmp import IMAGENET_MEAN, IMAGENET_STD, normalize_image
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.target_kinds import TARGET_KINDS, check_target_kind

__all__ = [
    "CLASSES",
    "DEFAULT_INPUT_HW",
    "KINDS",
    "OTHER_CLASS",
    "Segmenter",
    "SegmenterUNet",
    "class_of_kind",
    "largest_component",
    "resize_image",
    "unet_segmenter",
]

CLASSES = ("background", *TARGET_KINDS, "other")
"""The classes, by index: 0 the table, the robots and anything that is not an object, 1-4 the
kinds a target can be, 5 any other object (bottle, block, book)."""
KINDS = TARGET_KINDS
"""The kinds a target is named by (`rgb2dmp.system.target_kinds`), classes 1 to 4."""
OTHER_CLASS = len(CLASSES) - 1
"""The class of objects of another kind."""
DEFAULT_INPUT_HW = (240, 320)
"""(height, width) the 640 x 480 camera images are resized to: half their size."""
_DOWNSAMPLING = 16
"""The input's sides must be multiples of this (the stem and three max-pools)."""


def class_of_kind(kind: str) -> int:
    """The class index of an object kind: its index in CLASSES for a target kind, else
    OTHER_CLASS."""
    return CLASSES.index(kind) if kind in KINDS else OTHER_CLASS


def resize_image(rgb: np.ndarray, input_hw: Sequence[int]) -> np.ndarray:
    """An image resized to (height, width) `input_hw` (area interpolation), uint8 kept."""
    h, w = int(input_hw[0]), int(input_hw[1])
    if rgb.shape[:2] == (h, w):
        return np.ascontiguousarray(rgb)
    return cv2.resize(np.ascontiguousarray(rgb), (w, h), interpolation=cv2.INTER_AREA)


class _UNetTrunk(nn.Module):
    """Stem, encoder and decoder (see the module docstring): (B, 3, h, w) normalised ->
    (B, widths[0], h / 2, w / 2) features."""

    def __init__(self, stem: int, widths: Sequence[int]):
        super().__init__()
        self.stem = nn.Sequential(
            nn.Conv2d(3, stem, 3, stride=2, padding=1, bias=False),
            nn.BatchNorm2d(stem),
            nn.ReLU(inplace=True),
        )
        channels = [stem, *widths]
        self.down = nn.ModuleList(
            double_conv(channels[i], channels[i + 1]) for i in range(len(widths))
        )
        self.up = nn.ModuleList(
            nn.ConvTranspose2d(widths[i + 1], widths[i], 2, stride=2)
            for i in reversed(range(len(widths) - 1))
        )
        self.decode = nn.ModuleList(
            double_conv(2 * widths[i], widths[i]) for i in reversed(range(len(widths) - 1))
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.stem(x)
        skips = []
        for i, level in enumerate(self.down):
            if i:
                skips.append(x)
                x = F.max_pool2d(x, 2)
            x = level(x)
        for up, decode in zip(self.up, self.decode, strict=True):
            x = decode(torch.cat([up(x), skips.pop()], 1))
        return x


class SegmenterUNet(NetworkBase):
    """Image (B, 3, h, w) uint8 or [0, 1] float -> logits (B, len(CLASSES), h, w).

    The trunk runs through `NetworkBase.run_trunk` (channels-last, bfloat16 where asked;
    `for_inference("folded")` folds its BatchNorms).

    Args:
        stem: channels of the stride-2 stem.
        widths: channels of the four encoder levels.

    Raises:
        ValueError: widths not four positive integers, or stem not a positive integer.
    """

    def __init__(self, stem: int = 16, widths: Sequence[int] = (16, 32, 64, 128)):
        super().__init__()
        widths = list(widths)
        if len(widths) != 4 or any(int(c) != c or c < 1 for c in [stem, *widths]):
            raise ValueError(
                f"stem and widths must be positive integers, widths four of them; got {stem}, "
                f"{widths}"
            )
        self.stem_channels, self.widths = int(stem), [int(c) for c in widths]
        self.trunk = _UNetTrunk(self.stem_channels, self.widths)
        self.head = nn.Conv2d(self.widths[0], len(CLASSES), 1)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1))

    def fold_batchnorm(self) -> None:
        """Folds every BatchNorm into the convolution before it, in place (eval statistics)."""
        if self.training:
            raise ValueError("fold_batchnorm needs eval mode (it folds the running statistics)")
        blocks = [self.trunk.stem, *self.trunk.down, *self.trunk.decode]
        for block in blocks:
            for i in range(0, len(block), 3):
                block[i], block[i + 1] = fuse_conv_bn_eval(block[i], block[i + 1]), nn.Identity()

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        if image.ndim != 4 or image.shape[1] != 3:
            raise ValueError(f"image must have shape (B, 3, H, W); got {tuple(image.shape)}")
        h, w = image.shape[-2:]
        if h % _DOWNSAMPLING or w % _DOWNSAMPLING:
            raise ValueError(f"image height and width must be multiples of 16; got {h} x {w}")
        x = normalize_image(image, self.mean, self.std)
        logits = self.head(self.run_trunk(self.trunk, x))
        return F.interpolate(logits, size=(h, w), mode="bilinear", align_corners=False)


def unet_segmenter(**kwargs: Any) -> SegmenterUNet:
    """The segmentation U-Net (see the module docstring); keyword arguments as
    `SegmenterUNet`."""
    return SegmenterUNet(**kwargs)


def largest_component(mask: np.ndarray) -> np.ndarray | None:
    """The largest 8-connected component of a boolean mask, or None when it is empty."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), 8)
    if count < 2:
        return None
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


class Segmenter:
    """A trained segmentation network and the input size it was trained at.

    Args:
        model: the network (used in eval mode).
        input_hw: (height, width) the images are resized to.
    """

    def __init__(self, model: nn.Module, input_hw: Sequence[int]):
        self.model = model.eval()
        self.input_hw = (int(input_hw[0]), int(input_hw[1]))

    def logits(self, inputs: torch.Tensor, out_hw: Sequence[int]) -> torch.Tensor:
        """Logits (B, len(CLASSES), H, W) at `out_hw` of resized images (B, 3, h, w) uint8."""
        with torch.no_grad():
            logits = self.model(inputs)
            return F.interpolate(logits, size=tuple(out_hw), mode="bilinear", align_corners=False)

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        """The class index of every pixel of an RGB image, uint8, shape (H, W) of the image.

        Args:
            rgb: uint8, shape (H, W, 3).
        """
        rgb = np.asarray(rgb)
        if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
            raise InputError(f"rgb must be uint8 of shape (H, W, 3); got {rgb.dtype} {rgb.shape}")
        x = torch.from_numpy(resize_image(rgb, self.input_hw).transpose(2, 0, 1).copy())[None]
        return self.logits(x, rgb.shape[:2])[0].argmax(0).to(torch.uint8).numpy()

    def target_mask(self, rgb: np.ndarray, kind: str, ignore=None) -> np.ndarray | None:
        """The mask of the object of `kind` in an RGB image: the largest connected component of
        the pixels predicted as that kind, less the `ignore` pixels (`look`'s first half).

        Args:
            rgb: uint8, shape (H, W, 3) (the camera's 480 x 640).
            kind: one of KINDS.
            ignore: bool (H, W) of pixels no object is looked for in (e.g. the robot's own
                body), or None.

        Returns:
            bool, shape (H, W), or None when no pixel is of that kind.

        Raises:
            InputError: `kind` is not one of KINDS (the message lists them), `rgb` is not an
                RGB uint8 image, or `ignore` is not a mask of its size.
        """
        return self.look(rgb, kind, ignore)[0]

    def look(self, rgb: np.ndarray, kind: str, ignore=None) -> tuple[np.ndarray | None, np.ndarray]:
        """The target's mask (as `target_mask`) and the occupied pixels (any object, and the
        `ignore` pixels: nothing is known of what they hide), from one prediction.

        Returns:
            (target mask or None, occupied bool (H, W)).

        Raises:
            InputError: as `target_mask`.
        """
        check_target_kind(kind, "kind")
        classes = self.predict(rgb)
        candidates = classes == CLASSES.index(kind)
        occupied = classes != CLASSES.index("background")
        if ignore is not None:
            ignore = np.asarray(ignore)
            if ignore.shape != candidates.shape:
                raise InputError(
                    f"ignore must be a mask of the image's {candidates.shape}; got {ignore.shape}"
                )
            candidates &= ~ignore.astype(bool)
            occupied |= ignore.astype(bool)
        return largest_component(candidates), occupied
