"""Segmenter checkpoints: the segmentation U-Net (`rgb2dmp.learned.segmenter`) as a folder with
``model.safetensors`` + ``config.json`` (no pickle).

``config.json``: the architecture ``"segmenter"``, the network's arguments (``model_kwargs``),
the input size it was trained at (``input_hw``, height and width), the class names
(``classes``), the tensors' storage dtype, and the provenance (command, data, data hash, epoch,
dev figures, class weights, wall time, device), and the SHA-256 of ``model.safetensors``
(``sha256``, as every checkpoint's: `rgb2dmp.learned.checkpoint.read_weights`), which
`load_segmenter` checks. It refuses a path or side checkpoint by name, as
`rgb2dmp.learned.checkpoint.load_checkpoint` refuses a segmenter one. A grasp checkpoint holds
its segmenter in the folder SEGMENTER_FOLDER (`rgb2dmp.diagrams.grasp.checkpoint`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from rgb2dmp.learned.checkpoint import (
    CONFIG_FILE,
    FORMAT_VERSION,
    MODEL_FILE,
    SEGMENTER_ARCHITECTURE,
    STORAGE_DTYPES,
    check_savable,
    check_tensors_match,
    has_architecture,
    read_config_json,
    read_weights,
    storage_tensors,
    write_checkpoint_files,
)
from rgb2dmp.learned.segmenter import CLASSES, Segmenter, SegmenterUNet, unet_segmenter
from rgb2dmp.system.errors import InputError

__all__ = [
    "SEGMENTER_ARCHITECTURE",
    "SEGMENTER_FOLDER",
    "is_segmenter_checkpoint",
    "load_segmenter",
    "load_segmenter_config",
    "save_segmenter",
]

SEGMENTER_FOLDER = "segmenter"
"""The folder of a grasp checkpoint that holds its segmenter checkpoint."""


def is_segmenter_checkpoint(folder: str | Path) -> bool:
    """True when `folder`'s config.json names the segmenter architecture (no other checks)."""
    return has_architecture(folder, SEGMENTER_ARCHITECTURE)


def save_segmenter(
    folder: str | Path,
    model: SegmenterUNet,
    input_hw,
    provenance: dict[str, Any],
    *,
    storage_dtype: str = "float32",
    overwrite: bool = False,
) -> Path:
    """Writes the network and its config into `folder` (created if missing), each file
    atomically (`rgb2dmp.learned.checkpoint.write_checkpoint_files`).

    Args:
        folder: the checkpoint folder.
        model: the SegmenterUNet (not an inference copy).
        input_hw: (height, width) it was trained at, pixels.
        provenance: JSON-able run record (command, data, data_hash, epoch, dev, ...).
        storage_dtype: "float32" or "float16" for the floating-point tensors.
        overwrite: replace a checkpoint already in `folder`; without it one there is refused.
    """
    check_savable(model)
    if storage_dtype not in STORAGE_DTYPES:
        raise ValueError(
            f"storage_dtype must be one of {sorted(STORAGE_DTYPES)}; got {storage_dtype!r}"
        )
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    config = dict(
        provenance,
        format_version=FORMAT_VERSION,
        architecture=SEGMENTER_ARCHITECTURE,
        model_kwargs={"stem": model.stem_channels, "widths": list(model.widths)},
        input_hw=[int(input_hw[0]), int(input_hw[1])],
        classes=list(CLASSES),
        storage_dtype=storage_dtype,
        torch_version=torch.__version__,
    )
    tensors = storage_tensors(model, storage_dtype)
    return write_checkpoint_files(folder, tensors, config, overwrite=overwrite)


def load_segmenter_config(folder: str | Path) -> dict[str, Any]:
    """Reads and checks a segmenter checkpoint's ``config.json`` (not its tensors).

    Raises:
        InputError: a missing or invalid file, a path or side checkpoint (named as such),
            missing keys, other classes than this version's, a bad input size.
    """
    path = Path(folder) / CONFIG_FILE
    config = read_config_json(folder, "segmenter checkpoint")
    architecture = config.get("architecture")
    if architecture != SEGMENTER_ARCHITECTURE:
        kind = "a side" if architecture == "neighbour_side" else "a path"
        raise InputError(
            f"checkpoint {folder} is {kind} checkpoint (architecture {architecture!r}), not a "
            f"segmenter checkpoint ({SEGMENTER_ARCHITECTURE!r}, `rgb2dmp train-segmenter`)"
        )
    for key in ("format_version", "model_kwargs", "input_hw", "classes", "storage_dtype"):
        if key not in config:
            raise InputError(f"{path} is missing key {key!r}")
    if config["format_version"] != FORMAT_VERSION:
        raise InputError(
            f"{path}: format_version {config['format_version']} is not {FORMAT_VERSION}"
        )
    if config["classes"] != list(CLASSES):
        raise InputError(
            f"{path}: classes {config['classes']} differ from this version's {list(CLASSES)}"
        )
    hw = config["input_hw"]
    if not (
        isinstance(hw, list) and len(hw) == 2 and all(isinstance(v, int) and v > 0 for v in hw)
    ):
        raise InputError(f"{path}: input_hw must be [height, width] > 0; got {hw!r}")
    if config["storage_dtype"] not in STORAGE_DTYPES:
        raise InputError(f"{path}: storage_dtype {config['storage_dtype']!r} is unknown")
    return config


def load_segmenter(folder: str | Path) -> tuple[Segmenter, dict[str, Any]]:
    """Loads a segmenter checkpoint (float32, eval mode).

    Returns:
        (the Segmenter, its config).

    Raises:
        InputError: as `load_segmenter_config`; a missing or unreadable model file, weights
            without a recorded SHA-256 or with another one, missing, unexpected or mis-shaped
            tensors, another storage dtype than the config's, non-finite values.
    """
    folder = Path(folder)
    config = load_segmenter_config(folder)
    path = folder / MODEL_FILE
    tensors = read_weights(folder, config, "segmenter checkpoint")
    try:
        model = unet_segmenter(**config["model_kwargs"])
    except (TypeError, ValueError) as error:
        raise InputError(f"{folder / CONFIG_FILE}: model_kwargs are invalid ({error})") from None
    expected = model.state_dict()
    check_tensors_match(tensors, expected, f"segmenter checkpoint {path}", "SegmenterUNet")
    storage = STORAGE_DTYPES[config["storage_dtype"]]
    state = {}
    for name, value in tensors.items():
        if value.is_floating_point():
            if value.dtype != storage:
                raise InputError(f"{path}: tensor {name} is {value.dtype}, config says {storage}")
            value = value.to(torch.float32)
            if not torch.isfinite(value).all():
                raise InputError(f"{path}: tensor {name} has non-finite values")
        state[name] = value
    model.load_state_dict(state)
    return Segmenter(model, config["input_hw"]), config
