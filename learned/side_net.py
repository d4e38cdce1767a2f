"""The neighbours' side: a small CNN that sees where the other leaves hinge beside the stem.

The demonstrator's rule "neighbours"
(`rgb2dmp.diagrams.unveil.demonstrator.neighbour_hinge_balance`) sweeps towards the side on
which more of the leaves not hung over the target stem hinge within 8 cm of its bottom, and by
the rule "camera" where as many hinge on either side. A two-sided
Resnet-DMP (`rgb2dmp.learned.view_head`) chooses its side from the path's start and the
viewpoint only, which cannot tell where those hinges are; its 128 px input shows a hinge in a
few pixels. This network looks at a metric window of the full camera image around the path's
start instead and classifies the balance's sign:

    window: SIDE_WINDOW_M metres to each side of the start, SIDE_WINDOW_UP_M above it and
            SIDE_WINDOW_DOWN_M below (on the task plane, scaled by fx / distance, the camera's
            focal length in pixels over its distance to the plane), resampled to
            SIDE_CROP_HW pixels;
    logits: (left, none, right) = more hinges on image left, as many on both, more on right.

It is mirror-equivariant by construction: the logits of a window are averaged with the
class-swapped logits of its mirror, so a mirrored scene gets exactly the mirrored answer (the
balance of a mirrored scene is the negated balance).

`side_from_logits` combines it with the path network: the side of the class it predicts, or the
path network's own side where it predicts "none" or is less sure than a probability chosen on
the dev split (`rgb2dmp train-side`).
"""

from __future__ import annotations

import cv2
import numpy as np
import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from rgb2dmp.learned.network_base import NetworkBase, double_conv
from rgb2dmp.learned.resnet_dmp import IMAGENET_MEAN, IMAGENET_STD, normalize_image

__all__ = [
    "SIDE_CLASSES",
    "SIDE_CROP_HW",
    "SIDE_WINDOW_DOWN_M",
    "SIDE_WINDOW_M",
    "SIDE_WINDOW_UP_M",
    "NeighbourSideNet",
    "balance_class",
    "side_crop",
    "side_crop_matrix",
    "side_from_logits",
]

SIDE_WINDOW_M = 0.16
"""Half width of the window (m on the task plane): twice the rule's reach of 0.08 m."""
SIDE_WINDOW_UP_M = 0.16
"""How far the window reaches above the path's start (m): the cane and its leaves' hinges."""
SIDE_WINDOW_DOWN_M = 0.04
"""How far the window reaches below the path's start (m)."""
SIDE_CROP_HW = (100, 160)
"""The window's size as the network sees it (pixels, height and width)."""
SIDE_CLASSES = ("left", "none", "right")
"""The classes: more of the other leaves hinge on image left, as many on either side, right."""


def balance_class(balance: int) -> int:
    """The class index (`SIDE_CLASSES`) of a neighbour hinge balance (right minus left)."""
    if isinstance(balance, bool) or int(balance) != balance:
        raise ValueError(f"balance must be an integer; got {balance!r}")
    return 1 + (balance > 0) - (balance < 0)


def side_crop_matrix(start_px, fx_px: float, distance_m: float) -> np.ndarray:
    """The 2 x 3 affine map from camera image pixels to window pixels.

    Args:
        start_px: the path's start (x right, y down), pixels of the camera image.
        fx_px: the camera's focal length (pixels).
        distance_m: the camera's distance to the task plane (m).
    """
    x, y = (float(v) for v in np.asarray(start_px, dtype=float).reshape(2))
    fx, d = float(fx_px), float(distance_m)
    if not (np.isfinite([x, y, fx, d]).all() and fx > 0 and d > 0):
        raise ValueError(
            f"start_px must be finite and fx_px, distance_m > 0; got {start_px}, {fx_px}, "
            f"{distance_m}"
        )
    h, w = SIDE_CROP_HW
    m_per_px = d / fx
    sx = w / (2 * SIDE_WINDOW_M / m_per_px)
    sy = h / ((SIDE_WINDOW_UP_M + SIDE_WINDOW_DOWN_M) / m_per_px)
    left, top = x - SIDE_WINDOW_M / m_per_px, y - SIDE_WINDOW_UP_M / m_per_px
    # Pixel centres at integers: window u = (x' - left) * sx - 0.5, so the start's pixel lies
    # on the window's centre line and the window's edges are the metric window's.
    return np.array([[sx, 0.0, -left * sx - 0.5], [0.0, sy, -top * sy - 0.5]])


