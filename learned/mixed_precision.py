"""bfloat16 autocast for the networks' convolutional trunks.

On CPUs with AMX or AVX512-BF16 (this project's 2-core Xeon) and on CUDA, running the
convolutions in bfloat16 while weights, the fully connected heads and the loss stay float32
trains ResNet18 about 1.8 times faster at 128 px and 3 times faster at 224 px (batch 32,
2 threads; `benchmarks/perception.py --bfloat16`). The heads stay float32 because a bfloat16
output (8 significant bits) would round a path point to about 2.5 px of a 640 px image.
"""

from __future__ import annotations

import torch

__all__ = ["trunk_autocast"]


def trunk_autocast(x: torch.Tensor, enabled: bool) -> torch.autocast:
    """An autocast context running what it wraps in bfloat16 on x's device when enabled (a
    no-op context otherwise); the wrapped trunk's output is cast back with ``.float()``."""
    return torch.autocast(device_type=x.device.type, dtype=torch.bfloat16, enabled=bool(enabled))
