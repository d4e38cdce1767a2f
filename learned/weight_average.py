"""Stochastic weight averaging for `rgb2dmp train --average-from` (Izmailov et al., 2018).

From a given epoch on, the weights after each epoch are averaged with equal weight; the
averaged network's BatchNorm statistics are then measured afresh on a fixed set of augmented
training images (statistics averaged over weights are not the statistics of the averaged
weights). The averaged network is what the run evaluates and keeps from that epoch on.
"""

from __future__ import annotations

import copy
from pathlib import Path

import torch
from safetensors import SafetensorError, safe_open
from torch import nn

from rgb2dmp.learned.checkpoint import check_tensors_match
from rgb2dmp.learned.run_folder import save_tensors_atomic
from rgb2dmp.system.errors import InputError

__all__ = ["AVERAGE_FILE", "WeightAverage"]

AVERAGE_FILE = "average.safetensors"
"""The running average in a run's resume folder."""


def _batchnorms(model: nn.Module) -> list[nn.modules.batchnorm._BatchNorm]:
    return [m for m in model.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]


class WeightAverage:
    """The running equal-weight mean of a network's parameters over epochs.

    Args:
        model: the network being trained; the average starts as a copy of it (not yet
            holding any epoch: `count` is 0 until the first `update`).
    """

    def __init__(self, model: nn.Module):
        self.model = copy.deepcopy(model)
        self.count = 0

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        """Adds the current parameters of `model` (same architecture) to the mean."""
        self.count += 1
        for mean, value in zip(self.model.parameters(), model.parameters(), strict=True):
            mean.add_((value.detach() - mean) / self.count)

    @torch.no_grad()
    def recalibrate_batchnorm(self, batches, forward) -> None:
        """Measures the averaged network's BatchNorm statistics afresh.

        Args:
            batches: an iterable of batch dicts (`DemoDataset` items stacked).
            forward: ``forward(model, batch)`` runs the network on a batch.
        """
        layers = _batchnorms(self.model)
        momenta = [m.momentum for m in layers]
        for layer in layers:
            layer.reset_running_stats()
            layer.momentum = None  # a cumulative mean over all batches
        self.model.train()
        for batch in batches:
            forward(self.model, batch)
        for layer, momentum in zip(layers, momenta, strict=True):
            layer.momentum = momentum
        self.model.eval()

    def save(self, folder: str | Path) -> None:
        """Writes the averaged state (weights and BatchNorm statistics) into `folder`,
        atomically."""
        path = Path(folder) / AVERAGE_FILE
        save_tensors_atomic(path, self.model.state_dict(), metadata={"count": str(self.count)})

    def load(self, folder: str | Path) -> None:
        """Reads the state `save` wrote (with the number of epochs it holds).

        Raises:
            InputError: the file is missing or unreadable, lacks its epoch count, or its
                tensors' names or shapes differ from the network's (named in the message).
        """
        path = Path(folder) / AVERAGE_FILE
        if not path.is_file():
            raise InputError(f"resume state: {path} is missing (the run averages weights)")
        try:
            with safe_open(str(path), "pt") as f:
                count = (f.metadata() or {}).get("count")
                tensors = {name: f.get_tensor(name) for name in f.keys()}
        except (OSError, SafetensorError) as error:
            raise InputError(
                f"resume state: {path} is not a readable safetensors file: {error}"
            ) from error
        if count is None or not count.isdigit():  # 0 before the first averaged epoch
            raise InputError(
                f"resume state: {path} has no valid epoch count in its metadata (got {count!r})"
            )
        check_tensors_match(tensors, self.model.state_dict(), f"resume state {path}", "the network")
        self.model.load_state_dict(tensors)
        self.count = int(count)