def side_crop(rgb: np.ndarray, start_px, fx_px: float, distance_m: float) -> np.ndarray:
    """The window of an RGB image (uint8 (H, W, 3)) around a path's start: uint8
    (SIDE_CROP_HW, 3); outside the image black."""
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be uint8 with shape (H, W, 3); got {rgb.dtype} {rgb.shape}")
    h, w = SIDE_CROP_HW
    return cv2.warpAffine(
        np.ascontiguousarray(rgb),
        side_crop_matrix(start_px, fx_px, distance_m),
        (w, h),
        flags=cv2.INTER_AREA,
        borderMode=cv2.BORDER_CONSTANT,
    )


def _block(c_in: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(*double_conv(c_in, c_out), nn.MaxPool2d(2))


class NeighbourSideNet(NetworkBase):
    """Window (B, 3, 100, 160) uint8 or [0, 1] float -> logits (B, 3) for `SIDE_CLASSES`.

    Four conv blocks (two 3 x 3 convolutions, BatchNorm, ReLU, 2 x 2 max-pool; 24, 48, 96, 128
    channels) keep a 6 x 10 grid, so the head knows where in the window a hinge is; then dropout,
    a hidden layer of 64 and the 3 logits, averaged with the mirror's (see the module docstring).
    The blocks are the trunk of `NetworkBase`: ``for_inference("folded-bfloat16")`` runs them
    folded, channels-last and in bfloat16 (about 3 times faster on a CPU with AMX, several
    times slower on one without: `rgb2dmp.learned.network_base`).

    Args:
        width: channels of the first block (the others scale with it).
        dropout: dropout probability before the head.
    """

    def __init__(self, width: int = 24, dropout: float = 0.3):
        super().__init__()
        if int(width) != width or width < 1:
            raise ValueError(f"width must be an integer >= 1; got {width}")
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1); got {dropout}")
        self.width, self.dropout = int(width), float(dropout)
        c = [3, width, 2 * width, 4 * width, round(16 * width / 3)]
        self.features = nn.Sequential(*[_block(c[i], c[i + 1]) for i in range(4)])
        h, w = SIDE_CROP_HW
        grid = (h // 16) * (w // 16)
        self.head = nn.Sequential(
            nn.Flatten(),
            nn.Dropout(dropout),
            nn.Linear(c[-1] * grid, 64),
            nn.ReLU(inplace=True),
            nn.Linear(64, len(SIDE_CLASSES)),
        )
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1))

    def fold_batchnorm(self) -> None:
        """Folds each block's BatchNorms into their convolutions, in place (see
        `NetworkBase.inference_copy`, the way to use it)."""
        if self.training:
            raise ValueError("fold_batchnorm needs eval mode (it folds the running statistics)")
        for block in self.features:
            for i in (0, 3):
                block[i], block[i + 1] = fuse_conv_bn_eval(block[i], block[i + 1]), nn.Identity()

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        h, w = SIDE_CROP_HW
        if window.ndim != 4 or tuple(window.shape[1:]) != (3, h, w):
            raise ValueError(f"window must have shape (B, 3, {h}, {w}); got {tuple(window.shape)}")
        x = normalize_image(window, self.mean, self.std)
        both = self.head(self.run_trunk(self.features, torch.cat([x, x.flip(3)])))
        direct, mirrored = both[: len(x)], both[len(x) :]
        return 0.5 * (direct + mirrored.flip(1))


def side_from_logits(
    logits: torch.Tensor, fallback: torch.Tensor, min_probability: float = 0.0
) -> torch.Tensor:
    """The sweep side (+1 image right, -1 left) of each window's class, `fallback` (B,) where
    it is "none" or its probability is below `min_probability`; (B,) integer."""
    if not 0.0 <= min_probability <= 1.0:
        raise ValueError(f"min_probability must be in [0, 1]; got {min_probability}")
    p, cls = torch.softmax(logits, dim=1).max(dim=1)
    side = torch.where(cls == 2, 1, -1)
    keep = (cls == 1) | (p < min_probability)
    return torch.where(keep, fallback.to(side.dtype), side)
