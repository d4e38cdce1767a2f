"""Training in several processes: ``torchrun --nproc-per-node N rgb2dmp train ...``.

torchrun starts N ranks and tells each its RANK, LOCAL_RANK and WORLD_SIZE; `start_ranks` joins
them into one process group (gloo on the CPU, nccl on GPUs, one GPU a rank). Every rank draws
the same shuffled global batches; each takes its contiguous shard of every batch (`shard`) and
augments only those items (an item's augmentation is drawn from its own seed, whichever rank
loads it: `DemoDataset`), so the shards together are the one-process batch. DistributedData-
Parallel averages the gradients; in a training step every BatchNorm normalises by the whole
global batch's statistics, its sums all-reduced over the ranks (`wrap`; torch's SyncBatchNorm
does this on GPUs only). Rank 0 alone evaluates, logs and writes the run folder; the other ranks
follow its decision to stop (`agree`). Without torchrun there is one rank and nothing here acts.
"""

from __future__ import annotations

import contextvars
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import torch
from torch import nn

from rgb2dmp.system.errors import InputError

__all__ = ["Ranks", "start_ranks"]


@dataclass(frozen=True)
class Ranks:
    """This process's place among the training processes.

    Attributes:
        rank: this process's rank, 0 <= rank < world_size (0 writes the run folder).
        world_size: the number of ranks (1: an ordinary, single-process run).
    """

    rank: int = 0
    world_size: int = 1

    @property
    def main(self) -> bool:
        """Whether this rank evaluates, logs and writes the run folder."""
        return self.rank == 0

    def shard(self, batches: Iterable[list[int]]) -> _Shard:
        """This rank's contiguous part of every global batch of indices (all of it on one
        rank)."""
        return _Shard(batches, self.rank, self.world_size)

    def wrap(self, module: nn.Module, device: torch.device) -> nn.Module:
        """`module` (a training step's forward) under DistributedDataParallel, its BatchNorm
        layers normalising by the global batch in that forward; itself on one rank."""
        if self.world_size == 1:
            return module
        for layer in module.modules():
            if type(layer) is nn.BatchNorm2d:
                layer.__class__ = _GlobalBatchNorm2d  # the same layer, one forward added
        ids = [device.index] if device.type == "cuda" else None
        group = torch.distributed.new_group()  # the statistics' sums apart from DDP's
        return nn.parallel.DistributedDataParallel(_GlobalBatch(module, group), device_ids=ids)

    def sum(self, values: list[float]) -> list[float]:
        """The sums over the ranks of `values` (float64)."""
        if self.world_size == 1:
            return values
        tensor = torch.tensor(values, dtype=torch.float64)
        torch.distributed.all_reduce(tensor)
        return tensor.tolist()

    def agree(self, flag: bool) -> bool:
        """Rank 0's `flag`, on every rank (the others' are ignored)."""
        if self.world_size == 1:
            return flag
        tensor = torch.tensor([int(flag)])
        torch.distributed.broadcast(tensor, src=0)
        return bool(tensor.item())

    def barrier(self) -> None:
        """Waits until every rank is here."""
        if self.world_size > 1:
            torch.distributed.barrier()

    def stop(self) -> None:
        """Leaves the process group (a no-op on one rank)."""
        if self.world_size > 1:
            torch.distributed.destroy_process_group()


class _Shard:
    """A batch sampler of one rank's part of each global batch: items [n r / W, n (r + 1) / W)
    of a batch of n items, for rank r of W."""

    def __init__(self, batches: Iterable[list[int]], rank: int, world_size: int):
        self.batches, self.rank, self.world_size = batches, rank, world_size

    def __iter__(self) -> Iterator[list[int]]:
        for batch in self.batches:
            n = len(batch)
            yield batch[n * self.rank // self.world_size : n * (self.rank + 1) // self.world_size]

    def __len__(self) -> int:
        return len(self.batches)


_STATISTICS_GROUP = contextvars.ContextVar("statistics_group", default=None)
"""The process group whose global batch a `_GlobalBatchNorm2d` normalises by (None: its own)."""


class _GlobalBatch(nn.Module):
    """`module`'s forward, its `_GlobalBatchNorm2d` layers normalising by the ranks' batch."""

    def __init__(self, module: nn.Module, group):
        super().__init__()
        self.module, self.group = module, group

    def forward(self, *args, **kwargs):
        token = _STATISTICS_GROUP.set(self.group)
        try:
            return self.module(*args, **kwargs)
        finally:
            _STATISTICS_GROUP.reset(token)


class _SumOverRanks(torch.autograd.Function):
    """A tensor's sum over the ranks of `group`, its gradient the gradients' sum (each rank's
    loss depends on every rank's contribution)."""

    @staticmethod
    def forward(ctx, tensor: torch.Tensor, group) -> torch.Tensor:
        ctx.group = group
        total = tensor.clone(memory_format=torch.contiguous_format)
        torch.distributed.all_reduce(total, group=group)
        return total

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        return _SumOverRanks.apply(grad, ctx.group), None


class _GlobalBatchNorm2d(nn.BatchNorm2d):
    """BatchNorm2d that in training inside `_GlobalBatch` normalises by the statistics of all
    ranks' items (mean, then variance: their sums all-reduced, differentiably) and updates its
    running statistics by them; elsewhere (evaluation, a weight average's recalibration) it is
    BatchNorm2d."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        group = _STATISTICS_GROUP.get()
        if group is None or not self.training:
            return super().forward(x)
        c = x.shape[1]
        xf = x.float()
        total = _SumOverRanks.apply(
            torch.cat([xf.sum((0, 2, 3)), xf.new_tensor([xf.numel() // c])]), group
        )
        n = total[c]
        centred = xf - (total[:c] / n).view(1, c, 1, 1)
        var = _SumOverRanks.apply((centred * centred).sum((0, 2, 3)), group) / n
        with torch.no_grad():
            self.num_batches_tracked.add_(1)
            factor = (
                1.0 / float(self.num_batches_tracked) if self.momentum is None else self.momentum
            )
            self.running_mean.lerp_(total[:c] / n, factor)
            self.running_var.lerp_(var * n / (n - 1), factor)
        y = centred * torch.rsqrt(var + self.eps).view(1, c, 1, 1)
        if self.affine:
            y = y * self.weight.view(1, c, 1, 1) + self.bias.view(1, c, 1, 1)
        return y.to(x.dtype)


def start_ranks(device: torch.device) -> tuple[Ranks, torch.device]:
    """Joins the ranks torchrun started (WORLD_SIZE > 1), or returns the one rank.

    Args:
        device: the run's device; under torchrun a CUDA run's rank takes GPU LOCAL_RANK.

    Returns:
        (ranks, the rank's device).

    Raises:
        InputError: a CUDA run with more ranks on a node than GPUs.
    """
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    if world_size == 1:
        return Ranks(), device
    rank, local_rank = int(os.environ["RANK"]), int(os.environ["LOCAL_RANK"])
    if device.type == "cuda":
        if local_rank >= torch.cuda.device_count():
            raise InputError(
                f"torchrun started {local_rank + 1} or more ranks on a node with "
                f"{torch.cuda.device_count()} GPU(s); use one rank a GPU"
            )
        device = torch.device("cuda", local_rank)
        torch.cuda.set_device(device)
    torch.distributed.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return Ranks(rank, world_size), device
