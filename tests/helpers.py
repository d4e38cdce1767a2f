"""Test data shared by the learned-network tests: tiny checkpoints and Drake images."""

import torch
from pydrake.systems.sensors import ImageRgba8U

from rgb2dmp.diagrams import cli
from rgb2dmp.learned.checkpoint import build_model, model_config, save_checkpoint

PROVENANCE = {
    "command": "test",
    "data_hash": "0" * 64,
    "epoch": 0,
    "best_dev_loss": None,
    "wall_time_s": 0.0,
    "device": "cpu",
}
"""Placeholder provenance of a checkpoint no run wrote."""


def save_test_checkpoint(folder, model, arch, **provenance):
    """Saves `model` of architecture config `arch` with PROVENANCE (`provenance` added)."""
    return save_checkpoint(folder, model, {**arch, **PROVENANCE, **provenance})


def untrained_checkpoint(folder, **kwargs):
    """An untrained Resnet-DMP checkpoint (K = 6, 32 px, seed 0); `kwargs` go to
    `model_config`."""
    arch = model_config("resnet18_dmp", n_kernels=6, input_size=32, **kwargs)
    torch.manual_seed(0)
    return save_test_checkpoint(folder, build_model(arch), arch)


def rgba_image(rgb):
    """The opaque Drake RGBA image of uint8 `rgb` (H, W, 3)."""
    image = ImageRgba8U(rgb.shape[1], rgb.shape[0])
    image.mutable_data[:, :, :3] = rgb
    image.mutable_data[:, :, 3] = 255
    return image


def refused_line(capsys, argv) -> str:
    """The one stderr line of `rgb2dmp ARGV` refusing its input (exit status 2)."""
    capsys.readouterr()
    assert cli.main(argv) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1, lines
    return lines[0]
