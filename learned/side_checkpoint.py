"""Side checkpoints: the neighbours' side network and the path network it completes.

A folder with ``model.safetensors`` (`rgb2dmp.learned.side_net.NeighbourSideNet`) and
``config.json``: the architecture ``"neighbour_side"``, the window it was trained on, the
``min_probability`` below which it leaves the side to the path network, the path
checkpoint (``paths_checkpoint``, relative to this folder) with the SHA-256 of its
``model.safetensors``, the provenance (command, data hash, epoch, dev figures, wall time,
device), and the SHA-256 of its own ``model.safetensors`` (``sha256``, as every checkpoint's:
`rgb2dmp.learned.checkpoint.read_weights`). `load_side_checkpoint` loads both networks, each
file checked against its sum, and fails clearly when the path checkpoint is missing or is not
the one trained with, or the window differs from this version's.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import torch
from torch import nn

from rgb2dmp.learned.checkpoint import (
    CONFIG_FILE,
    FORMAT_VERSION,
    MODEL_FILE,
    SIDE_ARCHITECTURE,
    SUMS_KEY,
    check_savable,
    check_tensors_match,
    has_architecture,
    load_checkpoint,
    read_config_json,
    read_weights,
    write_checkpoint_files,
)
from rgb2dmp.learned.side_net import (
    SIDE_CLASSES,
    SIDE_CROP_HW,
    SIDE_WINDOW_DOWN_M,
    SIDE_WINDOW_M,
    SIDE_WINDOW_UP_M,
    NeighbourSideNet,
)
from rgb2dmp.system.errors import InputError

__all__ = [
    "SIDE_ARCHITECTURE",
    "is_side_checkpoint",
    "load_side_checkpoint",
    "load_side_config",
    "save_side_checkpoint",
]


def _window() -> dict[str, Any]:
    return {
        "half_width_m": SIDE_WINDOW_M,
        "up_m": SIDE_WINDOW_UP_M,
        "down_m": SIDE_WINDOW_DOWN_M,
        "crop_hw": list(SIDE_CROP_HW),
        "classes": list(SIDE_CLASSES),
    }


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def is_side_checkpoint(folder: str | Path) -> bool:
    """True when `folder`'s config.json names the side architecture (no other checks)."""
    return has_architecture(folder, SIDE_ARCHITECTURE)


def save_side_checkpoint(
    folder: str | Path, net: nn.Module, provenance: dict[str, Any], *, overwrite: bool = False
) -> Path:
    """Writes the side network and its config into `folder` (created if missing), each file
    atomically (`rgb2dmp.learned.checkpoint.write_checkpoint_files`).

    Args:
        folder: the checkpoint folder.
        net: the NeighbourSideNet.
        provenance: ``paths_checkpoint`` (the path network's folder, as a path from the current
            directory) plus the run's command, data_hash, epoch, dev figures, wall time, device.
        overwrite: replace a checkpoint already in `folder`; without it one there is refused.
    """
    check_savable(net)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = Path(provenance["paths_checkpoint"])
    config = dict(
        provenance,
        format_version=FORMAT_VERSION,
        architecture=SIDE_ARCHITECTURE,
        model_kwargs={"width": net.width, "dropout": net.dropout},
        window=_window(),
        paths_checkpoint=os.path.relpath(paths, folder),
        paths_model_sha256=_sha256(paths / MODEL_FILE),
        torch_version=torch.__version__,
    )
    tensors = {k: v.detach().to("cpu").contiguous() for k, v in net.state_dict().items()}
    return write_checkpoint_files(folder, tensors, config, overwrite=overwrite)


def load_side_config(folder: str | Path) -> dict[str, Any]:
    """Reads and checks a side checkpoint's ``config.json`` (not its tensors or path network).

    Raises:
        InputError: a missing or invalid file, another architecture or window, a missing key.
    """
    path = Path(folder) / CONFIG_FILE
    config = read_config_json(folder, "side checkpoint")
    if config.get("architecture") != SIDE_ARCHITECTURE:
        got = config.get("architecture")
        raise InputError(f"{path}: architecture must be {SIDE_ARCHITECTURE!r}; got {got!r}")
    keys = ("format_version", "model_kwargs", "window", "min_probability", "data")
    for key in (*keys, "paths_checkpoint", "paths_model_sha256"):
        if key not in config:
            raise InputError(f"{path} is missing key {key!r}")
    if config["format_version"] != FORMAT_VERSION:
        raise InputError(
            f"{path}: format_version {config['format_version']} is not {FORMAT_VERSION}"
        )
    if config["window"] != _window():
        raise InputError(
            f"{path}: window {config['window']} differs from this version's {_window()}"
        )
    p = config["min_probability"]
    if isinstance(p, bool) or not isinstance(p, (int, float)) or not 0.0 <= p <= 1.0:
        raise InputError(f"{path}: min_probability must be a number in [0, 1]; got {p!r}")
    return config


def load_side_checkpoint(folder: str | Path):
    """Loads a side checkpoint and its path network, both in eval mode.

    Returns:
        (side_net, side_config, path_model, path_config).

    Raises:
        InputError: a missing or invalid config or model file, weights without a recorded
            SHA-256 or with another one, another architecture or window, missing or
            mis-shaped tensors, a path checkpoint that is missing or whose weights are not the
            ones the side network was trained with (or fail their own sum).
    """
    folder = Path(folder)
    config = load_side_config(folder)
    path = folder / CONFIG_FILE
    paths = folder / config["paths_checkpoint"]
    if not (paths / MODEL_FILE).is_file():
        raise InputError(f"{path}: its path checkpoint {paths} has no {MODEL_FILE}")
    # The path checkpoint's recorded sum names its weights; `load_checkpoint` below checks the
    # file against it (a file changed on disk is refused as such, not as another network).
    sums = read_config_json(paths).get(SUMS_KEY)
    if isinstance(sums, dict) and sums.get(MODEL_FILE) != config["paths_model_sha256"]:
        raise InputError(
            f"{path}: the path checkpoint {paths} is not the one the side network was trained "
            "with (its model.safetensors has another SHA-256)"
        )
    tensors = read_weights(folder, config, "side checkpoint")
    net = NeighbourSideNet(**config["model_kwargs"])
    check_tensors_match(tensors, net.state_dict(), f"side checkpoint {folder}", "NeighbourSideNet")
    for name, value in tensors.items():
        if value.is_floating_point() and not torch.isfinite(value).all():
            raise InputError(f"side checkpoint {folder}: tensor {name} has non-finite values")
    net.load_state_dict(tensors)
    model, path_config = load_checkpoint(paths)
    if getattr(model, "view_head", None) is None:
        raise InputError(f"{path}: its path checkpoint {paths} is not two-sided")
    return net.eval(), config, model, path_config
