"""Checkpoints: a folder with ``model.safetensors`` + ``config.json`` (no pickle).

``config.json`` holds everything needed to rebuild and use the network: the architecture and
its arguments, n_dofs, K, kernel width factor, input size, channels, normalisation, n_points,
the reference image size the paths are normalised by, and the provenance (the exact command,
the data hash, epoch, best dev loss, wall time, device), and under ``sha256`` the SHA-256 of
``model.safetensors`` (hex), written by `write_checkpoint_files` from the bytes it writes.
`load_checkpoint` checks the bytes it read against that sum before it uses the tensors (a
file changed on disk, or one without a recorded sum, is refused naming the file), then rebuilds
the model and checks the config against the tensors and against what the caller expects. The
config itself is not summed: it holds the sums, and its values are checked against the tensors.

The training resume state (``<out>/last/``) uses the same format plus ``optimizer.safetensors``
and ``state.json``: the optimizer state is flattened into named tensors (`flatten_optimizer`).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load, save
from torch import nn

from rgb2dmp.learned.resnet_dmp import resnet18_dmp
from rgb2dmp.learned.vimednet import MIN_INPUT_SIZE, vimednet
from rgb2dmp.system.atomic_files import write_atomic, write_text_atomic
from rgb2dmp.system.errors import InputError

__all__ = [
    "CONFIG_FILE",
    "FORMAT_VERSION",
    "MODEL_FILE",
    "SUMS_KEY",
    "ARCHITECTURES",
    "MIN_INPUT_SIZES",
    "SEGMENTER_ARCHITECTURE",
    "SIDE_ARCHITECTURE",
    "build_model",
    "check_savable",
    "check_tensors_match",
    "config_view_features",
    "flatten_optimizer",
    "has_architecture",
    "load_checkpoint",
    "load_config",
    "model_config",
    "read_config_json",
    "read_weights",
    "record_sums",
    "save_checkpoint",
    "storage_tensors",
    "unflatten_optimizer",
    "write_checkpoint_files",
]

MODEL_FILE = "model.safetensors"
CONFIG_FILE = "config.json"
FORMAT_VERSION = 1
SUMS_KEY = "sha256"
"""The config.json key of a checkpoint's sums: file name in the folder -> SHA-256 (hex)."""
ARCHITECTURES = {"resnet18_dmp": resnet18_dmp, "vimednet": vimednet}
MIN_INPUT_SIZES = {"resnet18_dmp": 16, "vimednet": MIN_INPUT_SIZE}
"""The smallest network input side, px, of each architecture (`model_config`)."""
STORAGE_DTYPES = {"float32": torch.float32, "float16": torch.float16}
SIDE_ARCHITECTURE = "neighbour_side"
"""The architecture of a side checkpoint (`rgb2dmp.learned.side_checkpoint`), which
`load_checkpoint` refuses by name."""
SEGMENTER_ARCHITECTURE = "segmenter"
"""The architecture of a segmenter checkpoint (`rgb2dmp.learned.segmenter_checkpoint`), which
`load_checkpoint` refuses by name."""

# key -> allowed Python types; every checkpoint's config.json has all of them.
_REQUIRED = {
    "format_version": (int,),
    "architecture": (str,),
    "model_kwargs": (dict,),
    "n_dofs": (int,),
    "n_kernels": (int,),
    "kernel_width_factor": (float, int),
    "input_size": (int,),
    "in_channels": (int,),
    "grayscale": (bool,),
    "mean": (list,),
    "std": (list,),
    "n_points": (int,),
    "image_size_hw": (list,),
    "storage_dtype": (str,),
    "command": (str,),
    "data_hash": (str,),
    "epoch": (int,),
    "best_dev_loss": (float, int, type(None)),
    "wall_time_s": (float, int),
    "device": (str,),
}


