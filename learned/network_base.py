"""The base class of every network here (Resnet-DMP, VIMEDNet, the side network): how its
convolutional trunk runs: channels-last layout, a bfloat16 trunk and a folded
inference copy.

On CPUs with AMX or AVX512-BF16 (a 2-core Xeon with AMX) and on CUDA, running the
convolutions in bfloat16 while weights, the fully connected heads and the loss stay float32
trains ResNet18 about 1.8 times faster at 128 px and 3 times faster at 224 px (batch 32,
2 threads; `benchmarks/perception.py --bfloat16`). The heads stay float32 because a bfloat16
output (8 significant bits) would round a path point to about 2.5 px of a 640 px image.

For inference, `inference_copy` also folds every BatchNorm into the convolution before it
(exact in float32 up to rounding). Which copy is fastest depends on the input size (2 threads,
this project's CPU, forward pass at batch 1): at 128 px the float32 folded copy (11 ms against
16 ms; with the bfloat16 trunk 20 ms), at 224 px the bfloat16 one (17 ms against 28 ms; float32
folded 24 ms), whose paths move by under 1 px on the real dev images (`rgb2dmp evaluate
--inference`, `benchmarks/perception.py --inference`).

Without such units (an AMD EPYC with AVX2) bfloat16 is emulated and several
times slower than float32: the side network's folded bfloat16 copy took the perception from
54 to 212 ms. `run_trunk` warns when it runs a bfloat16 trunk on such a CPU;
`rgb2dmp.learned.cpu_info` names the CPU for the benchmarks' figures.
"""

from __future__ import annotations

import contextlib
import copy
import warnings

import torch
from torch import nn

from rgb2dmp.learned import cpu_info

__all__ = ["INFERENCE_MODES", "NetworkBase", "double_conv"]

INFERENCE_MODES = ("exact", "folded", "folded-bfloat16")
"""How a network runs for inference (`NetworkBase.for_inference`): as it is, its float32
inference copy, its inference copy with the bfloat16 trunk."""


def double_conv(c_in: int, c_out: int) -> nn.Sequential:
    """Two 3 x 3 convolutions (no bias), each followed by BatchNorm and ReLU."""
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, padding=1, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
        nn.Conv2d(c_out, c_out, 3, padding=1, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


class NetworkBase(nn.Module):
    """Base of Resnet-DMP and VIMEDNet: how their convolutional trunk runs (not what it
    computes); both settings are off after construction and after loading a checkpoint."""

    def __init__(self):
        super().__init__()
        self.channels_last = False
        self.bfloat16_trunk = False
        self.inference_only = False

    def train(self, mode: bool = True):
        if mode and self.inference_only:
            raise ValueError(
                "this is an inference copy (BatchNorm folded into the convolutions); "
                "train the network it was copied from"
            )
        return super().train(mode)

    def fold_batchnorm(self) -> None:
        """Folds each BatchNorm into the convolution before it, in place (eval statistics);
        networks without BatchNorm keep this no-op."""

    def inference_copy(self, bfloat16: bool = True):
        """A copy for fast inference only: eval mode, BatchNorm folded into the convolutions,
        channels-last, the trunk in bfloat16 (unless `bfloat16` is False). It cannot be trained
        and its state dict is not a checkpoint's; this network is left as it is."""
        twin = copy.deepcopy(self).eval()
        twin.fold_batchnorm()
        twin.inference_only = True
        return twin.use_channels_last().use_bfloat16_trunk(bfloat16)

    def for_inference(self, mode: str = "exact"):
        """This network in eval mode ("exact") or its `inference_copy` ("folded": float32,
        "folded-bfloat16"); see INFERENCE_MODES."""
        if mode not in INFERENCE_MODES:
            raise ValueError(f"inference mode must be one of {INFERENCE_MODES}; got {mode!r}")
        if mode == "exact":
            return self.eval()
        return self.inference_copy(bfloat16=mode == "folded-bfloat16")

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
        if self.bfloat16_trunk and x.device.type == "cpu" and cpu_info.cpu_bfloat16_units() == []:
            warnings.warn(
                "bfloat16 trunk on a CPU without AMX or AVX512-BF16: bfloat16 is emulated "
                "here and runs several times slower than float32 (train without --bfloat16, infer "
                "with inference 'folded')",
                RuntimeWarning,
                stacklevel=2,
            )
        autocast = (
            torch.autocast(device_type=x.device.type, dtype=torch.bfloat16)
            if self.bfloat16_trunk
            else contextlib.nullcontext()
        )
        with autocast:
            x = trunk(x)
        return x.float()
