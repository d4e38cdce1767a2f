"""Batches of `rgb2dmp.learned.dataset.DemoDataset` items (dicts of ``image``, ``path`` and,
for view-conditioned data, ``view`` tensors) and the torch device they run on."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import torch
from torch import nn

from rgb2dmp.learned.cpu_info import cpu_model_name
from rgb2dmp.system.errors import InputError

__all__ = ["batches", "describe_device", "predict", "resolve_device", "stack"]


def stack(dataset, indices: Sequence[int] | None = None) -> dict[str, torch.Tensor]:
    """The items `indices` (default: all) of `dataset` stacked into one batch dict."""
    items = [dataset[int(i)] for i in (range(len(dataset)) if indices is None else indices)]
    return {
        key: torch.stack([it[key] for it in items])
        for key in ("image", "path", "view")
        if key in items[0]
    }


def batches(data: dict[str, torch.Tensor], batch_size: int) -> Iterator[dict[str, torch.Tensor]]:
    """Consecutive batches of at most `batch_size` items of a stacked batch dict."""
    for i in range(0, len(data["image"]), batch_size):
        yield {key: value[i : i + batch_size] for key, value in data.items()}


def predict(model: nn.Module, batch: dict, device) -> torch.Tensor:
    """The model's weights for a batch dict of `DemoDataset` items (its view when present)."""
    view = batch.get("view")
    x = batch["image"].to(device, non_blocking=True)
    if view is None:
        return model(x)
    return model(x, view.to(device, non_blocking=True))


def resolve_device(device: str) -> torch.device:
    """ "auto" -> CUDA when available, else CPU; "cuda" without CUDA is refused (InputError)."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device == "cuda" and not torch.cuda.is_available():
        raise InputError("device 'cuda' was asked for but torch sees no CUDA device")
    return torch.device(device)


def describe_device(device: torch.device, threads: int) -> str:
    """The device in words: the GPU's name, or the CPU's model and the torch threads."""
    if device.type == "cuda":
        return f"cuda ({torch.cuda.get_device_name(device)})"
    return f"cpu ({cpu_model_name()}, {threads} torch threads)"