def model_config(
    architecture: str,
    *,
    n_dofs: int = 2,
    n_kernels: int = 10,
    kernel_width_factor: float = 1.5,
    input_size: int = 224,
    in_channels: int | None = None,
    n_points: int = 50,
    image_size_hw: tuple[int, int] = (480, 640),
    model_kwargs: dict[str, Any] | None = None,
    n_view_features: int = 0,
) -> dict[str, Any]:
    """The architecture part of a config (provenance fields are added by `save_checkpoint`).

    Args:
        architecture: a key of `ARCHITECTURES`.
        n_dofs: n (2 or 3).
        n_kernels: K.
        kernel_width_factor: a_h of the DMP kernels.
        input_size: side of the square network input, px.
        in_channels: 3 or 4 for resnet18_dmp (default 3); VIMEDNet is always 1 (gray).
        n_points: N, path samples compared by the loss.
        image_size_hw: (height, width) in px of the source images that normalise the paths.
        model_kwargs: extra constructor arguments (e.g. VIMEDNet `channels`).
        n_view_features: 3 for a network conditioned on the camera's viewpoint
            (`rgb2dmp.learned.view_head`; recorded in model_kwargs), 0 for the image only.
    """
    if architecture not in ARCHITECTURES:
        raise ValueError(
            f"architecture must be one of {sorted(ARCHITECTURES)}; got {architecture!r}"
        )
    kwargs = dict(model_kwargs or {})
    if n_view_features:
        kwargs["n_view_features"] = int(n_view_features)
    grayscale = architecture == "vimednet"
    if grayscale:
        if in_channels not in (None, 1):
            raise ValueError(f"in_channels must be 1 for vimednet; got {in_channels}")
        in_channels = 1
    else:
        in_channels = 3 if in_channels is None else int(in_channels)
        kwargs["in_channels"] = in_channels
    if input_size < MIN_INPUT_SIZES[architecture]:
        raise ValueError(
            f"input_size must be >= {MIN_INPUT_SIZES[architecture]} px for {architecture}; "
            f"got {input_size}"
        )
    if n_points < 2:
        raise ValueError(f"n_points must be >= 2; got {n_points}")
    model = ARCHITECTURES[architecture](n_dofs=n_dofs, n_kernels=n_kernels, **kwargs)
    return {
        "format_version": FORMAT_VERSION,
        "architecture": architecture,
        "model_kwargs": kwargs,
        "n_dofs": int(n_dofs),
        "n_kernels": int(n_kernels),
        "kernel_width_factor": float(kernel_width_factor),
        "input_size": int(input_size),
        "in_channels": int(in_channels),
        "grayscale": grayscale,
        "mean": [float(v) for v in model.mean],
        "std": [float(v) for v in model.std],
        "n_points": int(n_points),
        "image_size_hw": [int(image_size_hw[0]), int(image_size_hw[1])],
    }


def config_view_features(config: dict[str, Any]) -> int:
    """How many view features a checkpoint's network takes (0: the image only)."""
    return int(config.get("model_kwargs", {}).get("n_view_features", 0))


def build_model(config: dict[str, Any]) -> nn.Module:
    """A freshly initialised model for a config (see `model_config`)."""
    arch = config.get("architecture")
    if arch not in ARCHITECTURES:
        raise ValueError(
            f"config architecture must be one of {sorted(ARCHITECTURES)}; got {arch!r}"
        )
    kwargs = dict(config.get("model_kwargs", {}))
    kwargs["mean"] = tuple(config["mean"])
    kwargs["std"] = tuple(config["std"])
    return ARCHITECTURES[arch](n_dofs=config["n_dofs"], n_kernels=config["n_kernels"], **kwargs)


def save_checkpoint(
    folder: str | Path,
    model: nn.Module,
    config: dict[str, Any],
    *,
    storage_dtype: str = "float32",
    overwrite: bool = False,
) -> Path:
    """Writes ``model.safetensors`` + ``config.json`` into `folder` (created if missing), each
    atomically (`write_checkpoint_files`).

    Args:
        folder: checkpoint folder.
        model: the network (its state dict is saved; buffers included).
        config: a full config: `model_config(...)` plus command, data_hash, epoch,
            best_dev_loss, wall_time_s, device.
        storage_dtype: "float32" or "float16" for floating-point tensors (loaded as float32).
        overwrite: replace a checkpoint already in `folder` (a run saving its best model
            again); without it one there is refused.

    Returns:
        The folder.

    Raises:
        InputError: `folder` already holds a checkpoint and not `overwrite`.
    """
    if storage_dtype not in STORAGE_DTYPES:
        raise ValueError(
            f"storage_dtype must be one of {sorted(STORAGE_DTYPES)}; got {storage_dtype!r}"
        )
    check_savable(model)
    config = dict(config, storage_dtype=storage_dtype)
    _check_config(config, source="config")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    tensors = storage_tensors(model, storage_dtype)
    return write_checkpoint_files(folder, tensors, config, overwrite=overwrite)


