"""A two-sided head: one DMP path per sweep side, and the side chosen from image and viewpoint.

Which side a demonstrator sweeps can depend on where the camera looks from (the demonstrator's
rule "camera") and on what the first sweep did (its retries sweep the other side). A network
regressing one path averages the two sides of look-alike images into a short path that unveils
nothing. This head keeps the sides apart:

    W'_right = fc(f)         the path that sweeps to image right (end x > start x)
    W'_left  = other(f)      the path that sweeps to image left
    logit    = side([start, (v - mean) / std])   > 0: sweep left

with f the network's pooled image features, start the two paths' mean start point (x / width,
y / height; detached, so the side's loss does not move the paths) and v the view features
(`rgb2dmp.system.viewpoint.view_features`: the pixel of the camera's foot on the task plane and
its distance, known at run time). To first order the rule "camera" compares the stem's pixel
with the foot's, so the side needs the start, not the 512 image features (a linear classifier
on the predicted start and the foot pixel reproduces 97 % of the sides of the camera-rule demos;
on the features and the view, 76 % of the dev demos).

Training (`rgb2dmp.learned.losses`) fits the path of the demo's own side and the side with a
logistic loss; inference returns the path of the chosen side.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from rgb2dmp.system.dmp_path import kernel_matrix, mirror_about_start
from rgb2dmp.system.viewpoint import VIEW_FEATURE_NAMES

__all__ = [
    "VIEW_FEATURE_MEAN",
    "VIEW_FEATURE_STD",
    "TwoSidedHead",
    "check_view_argument",
    "make_two_sided_head",
    "path_of_side",
    "select_side",
    "side_of_logit",
]

VIEW_FEATURE_MEAN = (0.5, 0.5, 0.7)
"""Centre of the view features (image fractions, m): the foot at the image centre (straight
on), 0.7 m from the plane (the random viewpoints stand 0.5-1.0 m from the viewed point)."""
VIEW_FEATURE_STD = (0.2, 0.2, 0.15)
"""Their scale (image fractions, m): a tilt of 0.2 rad moves the foot by about 0.2 widths."""
_START_MEAN, _START_STD = (0.5, 0.5), (0.2, 0.2)


class TwoSidedHead(nn.Module):
    """The left path and the side logit beside the network's own (right) head.

    Args:
        n_image_features: size of the pooled image features.
        n_dofs: n, rows of W'.
        n_kernels: K.
        hidden: width of the side classifier's hidden layer.
    """

    def __init__(self, n_image_features: int, n_dofs: int, n_kernels: int, hidden: int = 32):
        super().__init__()
        self.n_dofs, self.n_kernels = int(n_dofs), int(n_kernels)
        n_view = len(VIEW_FEATURE_NAMES)
        # The kernels at s = 0: a path's start is W' phi0 (default a_h, as all our checkpoints).
        phi0 = kernel_matrix(np.zeros(1), n_kernels)[:, 0]
        self.register_buffer("phi0", torch.tensor(phi0, dtype=torch.float32))
        self.register_buffer("view_mean", torch.tensor(VIEW_FEATURE_MEAN, dtype=torch.float32))
        self.register_buffer("view_std", torch.tensor(VIEW_FEATURE_STD, dtype=torch.float32))
        self.register_buffer("start_mean", torch.tensor(_START_MEAN, dtype=torch.float32))
        self.register_buffer("start_std", torch.tensor(_START_STD, dtype=torch.float32))
        self.other = nn.Linear(n_image_features, n_dofs * n_kernels)
        self.side = nn.Sequential(
            nn.Linear(2 + n_view, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, 1)
        )

    def init_other_as_mirror(self, head: nn.Linear) -> None:
        """Starts the left path as the mirror of the right head's path (x rows mirrored)."""
        K = self.n_kernels
        # Each column of the x rows is the x weights of one feature's contribution, a 1-DoF
        # DMP (1, K): mirror each.
        x_weight = head.weight[:K].detach().double().numpy().T  # (F, K)
        x_bias = head.bias[:K].detach().double().numpy()  # (K,)
        mirrored = np.vstack([mirror_about_start(row[None], [0]) for row in x_weight])
        with torch.no_grad():
            self.other.weight.copy_(head.weight)
            self.other.bias.copy_(head.bias)
            self.other.weight[:K] = torch.from_numpy(mirrored.T)
            self.other.bias[:K] = torch.from_numpy(mirror_about_start(x_bias[None], [0])[0])

    def path_start(self, right: torch.Tensor, left: torch.Tensor) -> torch.Tensor:
        """The two paths' mean start point (B, 2): x / width, y / height."""
        return 0.5 * (right[:, :2] + left[:, :2]) @ self.phi0

    def forward(self, features, right, view):
        """features (B, F), right (B, n_dofs, K), view (B, 3) -> (left (B, n_dofs, K),
        logit (B,), > 0 for the left path)."""
        n_view = len(VIEW_FEATURE_NAMES)
        if view.ndim != 2 or view.shape != (features.shape[0], n_view):
            raise ValueError(
                f"view must have shape ({features.shape[0]}, {n_view}) "
                f"({', '.join(VIEW_FEATURE_NAMES)}); got {tuple(view.shape)}"
            )
        if not torch.isfinite(view).all():
            raise ValueError("view contains non-finite values (NaN or inf)")
        left = self.other(features).view(-1, self.n_dofs, self.n_kernels)
        start = self.path_start(right, left).detach()
        v = (view.to(features.dtype) - self.view_mean) / self.view_std
        s = (start - self.start_mean) / self.start_std
        return left, self.side(torch.cat([s, v], dim=1))[:, 0]


def make_two_sided_head(
    n_view_features: int, n_image_features: int, n_dofs: int, n_kernels: int
) -> TwoSidedHead | None:
    """A TwoSidedHead for ``n_view_features`` = 3, None for 0 (an image-only network)."""
    n_view = len(VIEW_FEATURE_NAMES)
    if n_view_features not in (0, n_view) or isinstance(n_view_features, bool):
        raise ValueError(f"n_view_features must be 0 or {n_view}; got {n_view_features!r}")
    if not n_view_features:
        return None
    return TwoSidedHead(n_image_features, n_dofs, n_kernels)


def side_of_logit(logit: torch.Tensor) -> torch.Tensor:
    """The side a side logit chooses, (B,) integer: -1 (left) where logit > 0, else +1."""
    return torch.where(logit > 0, -1, 1)


def path_of_side(right: torch.Tensor, left: torch.Tensor, side: torch.Tensor) -> torch.Tensor:
    """The path of each side (B,) (-1 left, +1 right): (B, n_dofs, K)."""
    return torch.where((side < 0).view(-1, 1, 1), left, right)


def select_side(right: torch.Tensor, left: torch.Tensor, logit: torch.Tensor) -> torch.Tensor:
    """The path of the chosen side: left where logit > 0, else right; (B, n_dofs, K)."""
    return path_of_side(right, left, side_of_logit(logit))


def check_view_argument(has_head: bool, view: torch.Tensor | None) -> None:
    """Raises ValueError when a view is missing for a conditioned network, or given to another."""
    if has_head and view is None:
        raise ValueError(
            "this network is conditioned on the camera's viewpoint: pass view, shape (B, 3)"
        )
    if not has_head and view is not None:
        raise ValueError("this network takes no view features (n_view_features = 0)")
