"""`rgb2dmp copy-checkpoint`: a checkpoint copied for shipping, optionally stored as float16.

Loads the source, its weights checked against the SHA-256 its config records (a source that
fails them, or records none, is refused before anything is written), and re-saves
``model.safetensors`` + ``config.json``: the copy records its storage dtype, as
``shipped_from`` its source, and the SHA-256 of its own weights. Copies the run's
``losses.csv`` / ``losses.png`` when present, and prints the largest weight change the storage
dtype makes. float16 storage halves the size (ResNet18: 22 MB instead of 45) and loads as
float32; the shipped copies' RMSE equals the float32 model's to 0.01 px
(learned/checkpoints/README.md). Every part comes along: a grasp checkpoint's segmenter in
``segmenter/`` (`rgb2dmp.diagrams.grasp.checkpoint`) is copied into the copy's, in the same
storage dtype; a side checkpoint (`rgb2dmp.learned.side_checkpoint`, float32, a few MB) with
its path checkpoint's relative path rewritten for the new folder (the path checkpoint itself
stays where it is and must be the one trained with). A segmenter checkpoint
(`rgb2dmp.learned.segmenter_checkpoint`) is copied like a path checkpoint.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import torch

from rgb2dmp.learned.checkpoint import (
    CONFIG_FILE,
    MODEL_FILE,
    STORAGE_DTYPES,
    load_checkpoint,
    save_checkpoint,
)
from rgb2dmp.learned.run_folder import CSV_FILE, PLOT_FILE
from rgb2dmp.learned.segmenter import Segmenter
from rgb2dmp.learned.segmenter_checkpoint import (
    SEGMENTER_FOLDER,
    is_segmenter_checkpoint,
    load_segmenter,
    save_segmenter,
)
from rgb2dmp.learned.side_checkpoint import (
    is_side_checkpoint,
    load_side_checkpoint,
    save_side_checkpoint,
)
from rgb2dmp.system.errors import InputError

__all__ = ["add_arguments", "copy_checkpoint", "main"]


def copy_checkpoint(source: str | Path, out: str | Path, storage_dtype: str = "float16") -> float:
    """Copies checkpoint `source` to folder `out`, which must not exist yet (a copy never
    replaces a checkpoint, nor writes into a folder that holds other files).

    Returns:
        The largest change of a floating-point weight or buffer by the storage dtype, relative
        to the largest magnitude in its tensor (float16: about 5e-4).

    Raises:
        InputError: `out` exists (or is `source`), `source` is not a checkpoint or fails the
            loader's checks (its weights' SHA-256 included; a grasp checkpoint's segmenter too),
            its ``segmenter/`` is not a segmenter checkpoint, or a side checkpoint is asked for
            float16 storage.
    """
    source, out = Path(source), Path(out)
    if source.resolve() == out.resolve():
        raise InputError(f"out: {out} is the source checkpoint itself")
    if (out / MODEL_FILE).exists() or (out / CONFIG_FILE).exists():
        raise InputError(f"out: {out} already holds a checkpoint; remove it first")
    if out.exists():
        raise InputError(f"out: {out} exists; the copy goes into a new folder")
    if is_side_checkpoint(source):
        return _copy_side_checkpoint(source, out, storage_dtype)
    if is_segmenter_checkpoint(source):
        return _copy_segmenter(source, load_segmenter(source), out, storage_dtype)
    model, config = load_checkpoint(source)
    segmenter = None
    if (source / SEGMENTER_FOLDER).exists():
        if not is_segmenter_checkpoint(source / SEGMENTER_FOLDER):
            raise InputError(
                f"checkpoint {source}: its {SEGMENTER_FOLDER}/ is not a segmenter checkpoint"
            )
        segmenter = load_segmenter(source / SEGMENTER_FOLDER)
    shipped_from = f"{source} ({config['storage_dtype']} tensors stored as {storage_dtype})"
    save_checkpoint(
        out, model, dict(config, shipped_from=shipped_from), storage_dtype=storage_dtype
    )
    _copy_run_files(source, out)
    change = _largest_change(model, load_checkpoint(out)[0])
    if segmenter is not None:
        part = _copy_segmenter(
            source / SEGMENTER_FOLDER, segmenter, out / SEGMENTER_FOLDER, storage_dtype
        )
        change = max(change, part)
    return change


def _largest_change(model: torch.nn.Module, copy: torch.nn.Module) -> float:
    ref = model.state_dict()
    changes = [
        float((v - ref[k]).abs().max() / ref[k].abs().max().clamp_min(1e-12))
        for k, v in copy.state_dict().items()
        if v.is_floating_point() and v.numel()
    ]
    return max(changes, default=0.0)


def _copy_segmenter(
    source: Path, loaded: tuple[Segmenter, dict], out: Path, storage_dtype: str
) -> float:
    """Saves segmenter checkpoint `source`, `loaded` (`load_segmenter`'s), as `out`."""
    segmenter, config = loaded
    shipped_from = f"{source} ({config['storage_dtype']} tensors stored as {storage_dtype})"
    provenance = dict(config, shipped_from=shipped_from)
    save_segmenter(
        out, segmenter.model, config["input_hw"], provenance, storage_dtype=storage_dtype
    )
    _copy_run_files(source, out)
    return _largest_change(segmenter.model, load_segmenter(out)[0].model)


def _copy_run_files(source: Path, out: Path) -> None:
    for name in (CSV_FILE, PLOT_FILE):
        if (source / name).is_file():
            shutil.copyfile(source / name, out / name)


def _copy_side_checkpoint(source: Path, out: Path, storage_dtype: str) -> float:
    if storage_dtype != "float32":
        raise InputError(
            f"a side checkpoint is stored as float32; got --storage-dtype {storage_dtype}"
        )
    net, config, _, _ = load_side_checkpoint(source)
    paths = source / config["paths_checkpoint"]
    save_side_checkpoint(
        out, net, dict(config, paths_checkpoint=str(paths), shipped_from=str(source))
    )
    _copy_run_files(source, out)
    copy = load_side_checkpoint(out)[0].state_dict()
    return max(float((v - copy[k]).abs().max()) for k, v in net.state_dict().items())


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("source", help="checkpoint folder (e.g. a run's best model)")
    parser.add_argument("out", help="new checkpoint folder")
    parser.add_argument(
        "--storage-dtype", choices=sorted(STORAGE_DTYPES), default="float16", help="tensor storage"
    )


def main(args: argparse.Namespace) -> int:
    torch.set_num_threads(1)
    change = copy_checkpoint(args.source, args.out, args.storage_dtype)
    print(
        f"{args.source} -> {args.out} ({args.storage_dtype}); "
        f"largest weight change {change:.1e} of its tensor's scale"
    )
    return 0
