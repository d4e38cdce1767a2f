"""Batched, differentiable DMP decoder: weights (B, n, K) -> paths (B, n, N).

The kernels come from the one definition in `rgb2dmp.system.dmp_path` and are held as a buffer.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from rgb2dmp.system.dmp_path import DEFAULT_KERNEL_WIDTH_FACTOR, check_weights_shape, kernel_matrix
from rgb2dmp.system.errors import InputError


class DmpDecoder(nn.Module):
    """y_s = W' phi(s) for a batch, at n_points equally spaced phases in [0, 1].

    Args:
        n_kernels: K.
        n_points: N, number of phase samples of the output path, >= 2.
        kernel_width_factor: a_h.
    """

    def __init__(
        self,
        n_kernels: int,
        n_points: int,
        kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR,
    ):
        super().__init__()
        if isinstance(n_points, bool) or int(n_points) != n_points or n_points < 2:
            raise InputError(f"n_points must be an integer >= 2; got {n_points!r}")
        phi = kernel_matrix(np.linspace(0.0, 1.0, n_points), n_kernels, kernel_width_factor)
        self.n_kernels = n_kernels
        self.register_buffer("phi", torch.as_tensor(phi, dtype=torch.float32))  # (K, N)

    def forward(self, weights: torch.Tensor) -> torch.Tensor:
        """weights: (B, n, K), n <= K (`rgb2dmp.system.dmp_path.check_weights_shape`) -> path
        (B, n, N)."""
        if weights.ndim != 3 or weights.shape[-1] != self.n_kernels:
            raise InputError(
                f"weights must have shape (B, n_dofs, {self.n_kernels}); got {tuple(weights.shape)}"
            )
        check_weights_shape(weights.shape[1], self.n_kernels, "weights (B, n_dofs, n_kernels)")
        return weights @ self.phi.to(weights.dtype)
