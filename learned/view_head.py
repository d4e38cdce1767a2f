"""A residual head that conditions a network's DMP weights on the camera's viewpoint.

Which side a demonstrator sweeps can depend on where the camera looks from (the demonstrator's
rule "camera"), and a yaw of +-10 degrees shows in the image only as a faint perspective. The
viewpoint is known at run time (`rgb2dmp.system.viewpoint.view_features`: the pixel of the
camera's foot on the task plane and its distance), so a network may take it as an input. The
head adds to the image-only prediction

    W' = fc(f) + mlp([f, (v - mean) / std])

with f the network's pooled image features and v the view features. Its last layer starts at
zero, so a network given the head starts exactly as the image-only network it was initialised
from; the hidden ReLU layer lets the correction switch with the combination of image content
and viewpoint (a side decided by a threshold on both).
"""

from __future__ import annotations

import torch
from torch import nn

from rgb2dmp.system.viewpoint import VIEW_FEATURE_NAMES

__all__ = [
    "VIEW_FEATURE_MEAN",
    "VIEW_FEATURE_STD",
    "ViewHead",
    "check_view_argument",
    "make_view_head",
]

VIEW_FEATURE_MEAN = (0.5, 0.5, 0.7)
"""Centre of the view features (image fractions, m): the foot at the image centre (straight
on), 0.7 m from the plane (the random viewpoints stand 0.5-1.0 m from the viewed point)."""
VIEW_FEATURE_STD = (0.2, 0.2, 0.15)
"""Their scale (image fractions, m): a tilt of 0.2 rad moves the foot by about 0.2 widths."""


class ViewHead(nn.Module):
    """mlp([image features, normalised view features]) -> a weight correction (B, n_out).

    Args:
        n_image_features: size of the pooled image features.
        n_out: n_dofs * n_kernels.
        hidden: width of the hidden layer.
    """

    def __init__(self, n_image_features: int, n_out: int, hidden: int = 256):
        super().__init__()
        n_view = len(VIEW_FEATURE_NAMES)
        self.register_buffer("view_mean", torch.tensor(VIEW_FEATURE_MEAN, dtype=torch.float32))
        self.register_buffer("view_std", torch.tensor(VIEW_FEATURE_STD, dtype=torch.float32))
        self.mlp = nn.Sequential(
            nn.Linear(n_image_features + n_view, hidden),
            nn.ReLU(inplace=True),
            nn.Linear(hidden, n_out),
        )
        nn.init.zeros_(self.mlp[2].weight)
        nn.init.zeros_(self.mlp[2].bias)

    def forward(self, features: torch.Tensor, view: torch.Tensor) -> torch.Tensor:
        """features (B, n_image_features), view (B, 3) -> correction (B, n_out)."""
        n_view = len(VIEW_FEATURE_NAMES)
        if view.ndim != 2 or view.shape != (features.shape[0], n_view):
            raise ValueError(
                f"view must have shape ({features.shape[0]}, {n_view}) "
                f"({', '.join(VIEW_FEATURE_NAMES)}); got {tuple(view.shape)}"
            )
        if not torch.isfinite(view).all():
            raise ValueError("view contains non-finite values (NaN or inf)")
        v = (view.to(features.dtype) - self.view_mean) / self.view_std
        return self.mlp(torch.cat([features, v], dim=1))


def make_view_head(n_view_features: int, n_image_features: int, n_out: int) -> ViewHead | None:
    """A ViewHead for ``n_view_features`` = 3, None for 0 (an image-only network)."""
    n_view = len(VIEW_FEATURE_NAMES)
    if n_view_features not in (0, n_view) or isinstance(n_view_features, bool):
        raise ValueError(f"n_view_features must be 0 or {n_view}; got {n_view_features!r}")
    return ViewHead(n_image_features, n_out) if n_view_features else None


def check_view_argument(has_head: bool, view: torch.Tensor | None) -> None:
    """Raises ValueError when a view is missing for a conditioned network, or given to another."""
    if has_head and view is None:
        raise ValueError(
            "this network is conditioned on the camera's viewpoint: pass view, shape (B, 3)"
        )
    if not has_head and view is not None:
        raise ValueError("this network takes no view features (n_view_features = 0)")