def storage_tensors(model: nn.Module, storage_dtype: str) -> dict[str, torch.Tensor]:
    """`model`'s state dict as saved: CPU, contiguous, floating-point tensors in
    `storage_dtype` (a key of STORAGE_DTYPES)."""
    dtype = STORAGE_DTYPES[storage_dtype]
    tensors = {}
    for name, value in model.state_dict().items():
        value = value.detach().to("cpu")
        if value.is_floating_point():
            value = value.to(dtype)
        tensors[name] = value.contiguous()
    return tensors


def check_savable(model: torch.nn.Module) -> None:
    """ValueError when `model` is an inference copy (`NetworkBase.inference_copy`), whose
    weights are not a checkpoint's."""
    if getattr(model, "inference_only", False):
        raise ValueError(
            "model is an inference copy (BatchNorm folded into the convolutions), not a "
            "checkpoint's network; save the network it was copied from"
        )


def write_checkpoint_files(
    folder: Path, tensors: dict, config: dict[str, Any], *, overwrite: bool = False
) -> Path:
    """Writes ``model.safetensors`` and ``config.json`` into an existing folder, each atomically:
    written to a temporary file of a unique name in the same folder, flushed to disk, then
    renamed over its final name (`os.replace`), so a reader or a crash never sees a half-written
    file. The config records the SHA-256 of the model file's bytes under SUMS_KEY (replacing
    any sums `config` holds: a copy's are its own). The model is renamed first: a crash between
    the two renames leaves the new weights beside the old config, whose sum they fail.

    Args:
        folder: the checkpoint folder (exists).
        tensors: name -> tensor, as saved.
        config: the JSON object of ``config.json`` (without sums; any there are replaced).
        overwrite: replace the files of a checkpoint already in `folder`.

    Raises:
        InputError: `folder` already holds ``model.safetensors`` or ``config.json`` and not
            `overwrite`.
    """
    folder = Path(folder)
    present = [name for name in (MODEL_FILE, CONFIG_FILE) if (folder / name).exists()]
    if present and not overwrite:
        raise InputError(
            f"checkpoint folder {folder} already holds {' and '.join(present)}; saving there "
            "again needs overwrite=True (or remove them first)"
        )
    data = save(tensors, metadata={"format_version": str(FORMAT_VERSION)})
    write_atomic(folder / MODEL_FILE, lambda tmp: tmp.write_bytes(data))
    _write_config(folder, config, data)
    return folder


def _write_config(folder: Path, config: dict[str, Any], model_bytes: bytes) -> None:
    """Writes ``config.json`` atomically (keys sorted, two-space indent): `config` with the
    SHA-256 of `model_bytes`, the bytes of ``model.safetensors``, under SUMS_KEY."""
    sums = {MODEL_FILE: hashlib.sha256(model_bytes).hexdigest()}
    text = json.dumps(dict(config, **{SUMS_KEY: sums}), indent=2, sort_keys=True) + "\n"
    write_text_atomic(folder / CONFIG_FILE, text)


def _read_safetensors(path: Path, what: str) -> tuple[bytes, dict]:
    """(the bytes, the tensors) of safetensors file `path` of a `what`; InputError naming it
    where it is missing or unreadable."""
    if not path.is_file():
        raise InputError(f"{what} {path.parent} has no {path.name}")
    try:
        data = path.read_bytes()
        return data, load(data)
    except (SafetensorError, OSError, RuntimeError, ValueError) as e:
        raise InputError(f"{what} {path} is not a readable safetensors file: {e}") from None


