"""The grasp network's input (paper Section V-B): the target's mask -> its minimum enclosing
circle -> the RGB image with that disc masked out, plus the disc as a fourth channel.

Everything happens at the network's input resolution, after the centre crop + resize of
`rgb2dmp.learned.preprocess` (the same matrix and `warp` as the 3-channel input): the colour
image is warped linearly, the target mask by nearest neighbour (`warp_target`), and the circle
is fitted to the warped mask. Training does the same after its augmentation (which warps image
and mask with one matrix, `rgb2dmp.learned.augment`), so a raw training item and the input of
the perception system are the same bytes, and an augmented disc is a circle, never a warped
ellipse.

The disc: every pixel whose centre lies within r + 0.5 px of the centre c of
``cv2.minEnclosingCircle`` over the mask's pixel centres (the half pixel covers each mask
pixel's square and rounding). Inside it the RGB channels are set to `DISC_FILL`; the fourth
channel is 255 inside, 0 outside.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch

from rgb2dmp.learned.preprocess import center_crop_resize_matrix, warp
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import check_target_mask

__all__ = [
    "DISC_FILL",
    "disc_mask",
    "enclosing_circle",
    "grasp_channels",
    "grasp_input",
    "grasp_network_input",
    "target_point",
    "target_visible",
    "warp_target",
]

DISC_FILL = (124, 116, 104)
"""RGB (uint8) of the masked-out disc: the ImageNet mean the network normalises by
(`rgb2dmp.learned.resnet_dmp.IMAGENET_MEAN` x 255), so the disc enters the network as about 0
in every colour channel: no colour at all, its place given by the fourth channel."""


def enclosing_circle(mask) -> tuple[float, float, float]:
    """The minimum enclosing circle of a mask's pixel centres (``cv2.minEnclosingCircle``).

    Args:
        mask: bool or integer array, shape (H, W), nonzero = target.

    Returns:
        (cx, cy, r): centre x, y and radius in pixels (x right, y down, pixel centres at
        integers).

    Raises:
        InputError: `mask` is not 2-D or is empty.
    """
    (cx, cy), r = cv2.minEnclosingCircle(_target_pixels(mask))
    return float(cx), float(cy), float(r)


def target_point(mask) -> np.ndarray:
    """The target pixel nearest the centre of the mask's enclosing circle, (x, y) px, float,
    shape (2,): a point on the target even where its mask is not convex.

    Raises:
        InputError: `mask` is not 2-D or is empty.
    """
    pixels = _target_pixels(mask)
    (cx, cy), _ = cv2.minEnclosingCircle(pixels)
    xy = pixels.astype(float)
    return xy[np.argmin((xy[:, 0] - cx) ** 2 + (xy[:, 1] - cy) ** 2)]


def _target_pixels(mask) -> np.ndarray:
    """The (x, y) of a mask's nonzero pixels, int32, shape (M, 2) (``cv2.findNonZero``)."""
    m = np.asarray(mask)
    if m.ndim != 2:
        raise InputError(f"mask must have shape (H, W); got {m.shape}")
    m = check_target_mask(m, m.shape)
    return cv2.findNonZero(m.view(np.uint8))


def disc_mask(shape_hw: tuple[int, int], circle: tuple[float, float, float]) -> np.ndarray:
    """bool (H, W): the pixels whose centres lie within r + 0.5 of the circle's centre."""
    cx, cy, r = circle
    yy, xx = np.ogrid[: shape_hw[0], : shape_hw[1]]
    return (xx - cx) ** 2 + (yy - cy) ** 2 <= (r + 0.5) ** 2


def warp_target(mask, matrix: np.ndarray, size) -> np.ndarray:
    """A target mask under a 3x3 source -> output pixel matrix, by nearest neighbour, outside
    the source not target.

    Args:
        mask: shape (H, W), nonzero = target.
        matrix: 3x3, source pixels -> output pixels.
        size: S for a square output, or the output's (width, height).

    Returns:
        bool, shape (S, S) or (height, width).
    """
    m = np.ascontiguousarray(np.asarray(mask) != 0, dtype=np.uint8)
    size_wh = (int(size), int(size)) if np.isscalar(size) else tuple(int(v) for v in size)
    out = cv2.warpPerspective(
        m, matrix, size_wh, flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT
    )
    return out != 0


def grasp_channels(rgb: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The 4 channels at one resolution: `rgb` with the target's disc set to DISC_FILL, and
    the disc (255 inside, 0 outside).

    Args:
        rgb: uint8, shape (H, W, 3).
        target: the target mask at the same resolution, shape (H, W), nonzero = target.

    Returns:
        uint8, shape (H, W, 4).

    Raises:
        InputError: a wrongly shaped or empty `target`.
    """
    target = check_target_mask(target, rgb.shape[:2], "target mask")
    disc = disc_mask(rgb.shape[:2], enclosing_circle(target))
    out = np.empty(rgb.shape[:2] + (4,), np.uint8)
    out[:, :, :3] = rgb
    out[disc, :3] = DISC_FILL
    out[:, :, 3] = np.where(disc, 255, 0)
    return out


def grasp_input(rgb: np.ndarray, mask, matrix: np.ndarray, size: int) -> np.ndarray:
    """The 4 channels of a full image under a source -> network-input matrix (the centre crop
    + resize, `center_crop_resize_matrix`): `warp` of the image, `warp_target` of the mask,
    then `grasp_channels`.

    Args:
        rgb: uint8, shape (H, W, 3).
        mask: the target's mask in `rgb`, shape (H, W), nonzero = target.
        matrix: 3x3, pixels of `rgb` -> pixels of the (size x size) input.
        size: S.

    Returns:
        uint8, shape (S, S, 4).

    Raises:
        InputError: a mask of another shape than the image's, an empty mask, or one whose
            target lies outside the crop.
    """
    rgb = np.asarray(rgb)
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise InputError(f"rgb must be uint8 with shape (H, W, 3); got {rgb.dtype} {rgb.shape}")
    mask = check_target_mask(mask, rgb.shape[:2])
    target = warp_target(mask, matrix, size)
    if not target.any():
        raise InputError("mask: the target lies outside the network's centre crop")
    return grasp_channels(warp(rgb, matrix, size), target)


def target_visible(mask, input_size: int) -> bool:
    """Whether a mask has a target pixel inside the network's centre crop at `input_size`
    (what `grasp_network_input` needs)."""
    m = np.asarray(mask)
    if m.ndim != 2 or not m.any():
        return False
    crop = center_crop_resize_matrix(m.shape[0], m.shape[1], int(input_size))
    return bool(warp_target(m, crop, int(input_size)).any())


def grasp_network_input(rgb: np.ndarray, mask, input_size: int) -> torch.Tensor:
    """The network input for one image and its target mask, exactly as a raw training item.

    Args:
        rgb: RGB image, uint8, shape (H, W, 3), any size.
        mask: the target's mask, shape (H, W), nonzero = target.
        input_size: S, the checkpoint's input size.

    Returns:
        uint8 tensor, shape (1, 4, S, S).

    Raises:
        InputError: see `grasp_input`.
    """
    h, w = np.shape(rgb)[:2]
    size = int(input_size)
    x = grasp_input(rgb, mask, center_crop_resize_matrix(h, w, size), size)
    return torch.from_numpy(np.ascontiguousarray(x.transpose(2, 0, 1))).unsqueeze(0)
