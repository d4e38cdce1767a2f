"""Speed settings shared by the networks: channels-last layout and a bfloat16 trunk.

On CPUs with AMX or AVX512-BF16 (this project's 2-core Xeon) and on CUDA, running the
convolutions in bfloat16 while weights, the fully connected heads and the loss stay float32
trains ResNet18 about 1.8 times faster at 128 px and 3 times faster at 224 px (batch 32,
2 threads; `benchmarks/perception.py --bfloat16`). The heads stay float32 because a bfloat16
output (8 significant bits) would round a path point to about 2.5 px of a 640 px image.
"""

from __future__ import annotations

import contextlib

import torch
from torch import nn

__all__ = ["TrunkSpeed"]


class TrunkSpeed(nn.Module):
    """Base of Resnet-DMP and VIMEDNet: how their convolutional trunk runs (not what it
    computes); both settings are off after construction and after loading a checkpoint."""

    def __init__(self):
        super().__init__()
        self.channels_last = False
        self.bfloat16_trunk = False

    def use_channels_last(self, enabled: bool = True):
        """Switches weights and activations to the channels-last memory layout (faster on CPU)."""
        self.channels_last = bool(enabled)
        fmt = torch.channels_last if enabled else torch.contiguous_format
        return self.to(memory_format=fmt)

    def use_bfloat16_trunk(self, enabled: bool = True):
        """Runs the convolutional trunk under bfloat16 autocast; weights and heads stay float32."""
        self.bfloat16_trunk = bool(enabled)
        return self

    def run_trunk(self, trunk, x: torch.Tensor) -> torch.Tensor:
        """trunk(x) in the chosen layout and precision; the result float32."""
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        autocast = (
            torch.autocast(device_type=x.device.type, dtype=torch.bfloat16)
            if self.bfloat16_trunk
            else contextlib.nullcontext()
        )
        with autocast:
            x = trunk(x)
        return x.float()