def read_weights(folder: Path, config: dict[str, Any], what: str = "checkpoint") -> dict:
    """The tensors of ``model.safetensors`` of checkpoint `folder`, whose config.json holds
    `config`, read once and refused unless their bytes have the SHA-256 the config records.

    Args:
        folder: the checkpoint folder.
        config: its config (a JSON object).
        what: the kind of checkpoint, for the messages (e.g. "side checkpoint").

    Returns:
        name -> tensor, as stored.

    Raises:
        InputError: naming the file: missing, unreadable or not safetensors; its config records
            no SHA-256 of it (a checkpoint written without sums: `record_sums`); another
            SHA-256 than the recorded one (the file changed after it was written).
    """
    path = Path(folder) / MODEL_FILE
    data, tensors = _read_safetensors(path, what)
    sums = config.get(SUMS_KEY)
    recorded = sums.get(MODEL_FILE) if isinstance(sums, dict) else None
    if not isinstance(recorded, str):
        raise InputError(
            f"{what} {path}: its {CONFIG_FILE} records no SHA-256 of it under {SUMS_KEY!r} (a "
            "checkpoint written without sums is not loaded); if its files are known good, "
            f"`rgb2dmp sum-checkpoint {folder}` records them as they are"
        )
    actual = hashlib.sha256(data).hexdigest()
    if actual != recorded:
        raise InputError(
            f"{what} {path} changed after it was written: its SHA-256 is {actual[:16]}..., its "
            f"{CONFIG_FILE} records {recorded[:16]}...; restore the file or rebuild the checkpoint"
        )
    return tensors


def record_sums(folder: str | Path) -> str:
    """Records the SHA-256 of ``model.safetensors`` of a checkpoint written without sums in its
    ``config.json`` (rewritten atomically, nothing else changed): the file as it is now, so
    only for files known good (`rgb2dmp sum-checkpoint`).

    Returns:
        The SHA-256 (hex).

    Raises:
        InputError: naming the folder: no checkpoint (config.json of a known architecture and a
            readable model.safetensors), or one whose config records sums already (sums are
            never replaced).
    """
    folder = Path(folder)
    config = read_config_json(folder)
    known = (*ARCHITECTURES, SIDE_ARCHITECTURE, SEGMENTER_ARCHITECTURE)
    if config.get("architecture") not in known:
        raise InputError(
            f"checkpoint {folder}: architecture {config.get('architecture')!r} is none of "
            f"{list(known)}"
        )
    if SUMS_KEY in config:
        raise InputError(
            f"checkpoint {folder} records sums already ({SUMS_KEY!r} in its {CONFIG_FILE}); "
            "they are never replaced"
        )
    data, _ = _read_safetensors(folder / MODEL_FILE, "checkpoint")
    _write_config(folder, config, data)
    return hashlib.sha256(data).hexdigest()


def _check_config(config: dict[str, Any], source: str) -> None:
    missing = [k for k in _REQUIRED if k not in config]
    if missing:
        raise InputError(f"{source} is missing keys {missing}")
    for key, types in _REQUIRED.items():
        value = config[key]
        if isinstance(value, bool) and bool not in types:
            raise InputError(f"{source}: {key} must be {types}; got {value!r}")
        if not isinstance(value, types):
            raise InputError(
                f"{source}: {key} must be {[t.__name__ for t in types]}; got {value!r}"
            )
    if config["format_version"] != FORMAT_VERSION:
        raise InputError(
            f"{source}: format_version {config['format_version']} is not {FORMAT_VERSION}"
        )
    if config["architecture"] not in ARCHITECTURES:
        raise InputError(
            f"{source}: architecture must be one of {sorted(ARCHITECTURES)}; "
            f"got {config['architecture']!r}"
        )
    if config["storage_dtype"] not in STORAGE_DTYPES:
        raise InputError(f"{source}: storage_dtype {config['storage_dtype']!r} is unknown")
    c = config["in_channels"]
    if len(config["mean"]) != c or len(config["std"]) != c:
        raise InputError(f"{source}: mean and std need in_channels = {c} values")
    if config["grayscale"] != (config["architecture"] == "vimednet"):
        raise InputError(f"{source}: grayscale does not match architecture")
    if len(config["image_size_hw"]) != 2 or min(config["image_size_hw"]) < 1:
        raise InputError(f"{source}: image_size_hw must be [height, width] > 0")
    if config["best_dev_loss"] is not None and not math.isfinite(config["best_dev_loss"]):
        raise InputError(f"{source}: best_dev_loss must be finite or null")
    train_config = config.get("train_config")
    trained_at = config["input_size"]
    if isinstance(train_config, dict):
        trained_at = train_config.get("input_size", trained_at)
    if trained_at != config["input_size"]:
        raise InputError(
            f"{source}: input_size {config['input_size']} is not the size its weights were "
            f"trained at (train_config.input_size {trained_at}); the networks pool adaptively, so "
            "nothing else would notice"
        )


