"""Batched, differentiable DMP decoder: weights (B, n, K) -> paths (B, n, N).

The kernels come from the one definition in `rgb2dmp.system.dmp` and are held as a buffer.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from rgb2dmp.system.dmp import DEFAULT_KERNEL_WIDTH_FACTOR, kernel_matrix


class DmpDecoder(nn.Module):
    """y_s = W' phi(s) for a batch, at n_points equally spaced phases in [0, 1].

    Args:
        n_kernels: K.
        n_points: N, number of phase samples of the output path.
        kernel_width_factor: a_h.
    """

    def __init__(
        self,
        n_kernels: int,
        n_points: int,
        kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR,
    ):
        super().__init__()
        phi = kernel_matrix(np.linspace(0.0, 1.0, n_points), n_kernels, kernel_width_factor)
        self.n_kernels = n_kernels
        self.register_buffer("phi", torch.as_tensor(phi, dtype=torch.float32))  # (K, N)

    def forward(self, weights: torch.Tensor) -> torch.Tensor:
        """weights: (B, n, K) -> path (B, n, N)."""
        if weights.ndim != 3 or weights.shape[-1] != self.n_kernels:
            raise ValueError(
                f"weights must have shape (B, n_dofs, {self.n_kernels}); got {tuple(weights.shape)}"
            )
        return weights @ self.phi.to(weights.dtype)
