"""Resnet-DMP: torchvision's ResNet18 (from scratch) with an FC head to DMP weights.

The network maps an image to the reparameterised DMP weights W', shape (n_dofs, n_kernels),
with y_s(s) = W' phi(s) (see `rgb2dmp.system.dmp_path`); `rgb2dmp.learned.dmp_torch.DmpDecoder`
turns them into a path. The path is in normalised image coordinates of the full source image
(x / width, y / height; for n_dofs = 3 the third row is yaw / 2 pi).

Images are normalised inside the network with stored per-channel mean and std, so callers
(the perception LeafSystem) can feed uint8 images straight from the camera.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torchvision
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from rgb2dmp.learned.network_base import NetworkBase
from rgb2dmp.learned.view_head import check_view_argument, make_two_sided_head, select_side

__all__ = [
    "IMAGENET_MEAN",
    "IMAGENET_STD",
    "ResnetDmp",
    "check_head_shape",
    "default_normalization",
    "normalize_image",
    "resnet18_dmp",
]

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
# The extra mask channel (0 or 255 in uint8) is mapped to about [-1, 1].
MASK_MEAN = 0.5
MASK_STD = 0.5


def default_normalization(in_channels: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Per-channel (mean, std) on [0, 1] images: ImageNet RGB (+ a mask channel) or gray.

    Args:
        in_channels: 1 (gray), 3 (RGB) or 4 (RGB + mask).
    """
    if in_channels == 1:
        return (0.5,), (0.25,)
    if in_channels == 3:
        return IMAGENET_MEAN, IMAGENET_STD
    if in_channels == 4:
        return IMAGENET_MEAN + (MASK_MEAN,), IMAGENET_STD + (MASK_STD,)
    raise ValueError(f"in_channels must be 1, 3 or 4; got {in_channels}")


def check_head_shape(n_dofs: int, n_kernels: int) -> None:
    """Raises ValueError unless n_dofs is 2 (xy) or 3 (xy + yaw) and n_kernels an integer >= 2."""
    if n_dofs not in (2, 3):
        raise ValueError(f"n_dofs must be 2 (xy) or 3 (xy + yaw); got {n_dofs}")
    if int(n_kernels) != n_kernels or n_kernels < 2:
        raise ValueError(f"n_kernels must be an integer >= 2; got {n_kernels}")