def _refuse_other_checkpoint(folder: Path, config: dict[str, Any]) -> None:
    """InputError naming a side checkpoint and its path checkpoint, or a segmenter checkpoint,
    where a path checkpoint is needed."""
    if config.get("architecture") == SEGMENTER_ARCHITECTURE:
        raise InputError(
            f"checkpoint {folder} is a segmenter checkpoint (`rgb2dmp train-segmenter`), not a "
            "path checkpoint"
        )
    if config.get("architecture") != SIDE_ARCHITECTURE:
        return
    paths = config.get("paths_checkpoint")
    paths = os.path.normpath(folder / paths) if isinstance(paths, str) else "its path network"
    raise InputError(
        f"checkpoint {folder} is a side checkpoint (the side network of {paths}), not a path "
        f"checkpoint; give a path checkpoint such as {paths}"
    )


def has_architecture(folder: str | Path, architecture: str) -> bool:
    """True when `folder`'s config.json names `architecture` (no other checks)."""
    try:
        config = json.loads((Path(folder) / CONFIG_FILE).read_text())
    except (OSError, json.JSONDecodeError, UnicodeDecodeError):
        return False
    return isinstance(config, dict) and config.get("architecture") == architecture


def read_config_json(folder: str | Path, what: str = "checkpoint") -> dict[str, Any]:
    """The JSON object in ``config.json`` of a checkpoint folder, unchecked.

    Raises:
        InputError: naming `what` and the folder: no folder, no file, not JSON, not an object.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{what} folder {folder} does not exist")
    path = folder / CONFIG_FILE
    if not path.is_file():
        raise InputError(f"{what} {folder} has no {CONFIG_FILE}")
    try:
        config = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"{what} {path} is not valid JSON: {e}") from e
    if not isinstance(config, dict):
        raise InputError(f"{what} {path} must hold a JSON object")
    return config


def load_config(folder: str | Path) -> dict[str, Any]:
    """Reads and validates ``config.json`` of a (path) checkpoint folder.

    Raises:
        InputError: naming the folder or file: no folder or file, invalid JSON, a side
            checkpoint (named as such, with its path checkpoint) or a segmenter checkpoint,
            missing or mistyped keys,
            inconsistent values, an ``input_size`` other than the one the weights were trained
            at (``train_config.input_size``, where recorded).
    """
    config = read_config_json(folder)
    _refuse_other_checkpoint(Path(folder), config)
    _check_config(config, source=str(Path(folder) / CONFIG_FILE))
    return config


def check_tensors_match(tensors: dict, expected: dict, source: str, target: str) -> None:
    """Raises InputError naming the tensors of `expected` (a state dict) that `tensors` lacks
    (missing), those of `tensors` beyond them (unexpected), or the first of another shape.

    Args:
        tensors: name -> tensor, as read from a file.
        expected: the network's state dict.
        source: what the tensors came from, for the message (e.g. "checkpoint PATH").
        target: what they must match, for the message (e.g. "the network").
    """
    missing = sorted(set(expected) - set(tensors))
    unexpected = sorted(set(tensors) - set(expected))
    if missing or unexpected:
        raise InputError(
            f"{source} does not match {target}: missing tensors {missing[:5]}, "
            f"unexpected tensors {unexpected[:5]}"
        )
    for name, ref in expected.items():
        if tuple(tensors[name].shape) != tuple(ref.shape):
            raise InputError(
                f"{source}: tensor {name} has shape {tuple(tensors[name].shape)}, "
                f"{target} needs {tuple(ref.shape)}"
            )


def load_checkpoint(
    folder: str | Path,
    *,
    expect: dict[str, Any] | None = None,
    device: str | torch.device = "cpu",
) -> tuple[nn.Module, dict[str, Any]]:
    """Loads a checkpoint folder into a fresh model in eval mode, float32.

    Args:
        folder: the checkpoint folder.
        expect: config values the caller relies on (e.g. ``{"in_channels": 4, "n_dofs": 3}``);
            any difference raises.
        device: where to put the model.

    Returns:
        (model, config).

    Raises:
        InputError: missing folder or files, invalid or inconsistent config, a config that
            differs from `expect`, a corrupt safetensors file, weights without a recorded
            SHA-256 or with another one (`read_weights`), missing or unexpected tensors, wrong
            tensor shapes or dtypes, non-finite values.
    """
    folder = Path(folder)
    config = load_config(folder)
    for key, value in (expect or {}).items():
        if key not in config:
            raise InputError(f"checkpoint {folder}: expected key {key!r} is not in its config")
        have = config[key]
        if isinstance(value, tuple):
            value = list(value)
        if have != value:
            raise InputError(f"checkpoint {folder}: {key} is {have!r}, expected {value!r}")
    path = folder / MODEL_FILE
    tensors = read_weights(folder, config)
    model = build_model(config)
    expected = model.state_dict()
    check_tensors_match(
        tensors,
        expected,
        f"checkpoint {path}",
        f"architecture {config['architecture']} "
        f"(n_dofs={config['n_dofs']}, n_kernels={config['n_kernels']})",
    )
    storage = STORAGE_DTYPES[config["storage_dtype"]]
    state = {}
    for name, ref in expected.items():
        value = tensors[name]
        if ref.is_floating_point():
            if value.dtype != storage:
                raise InputError(
                    f"checkpoint {path}: tensor {name} is {value.dtype}, config says "
                    f"{config['storage_dtype']}"
                )
            value = value.to(torch.float32)
            if not torch.isfinite(value).all():
                raise InputError(f"checkpoint {path}: tensor {name} has non-finite values")
        elif value.dtype != ref.dtype:
            raise InputError(f"checkpoint {path}: tensor {name} is {value.dtype}, not {ref.dtype}")
        state[name] = value
    if not torch.allclose(state["mean"], torch.tensor(config["mean"]), atol=1e-3) or not (
        torch.allclose(state["std"], torch.tensor(config["std"]), atol=1e-3)
    ):
        raise InputError(f"checkpoint {path}: stored normalisation differs from config.json")
    model.load_state_dict(state)
    model.to(device).eval()
    return model, config


def flatten_optimizer(optimizer: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], dict]:
    """Optimizer state -> (named tensors for safetensors, JSON-able rest).

    Tensors are named ``state.<param index>.<key>``; non-tensor values and the param groups go
    into the JSON part.
    """
    sd = optimizer.state_dict()
    tensors: dict[str, torch.Tensor] = {}
    scalars: dict[str, dict[str, Any]] = {}
    for index, entry in sd["state"].items():
        for key, value in entry.items():
            if torch.is_tensor(value):
                tensors[f"state.{index}.{key}"] = value.detach().to("cpu").contiguous()
            else:
                scalars.setdefault(str(index), {})[key] = value
    return tensors, {"param_groups": sd["param_groups"], "scalars": scalars}


def unflatten_optimizer(tensors: dict[str, torch.Tensor], meta: dict) -> dict[str, Any]:
    """Inverse of `flatten_optimizer`: a state dict for `optimizer.load_state_dict`."""
    state: dict[int, dict[str, Any]] = {}
    for name, value in tensors.items():
        prefix, index, key = name.split(".", 2)
        if prefix != "state":
            raise ValueError(f"optimizer tensor name {name!r} is not state.<index>.<key>")
        state.setdefault(int(index), {})[key] = value
    for index, entry in meta.get("scalars", {}).items():
        state.setdefault(int(index), {}).update(entry)
    return {"state": state, "param_groups": meta["param_groups"]}
