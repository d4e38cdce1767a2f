"""VIMEDNet, the paper's baseline: a small grayscale CNN -> DMP weights.

Layout (after the baseline the paper compares against): three stages of a 5 x 5 convolution
("same" padding) + ReLU + 2 x 2 max-pool, a 30 x 30 convolution to 40 channels, a global
max-pool, and fully connected 40 -> 45 -> n_dofs * n_kernels. The same DMP decoder and loss as
Resnet-DMP follow it.

Input size: the three pools divide the side by 8, and the 30 x 30 convolution needs a feature
map of at least 30 x 30, so the input side must be >= 240 px. The default is 256 px: a centre
crop of the 480 px short side scaled by 0.53, close to the paper's image scale, and it leaves a
3 x 3 map for the global max-pool.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from rgb2dmp.learned.network_base import NetworkBase
from rgb2dmp.learned.resnet_dmp import check_head_shape, normalize_image, set_head_bias
from rgb2dmp.learned.view_head import check_view_argument, make_two_sided_head, select_side

__all__ = ["MIN_INPUT_SIZE", "VimedNet", "vimednet"]

BIG_KERNEL = 30
MIN_INPUT_SIZE = 8 * BIG_KERNEL


def _stage(in_channels: int, out_channels: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(in_channels, out_channels, kernel_size=5, padding=2),
        nn.ReLU(inplace=True),
        nn.MaxPool2d(2),
    )


class VimedNet(NetworkBase):
    """Grayscale VIMEDNet -> DMP weights, shape (B, n_dofs, n_kernels).

    Args:
        n_dofs: n, rows of W' (2 for xy, 3 for xy + yaw).
        n_kernels: K.
        channels: output channels of the three 5 x 5 stages.
        mean: gray mean on [0, 1] images (one value).
        std: gray std on [0, 1] images (one value).
        n_view_features: 3 for a two-sided network conditioned on the camera's viewpoint
            (`rgb2dmp.learned.view_head` on the 45 hidden features; `forward` then needs
            ``view``), 0 for the image only.

    Input: (B, 1, S, S) gray, uint8 or float in [0, 1], S >= 240; (B, 3, S, S) RGB is converted
    to gray (ITU-R BT.601 luma) inside.
    """

    def __init__(
        self,
        n_dofs: int = 2,
        n_kernels: int = 10,
        channels: Sequence[int] = (16, 32, 32),
        mean: Sequence[float] = (0.5,),
        std: Sequence[float] = (0.25,),
        n_view_features: int = 0,
    ):
        super().__init__()
        check_head_shape(n_dofs, n_kernels)
        channels = tuple(int(c) for c in channels)
        if len(channels) != 3 or min(channels) < 1:
            raise ValueError(f"channels must be three positive integers; got {channels}")
        if len(mean) != 1 or len(std) != 1 or std[0] <= 0:
            raise ValueError(f"mean and std must be one value each, std > 0; got {mean}, {std}")
        self.n_dofs = int(n_dofs)
        self.n_kernels = int(n_kernels)
        self.in_channels = 1
        self.channels = channels
        self.register_buffer("mean", torch.tensor(tuple(mean), dtype=torch.float32))
        self.register_buffer("std", torch.tensor(tuple(std), dtype=torch.float32))
        self.features = nn.Sequential(
            _stage(1, channels[0]),
            _stage(channels[0], channels[1]),
            _stage(channels[1], channels[2]),
            nn.Conv2d(channels[2], 40, kernel_size=BIG_KERNEL),
            nn.ReLU(inplace=True),
            nn.AdaptiveMaxPool2d(1),
            nn.Flatten(),
        )
        self.fc1 = nn.Linear(40, 45)
        self.fc2 = nn.Linear(45, n_dofs * n_kernels)
        self.view_head = make_two_sided_head(n_view_features, 45, n_dofs, n_kernels)

    @property
    def head(self) -> nn.Linear:
        """The final fully connected layer (45 -> n_dofs * n_kernels)."""
        return self.fc2

    def set_output_bias(self, weights: torch.Tensor) -> None:
        """Sets the head's bias to a weight matrix (e.g. the mean demo), shape (n_dofs, K)."""
        set_head_bias(self.head, weights, self.n_dofs, self.n_kernels)

    def forward(self, image: torch.Tensor, view: torch.Tensor | None = None) -> torch.Tensor:
        """Image (B, 1 or 3, S, S), uint8 or float in [0, 1] (and, for a two-sided network,
        the view features (B, 3)) -> weights W', (B, n_dofs, K): for a two-sided network, the
        path of the side it chooses."""
        if self.view_head is None:
            check_view_argument(False, view)
            x = self.fc2(torch.relu(self.fc1(self._features(image))))
            return x.view(-1, self.n_dofs, self.n_kernels)
        return select_side(*self.forward_sides(image, view))

    def forward_sides(self, image: torch.Tensor, view: torch.Tensor):
        """A two-sided network's (right path, left path, side logit > 0 for left)."""
        check_view_argument(self.view_head is not None, view)
        hidden = torch.relu(self.fc1(self._features(image)))
        right = self.fc2(hidden).view(-1, self.n_dofs, self.n_kernels)
        left, logit = self.view_head(hidden, right, view)
        return right, left, logit

    def _features(self, image: torch.Tensor) -> torch.Tensor:
        if image.ndim == 3:
            image = image.unsqueeze(0)
        if image.ndim != 4 or image.shape[1] not in (1, 3):
            raise ValueError(f"image must have shape (B, 1 or 3, S, S); got {tuple(image.shape)}")
        if min(image.shape[-2:]) < MIN_INPUT_SIZE:
            raise ValueError(
                f"image side must be >= {MIN_INPUT_SIZE} px for VIMEDNet; got {image.shape[-2:]}"
            )
        if image.shape[1] == 3:
            scale = 1.0 / 255.0 if image.dtype == torch.uint8 else 1.0
            luma = torch.tensor([0.299, 0.587, 0.114], device=image.device).view(1, 3, 1, 1)
            image = (image.to(torch.float32) * scale * luma).sum(dim=1, keepdim=True)
        return self.run_trunk(self.features, normalize_image(image, self.mean, self.std))


def vimednet(*, n_dofs: int = 2, n_kernels: int = 10, **kwargs) -> VimedNet:
    """The VIMEDNet baseline (grayscale input, side >= 240 px).

    Args:
        n_dofs: 2 (xy) or 3 (xy + yaw).
        n_kernels: K.
        **kwargs: `channels`, `mean`, `std`, `n_view_features` (see `VimedNet`).
    """
    return VimedNet(n_dofs=n_dofs, n_kernels=n_kernels, **kwargs)