def normalize_image(image: torch.Tensor, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """uint8 (B, C, H, W) in [0, 255] or float in [0, 1] -> (image - mean) / std, float32.

    Args:
        image: tensor, shape (B, C, H, W) (or (C, H, W), treated as a batch of one).
        mean: tensor, shape (C,).
        std: tensor, shape (C,).
    """
    if image.ndim == 3:
        image = image.unsqueeze(0)
    if image.ndim != 4:
        raise ValueError(f"image must have shape (B, C, H, W); got {tuple(image.shape)}")
    if image.shape[1] != mean.numel():
        raise ValueError(f"image must have {mean.numel()} channels; got {image.shape[1]}")
    if image.dtype == torch.uint8:
        x = image.to(torch.float32) / 255.0
    elif image.is_floating_point():
        x = image.to(torch.float32)
    else:
        raise ValueError(f"image must be uint8 or floating point; got {image.dtype}")
    return (x - mean.view(1, -1, 1, 1)) / std.view(1, -1, 1, 1)


class ResnetDmp(NetworkBase):
    """ResNet18 backbone (no pretrained weights) + FC head -> DMP weights (B, n_dofs, n_kernels).

    Args:
        n_dofs: n, rows of W' (2 for image xy, 3 for xy + yaw).
        n_kernels: K, kernels per DoF.
        in_channels: 3 (RGB) or 4 (RGB + mask).
        mean: per-channel mean on [0, 1] images; defaults to `default_normalization`.
        std: per-channel std on [0, 1] images; defaults to `default_normalization`.
        n_view_features: 3 for a two-sided network conditioned on the camera's viewpoint
            (`rgb2dmp.learned.view_head`; `forward` then needs ``view``), 0 for the image only.
    """

    def __init__(
        self,
        n_dofs: int = 2,
        n_kernels: int = 10,
        in_channels: int = 3,
        mean: Sequence[float] | None = None,
        std: Sequence[float] | None = None,
        n_view_features: int = 0,
    ):
        super().__init__()
        check_head_shape(n_dofs, n_kernels)
        if in_channels not in (3, 4):
            raise ValueError(f"in_channels must be 3 (RGB) or 4 (RGB + mask); got {in_channels}")
        default_mean, default_std = default_normalization(in_channels)
        mean = tuple(default_mean if mean is None else mean)
        std = tuple(default_std if std is None else std)
        if len(mean) != in_channels or len(std) != in_channels:
            raise ValueError(f"mean and std need {in_channels} values; got {mean}, {std}")
        if any(s <= 0 for s in std):
            raise ValueError(f"std must be > 0; got {std}")
        self.n_dofs = int(n_dofs)
        self.n_kernels = int(n_kernels)
        self.in_channels = int(in_channels)
        self.register_buffer("mean", torch.tensor(mean, dtype=torch.float32))
        self.register_buffer("std", torch.tensor(std, dtype=torch.float32))
        self.backbone = torchvision.models.resnet18(weights=None, num_classes=n_dofs * n_kernels)
        if in_channels != 3:
            self.backbone.conv1 = nn.Conv2d(
                in_channels, 64, kernel_size=7, stride=2, padding=3, bias=False
            )
            nn.init.kaiming_normal_(self.backbone.conv1.weight, mode="fan_out", nonlinearity="relu")
        self.view_head = make_two_sided_head(
            n_view_features, self.backbone.fc.in_features, n_dofs, n_kernels
        )

    @property
    def head(self) -> nn.Linear:
        """The final fully connected layer (512 -> n_dofs * n_kernels)."""
        return self.backbone.fc

    def set_output_bias(self, weights: torch.Tensor) -> None:
        """Sets the head's bias to a weight matrix (e.g. the mean demo), shape (n_dofs, K)."""
        set_head_bias(self.head, weights, self.n_dofs, self.n_kernels)

    def forward(self, image: torch.Tensor, view: torch.Tensor | None = None) -> torch.Tensor:
        """Image (B, C, H, W), uint8 or float in [0, 1] (and, for a two-sided network, the
        view features (B, 3), `rgb2dmp.system.viewpoint`) -> weights W', (B, n_dofs, K): for a
        two-sided network, the path of the side it chooses."""
        if self.view_head is None:
            check_view_argument(False, view)
            return self.backbone.fc(self._features(image)).view(-1, self.n_dofs, self.n_kernels)
        return select_side(*self.forward_sides(image, view))

    def _features(self, image: torch.Tensor) -> torch.Tensor:
        """The pooled backbone features (B, 512): torchvision's ResNet forward without fc."""
        return self.run_trunk(self._trunk, normalize_image(image, self.mean, self.std))

    def fold_batchnorm(self) -> None:
        """Folds each of ResNet18's BatchNorms into its convolution, in place (see
        `NetworkBase.inference_copy`, the way to use it)."""
        if self.training:
            raise ValueError("fold_batchnorm needs eval mode (it folds the running statistics)")
        b = self.backbone
        b.conv1, b.bn1 = fuse_conv_bn_eval(b.conv1, b.bn1), nn.Identity()
        for layer in (b.layer1, b.layer2, b.layer3, b.layer4):
            for block in layer:
                block.conv1, block.bn1 = fuse_conv_bn_eval(block.conv1, block.bn1), nn.Identity()
                block.conv2, block.bn2 = fuse_conv_bn_eval(block.conv2, block.bn2), nn.Identity()
                if block.downsample is not None:
                    conv, bn = block.downsample
                    block.downsample = nn.Sequential(fuse_conv_bn_eval(conv, bn))

    def _trunk(self, x: torch.Tensor) -> torch.Tensor:
        b = self.backbone
        x = b.maxpool(b.relu(b.bn1(b.conv1(x))))
        x = b.layer4(b.layer3(b.layer2(b.layer1(x))))
        return torch.flatten(b.avgpool(x), 1)

    def forward_sides(self, image: torch.Tensor, view: torch.Tensor):
        """A two-sided network's (right path, left path, side logit > 0 for left); the paths
        (B, n_dofs, K), the logit (B,)."""
        check_view_argument(self.view_head is not None, view)
        features = self._features(image)
        right = self.backbone.fc(features).view(-1, self.n_dofs, self.n_kernels)
        left, logit = self.view_head(features, right, view)
        return right, left, logit


def set_head_bias(head: nn.Linear, weights: torch.Tensor, n_dofs: int, n_kernels: int) -> None:
    """Copies a (n_dofs, n_kernels) weight matrix into a linear head's bias, in place."""
    w = torch.as_tensor(weights, dtype=torch.float32)
    if w.shape != (n_dofs, n_kernels):
        raise ValueError(f"weights must have shape ({n_dofs}, {n_kernels}); got {tuple(w.shape)}")
    with torch.no_grad():
        head.bias.copy_(w.reshape(-1))


def resnet18_dmp(
    *, n_dofs: int = 2, n_kernels: int = 10, in_channels: int = 3, **kwargs
) -> ResnetDmp:
    """Resnet-DMP with a ResNet18 backbone trained from scratch (the paper's network).

    Args:
        n_dofs: 2 (xy) or 3 (xy + yaw).
        n_kernels: K.
        in_channels: 3 (RGB) or 4 (RGB + mask).
        **kwargs: `mean`, `std`, `n_view_features` (see `ResnetDmp`).
    """
    return ResnetDmp(n_dofs=n_dofs, n_kernels=n_kernels, in_channels=in_channels, **kwargs)
