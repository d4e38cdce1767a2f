"""The training losses of Resnet-DMP / VIMEDNet and the path errors (pixels; degrees of yaw).

Paths are compared decoded (`rgb2dmp.learned.dmp_torch.DmpDecoder`), as (B, n, N) arrays of
N points normalised by the image size (x / width, y / height; yaw / 2 pi for a third DoF), by a
smooth-L1 of beta 1 (the paper's loss; quadratic below one image width).
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812 (torch's convention)

from rgb2dmp.learned.batches import predict
from rgb2dmp.learned.dmp_torch import DmpDecoder
from rgb2dmp.system.sample_kinds import IMAGE_SIZE_HW, YAW_SCALE

__all__ = ["dmp_loss", "path_losses", "path_rmse_px", "training_loss", "yaw_error_deg"]


def dmp_loss(pred_weights: torch.Tensor, path: torch.Tensor, decoder: DmpDecoder) -> torch.Tensor:
    """Smooth-L1 between the decoded prediction and the demo, both (B, n, N), normalised."""
    return F.smooth_l1_loss(decoder(pred_weights), path)


def path_losses(pred: torch.Tensor, path: torch.Tensor) -> torch.Tensor:
    """Per-path smooth-L1 of decoded paths (B, n, N), normalised; shape (B,)."""
    return F.smooth_l1_loss(pred, path, reduction="none").mean(dim=(1, 2))


def path_rmse_px(
    pred: torch.Tensor, path: torch.Tensor, image_size_hw: tuple[int, int] = IMAGE_SIZE_HW
) -> torch.Tensor:
    """Per-path RMSE in pixels: sqrt(mean over points of the squared xy distance).

    Args:
        pred: predicted paths, shape (B, n >= 2, N), normalised (x / width, y / height).
        path: demonstrated paths, same shape.
        image_size_hw: (height, width) in px.

    Returns:
        Tensor, shape (B,), px.
    """
    h, w = image_size_hw
    scale = torch.tensor([w, h], dtype=pred.dtype, device=pred.device).view(1, 2, 1)
    d = (pred[:, :2] - path[:, :2]) * scale
    return d.square().sum(dim=1).mean(dim=1).sqrt()


def yaw_error_deg(pred: torch.Tensor, path: torch.Tensor) -> torch.Tensor:
    """Per-path yaw error in degrees: the mean over points of |pred - demo|, each difference
    wrapped to [-180, 180].

    Args:
        pred: predicted paths, shape (B, 3, N), normalised (row 2 yaw / 2 pi).
        path: demonstrated paths, same shape.

    Returns:
        Tensor, shape (B,), degrees.
    """
    if pred.shape[1] != 3:
        raise ValueError(f"paths must have 3 rows (x, y, yaw); got shape {tuple(pred.shape)}")
    d = torch.rad2deg((pred[:, 2] - path[:, 2]) * YAW_SCALE)
    return torch.remainder(d + 180.0, 360.0).sub(180.0).abs().mean(dim=1)


def training_loss(model: nn.Module, batch: dict, decoder: DmpDecoder, device) -> torch.Tensor:
    """The loss of a batch: smooth-L1 between the predicted and demonstrated paths; for a
    two-sided network (`rgb2dmp.learned.view_head`), the path of the demo's own side (left when
    the demo ends left of its start) plus the logistic loss of the side."""
    y = batch["path"].to(device, non_blocking=True)
    if model.view_head is None:
        return dmp_loss(predict(model, batch, device), y, decoder)
    x = batch["image"].to(device, non_blocking=True)
    right, left, logit = model.forward_sides(x, batch["view"].to(device, non_blocking=True))
    demo_left = y[:, 0, -1] < y[:, 0, 0]
    path = torch.where(demo_left.view(-1, 1, 1), left, right)
    side = F.binary_cross_entropy_with_logits(logit, demo_left.to(logit.dtype))
    return dmp_loss(path, y, decoder) + side
