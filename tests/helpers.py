"""Test data shared by the tests: tiny checkpoints, Drake images, a grasp motion with fixed
inputs."""

import torch
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.sensors import ImageRgba8U

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.grasp.motion import GraspMotion
from rgb2dmp.diagrams.grasp.options import GraspOptions
from rgb2dmp.learned.checkpoint import build_model, model_config, save_checkpoint
from rgb2dmp.system.grasp_geometry import planar_tool_rotation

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


def fixed_grasp_motion(options=None):
    """A GraspMotion (home at (-0.2, -0.2, 0.97) m, table top 0.72 m) whose inputs are fixed:
    the path's point (0.1, 0, 0.72) at yaw 0.3 rad, the reversed path's and the start's
    (0, 0.05, 0.72) at 0.2 rad, the path's end (0.15, 0, 0.72), 5 cm ahead of its point.
    Returns (motion, context, X_WT home, options)."""
    options = options or GraspOptions()
    home = RigidTransform(RotationMatrix(planar_tool_rotation(0.0)), [-0.2, -0.2, 0.97])
    motion = GraspMotion(home, 0.72, options)
    context = motion.CreateDefaultContext()
    values = {
        "p_W_path": [0.1, 0.0, 0.72],
        "yaw_path": [0.3],
        "p_W_reverse": [0.0, 0.05, 0.72],
        "yaw_reverse": [0.2],
        "p_W_start": [0.0, 0.05, 0.72],
        "yaw_start": [0.2],
        "p_W_end": [0.15, 0.0, 0.72],
    }
    for name, value in values.items():
        motion.GetInputPort(name).FixValue(context, value)
    return motion, context, home, options
