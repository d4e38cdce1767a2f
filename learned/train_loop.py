"""The training run of ``rgb2dmp train`` (the paper's Section III): `train`.

Adam, learning rate halved every ``lr_halve_every`` epochs, online augmentation
(`rgb2dmp.learned.augment`), the smooth-L1 loss of `rgb2dmp.learned.losses`, the model of
lowest dev loss kept. An "epoch" is one pass over the ``copies`` augmented copies of every
training sample (the paper: 100 copies, 150 epochs).

The dev loss is measured on a fixed set: ``dev_copies`` augmented copies of every dev sample
drawn once with the default augmentation (the paper's dev protocol) plus the raw samples; the
best model is chosen on the augmented copies, or on the raw samples with dev_copies = 0. With
``average_from = E`` the weights of epochs E, E + 1, ... are averaged
(`rgb2dmp.learned.weight_average`) and from epoch E on the averaged network is the one
evaluated and kept. The run folder (`rgb2dmp.learned.run_folder`) holds the best model, the
loss log and the resume state; an epoch whose loss diverges is logged, never kept, and stops
the run (a new run that keeps no epoch leaves the folder as it found it, Ctrl-C included).

The data choose the network by their kind (`rgb2dmp.system.sample_kinds.SampleKind`): its DoFs
give ``n_dofs`` and its target mask the 4-channel input (`rgb2dmp.learned.grasp_input`), both
recorded in the checkpoint's config; a grasp set (x, y and yaw with the target's mask) trains
a 4-channel, 3-DoF Resnet-DMP (the loss on the yaw as yaw / 2 pi) and its loss log adds the
dev yaw error in degrees; an xy set the 3-channel (1 for VIMEDNet), 2-DoF network.

Under ``torchrun --nproc-per-node N`` the ranks share each global batch of ``batch_size``
items (`rgb2dmp.learned.distributed`); rank 0 evaluates and writes the run folder. One process
runs exactly as without torchrun.
"""

from __future__ import annotations

import math
import sys
import time
from contextlib import nullcontext
from dataclasses import asdict
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from rgb2dmp.learned.augment import Augmentation, AugmentationConfig
from rgb2dmp.learned.batches import batches, describe_device, predict, resolve_device, stack
from rgb2dmp.learned.checkpoint import build_model, load_checkpoint, model_config, save_checkpoint
from rgb2dmp.learned.dataset import DemoDataset
from rgb2dmp.learned.distributed import Ranks, start_ranks
from rgb2dmp.learned.dmp_torch import DmpDecoder
from rgb2dmp.learned.losses import path_losses, path_rmse_px, training_loss, yaw_error_deg
from rgb2dmp.learned.run_folder import Panel, RunFolder, divergence
from rgb2dmp.learned.train_config import TrainConfig
from rgb2dmp.learned.train_init import init_model, mean_demo_weights, parameter_groups
from rgb2dmp.learned.weight_average import WeightAverage
from rgb2dmp.system.atomic_files import deferred_interrupt
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import IMAGE_SIZE_HW
from rgb2dmp.system.sample_sets import dataset_hash
from rgb2dmp.system.viewpoint import VIEW_FEATURE_NAMES

__all__ = ["BN_CALIBRATION_IMAGES", "CSV_COLUMNS", "train"]

CSV_COLUMNS = (
    "epoch",
    "lr",
    "train_loss",
    "dev_loss",
    "dev_raw_loss",
    "dev_rmse_px",
    "dev_raw_rmse_px",
    "epoch_time_s",
    "wall_time_s",
    "averaged_epochs",
)
PANELS = (
    Panel("smooth-L1 loss (normalised path)", (("train_loss", "train"), ("dev_loss", "dev")), True),
    Panel(
        "path RMSE [px, 640x480]",
        (("dev_rmse_px", "dev (augmented)"), ("dev_raw_rmse_px", "dev (raw)")),
    ),
)
YAW_COLUMNS = ("dev_yaw_deg", "dev_raw_yaw_deg")
"""The columns the loss log of a run on paths with a yaw adds: the dev yaw error (mean
absolute, degrees)."""
YAW_PANEL = Panel(
    "yaw error [deg]", (("dev_yaw_deg", "dev (augmented)"), ("dev_raw_yaw_deg", "dev (raw)"))
)
BN_CALIBRATION_IMAGES = 512
"""Augmented training images on which a weight average's BatchNorm statistics are measured."""


def _augmentation(cfg: TrainConfig):
    return Augmentation(AugmentationConfig(flip_p=cfg.flip_p))


def _calibration_set(
    cfg: TrainConfig, n_samples: int, augmentation, common: dict
) -> dict[str, torch.Tensor]:
    """A fixed set of augmented training images (every one of the `n_samples`, then copies, up
    to BN_CALIBRATION_IMAGES evenly spaced) for a weight average's BatchNorm statistics."""
    copies = max(1, math.ceil(BN_CALIBRATION_IMAGES / n_samples))
    data = DemoDataset(
        cfg.data, "train", augmentation=augmentation, copies=copies, seed=cfg.seed + 2, **common
    )
    count = min(BN_CALIBRATION_IMAGES, len(data))
    return stack(data, np.linspace(0, len(data) - 1, count).round().astype(int))


@torch.no_grad()
def _evaluate(model, data, decoder, device, batch_size=64) -> tuple[float, ...]:
    """(mean loss, mean path RMSE in px[, mean yaw error in degrees for 3-DoF paths]) of
    `model` on a stacked batch dict."""
    model.eval()
    errors = {path_losses: [], path_rmse_px: []}
    if data["path"].shape[1] == 3:
        errors[yaw_error_deg] = []
    for batch in batches(data, batch_size):
        y = batch["path"].to(device)
        pred = decoder(predict(model, batch, device))
        for error, values in errors.items():
            values.append(error(pred, y))
    return tuple(float(torch.cat(values).mean()) for values in errors.values())


def _lr_at(cfg: TrainConfig, epoch: int) -> float:
    return cfg.lr * 0.5 ** (epoch // cfg.lr_halve_every)


class _BatchLoss(nn.Module):
    """`training_loss` of a batch as a module's forward (what DistributedDataParallel wraps)."""

    def __init__(self, model: nn.Module, decoder: DmpDecoder, device: torch.device):
        super().__init__()
        self.model, self.decoder, self.device = model, decoder, device

    def forward(self, batch: dict) -> torch.Tensor:
        return training_loss(self.model, batch, self.decoder, self.device)


def _train_epoch(cfg, epoch, model, batch_loss, optimizer, train_set, device, ranks) -> float:
    """One pass over the augmented training copies, this rank's shard of each batch; the mean
    training loss over all ranks' items."""
    train_set.set_epoch(epoch)
    generator = torch.Generator().manual_seed(cfg.seed * 100003 + epoch)
    global_batch = min(cfg.batch_size, len(train_set))
    # What DataLoader(shuffle=True, generator=generator) samples, sharded over the ranks.
    batches = torch.utils.data.BatchSampler(
        torch.utils.data.RandomSampler(train_set, generator=generator),
        cfg.batch_size,
        drop_last=len(train_set) > cfg.batch_size,
    )
    loader = torch.utils.data.DataLoader(
        train_set,
        batch_sampler=ranks.shard(batches),
        generator=generator,
        num_workers=cfg.workers,
        pin_memory=device.type == "cuda",
    )
    model.train()
    total, count = 0.0, 0
    bar = tqdm(
        loader,
        desc=f"epoch {epoch + 1}/{cfg.epochs}",
        leave=False,
        disable=not (cfg.progress and ranks.main),
        file=sys.stderr,
    )
    with bar:  # closed however the epoch ends (Ctrl-C included)
        for batch in bar:
            n = len(batch["path"])
            loss = batch_loss(batch)
            optimizer.zero_grad(set_to_none=True)
            # The ranks' gradients are averaged: each rank's mean loss weighted by its share of
            # the global batch gives the global batch's mean (a factor of 1 on one rank).
            (loss * (n * ranks.world_size / global_batch)).backward()
            optimizer.step()
            total += loss.item() * n
            count += n
            bar.set_postfix(loss=f"{total / count:.3g}")
    total, count = ranks.sum([total, count])
    return total / max(count, 1)


def train(cfg: TrainConfig, command: str = "") -> dict[str, Any]:
    """Runs (or resumes) a training run; see the module docstring.

    Args:
        cfg: the settings.
        command: the exact command line, recorded in the checkpoint.

    Returns:
        Summary: rank (this process's; the others but rank 0 only train), best_epoch,
        best_dev_loss, epochs_done, wall_time_s, history (list of rows), diverged (the message
        of a diverged run, else None).

    Raises:
        InputError: ``cfg.out`` holds a run this one may not write into (`RunFolder.open`),
            or the data or ``init_from`` are refused.
    """
    ranks, device = start_ranks(resolve_device(cfg.device))
    try:
        return _train(cfg, command, ranks, device)
    finally:
        ranks.stop()


def _train(cfg: TrainConfig, command: str, ranks: Ranks, device: torch.device) -> dict[str, Any]:
    """`train` as one of `ranks`, on `device`; rank 0 holds the run folder open
    (`RunFolder.opened`: a new run that commits no epoch leaves no trace there)."""
    run = RunFolder(cfg.out)
    # Rank 0 checks and creates the folder before the others read it.
    with run.opened(cfg.settings(), resume=cfg.resume) if ranks.main else nullcontext() as state:
        ranks.barrier()
        if not ranks.main:
            state = run.open(cfg.settings(), resume=cfg.resume)
        return _run(cfg, command, ranks, device, run, state)


def _run(
    cfg: TrainConfig,
    command: str,
    ranks: Ranks,
    device: torch.device,
    run: RunFolder,
    state: dict | None,
) -> dict[str, Any]:
    """The run of `_train` in its folder `run`, from the resume state `state` (None: a new
    run)."""
    torch.set_num_threads(cfg.threads)
    torch.set_flush_denormal(True)  # subnormal activations slow CPU convolutions several-fold
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    augmentation = _augmentation(cfg)
    common = dict(
        n_points=cfg.n_points,
        input_size=cfg.input_size,
        grayscale=cfg.model == "vimednet",
        first_try_only=cfg.first_try_only,
        view_features=cfg.view_features,
    )
    train_set = DemoDataset(
        cfg.data, "train", augmentation=augmentation, copies=cfg.copies, seed=cfg.seed, **common
    )
    if min(cfg.batch_size, len(train_set)) < ranks.world_size:
        raise InputError(
            f"batch_size {cfg.batch_size} over {len(train_set)} training items leaves some of "
            f"the {ranks.world_size} ranks no item; give each rank at least one"
        )
    kind = train_set.kind
    dev_raw = DemoDataset(cfg.data, "dev", augmentation=None, **common)
    if dev_raw.kind != kind:
        raise InputError(
            f"data: the train split holds {kind.name} samples, the dev split "
            f"{dev_raw.kind.name} samples"
        )
    dev_data = stack(dev_raw)
    dev_aug_data = dev_data
    if cfg.dev_copies > 0:
        dev_aug = DemoDataset(
            cfg.data,
            "dev",
            augmentation=augmentation,
            copies=cfg.dev_copies,
            seed=cfg.seed + 1,
            **common,
        )
        dev_aug_data = stack(dev_aug)

    arch = model_config(
        cfg.model,
        n_dofs=train_set.n_dofs,
        in_channels=train_set.in_channels,
        n_kernels=cfg.n_kernels,
        input_size=cfg.input_size,
        n_points=cfg.n_points,
        image_size_hw=IMAGE_SIZE_HW,
        n_view_features=len(VIEW_FEATURE_NAMES) if cfg.view_features else 0,
    )
    provenance = {}
    if cfg.init_from is None:
        model = build_model(arch)
        # Start the head at the mean demo: the first epochs then learn the image, not the offset.
        model.set_output_bias(torch.as_tensor(mean_demo_weights(train_set, cfg.n_kernels)))
    else:
        model, init_config = init_model(arch, cfg.init_from)
        provenance = {
            "init_from": str(cfg.init_from),
            "init_from_command": init_config.get("command", ""),
            "init_from_data_hash": init_config.get("data_hash", ""),
            "init_from_input_size": init_config["input_size"],
        }
    model.to(device)
    model.use_channels_last()
    model.use_bfloat16_trunk(cfg.bfloat16)
    decoder = DmpDecoder(cfg.n_kernels, cfg.n_points).to(device)
    batch_loss = ranks.wrap(_BatchLoss(model, decoder, device), device)
    optimizer = torch.optim.Adam(parameter_groups(model), lr=cfg.lr)
    provenance.update(
        command=command,
        data_hash=dataset_hash(cfg.data, ["train", "dev"]),
        device=describe_device(device, cfg.threads),
        torch_version=torch.__version__,
        train_config=asdict(cfg),
    )
    if ranks.world_size > 1:
        provenance["ranks"] = ranks.world_size

    average = calibration = None
    if cfg.average_from is not None and ranks.main:
        average = WeightAverage(model)
        calibration = _calibration_set(cfg, train_set.n_samples, augmentation, common)
    start_epoch, best, best_epoch, history, wall0 = 0, math.inf, -1, [], 0.0
    if state is not None:
        model.load_state_dict(load_checkpoint(run.last)[0].state_dict())
        run.load_optimizer(optimizer, state)
        if average is not None:
            average.load(run.last)
        start_epoch = state["epoch"] + 1
        best, best_epoch = state["best_dev_loss"], state["best_epoch"]
        history, wall0 = state["history"], state["wall_time_s"]
        if ranks.main:
            print(f"resuming {run.out} after epoch {start_epoch} (best dev loss {best:.3g})")
    columns = CSV_COLUMNS + YAW_COLUMNS if kind.has_yaw else CSV_COLUMNS
    panels = PANELS + (YAW_PANEL,) if kind.has_yaw else PANELS
    t_start = time.perf_counter()

    def wall() -> float:
        return wall0 + time.perf_counter() - t_start

    diverged = None
    for epoch in range(start_epoch, cfg.epochs):
        out_of_time = (
            cfg.max_minutes is not None
            and bool(history)
            and wall() + history[-1]["epoch_time_s"] > 60.0 * cfg.max_minutes
        )
        if ranks.agree(out_of_time):
            if ranks.main:
                print(f"stopping before epoch {epoch + 1}: --max-minutes {cfg.max_minutes} reached")
            break
        t_epoch = time.perf_counter()
        lr = _lr_at(cfg, epoch)
        for group in optimizer.param_groups:
            group["lr"] = lr * group.get("lr_scale", 1.0)
        train_loss = _train_epoch(
            cfg, epoch, model, batch_loss, optimizer, train_set, device, ranks
        )
        if not ranks.main:  # rank 0 evaluates and writes; the others follow its divergence
            if ranks.agree(False):
                break
            continue
        kept = model
        if average is not None and epoch + 1 >= cfg.average_from:
            average.update(model)
            average.recalibrate_batchnorm(
                batches(calibration, cfg.batch_size), lambda m, b: predict(m, b, device)
            )
            kept = average.model
        dev_loss, dev_rmse, *dev_yaw = _evaluate(kept, dev_aug_data, decoder, device)
        dev_raw_loss, dev_raw_rmse, *dev_raw_yaw = _evaluate(kept, dev_data, decoder, device)
        row = {
            "epoch": epoch,
            "lr": lr,
            "train_loss": train_loss,
            "dev_loss": dev_loss,
            "dev_raw_loss": dev_raw_loss,
            "dev_rmse_px": dev_rmse,
            "dev_raw_rmse_px": dev_raw_rmse,
            "epoch_time_s": time.perf_counter() - t_epoch,
            "averaged_epochs": 0 if kept is model else average.count,
        }
        if kind.has_yaw:
            row.update(zip(YAW_COLUMNS, dev_yaw + dev_raw_yaw, strict=True))
        row["wall_time_s"] = wall()
        history.append(row)
        diverged = divergence(row, ("train_loss", "dev_loss", "dev_raw_loss"))
        if ranks.agree(diverged is not None):
            if run.resumable:  # else nothing of the run is kept (`RunFolder.opened`)
                run.write_log(history, columns, panels)
            print(f"epoch {epoch + 1}/{cfg.epochs}: {diverged}", file=sys.stderr, flush=True)
            break
        selected = dev_loss if cfg.dev_copies > 0 else dev_raw_loss
        config = dict(arch, **provenance, epoch=epoch, wall_time_s=row["wall_time_s"])
        with deferred_interrupt():  # the epoch's files, all or none
            if selected < best:
                best, best_epoch = selected, epoch
                save_checkpoint(
                    run.out,
                    kept,
                    dict(config, best_dev_loss=best, averaged_epochs=row["averaged_epochs"]),
                    storage_dtype=cfg.storage_dtype,
                    overwrite=True,
                )
            save_checkpoint(run.last, model, dict(config, best_dev_loss=best), overwrite=True)
            if average is not None:
                average.save(run.last)
            run.save_state(
                optimizer,
                {
                    "settings": cfg.settings(),
                    "epoch": epoch,
                    "best_dev_loss": best,
                    "best_epoch": best_epoch,
                    "history": history,
                    "wall_time_s": row["wall_time_s"],
                },
            )
            run.write_log(history, columns, panels)
        yaw = f"; yaw {dev_yaw[0]:.1f} deg, raw {dev_raw_yaw[0]:.1f} deg" if kind.has_yaw else ""
        print(
            f"epoch {epoch + 1}/{cfg.epochs} lr {lr:.2e} train {row['train_loss']:.4g} "
            f"dev {dev_loss:.4g} ({dev_rmse:.1f} px; raw {dev_raw_rmse:.1f} px{yaw}) "
            f"{row['epoch_time_s']:.0f} s"
            f"{f' (average of {average.count})' if kept is not model else ''}"
            f"{' *' if best_epoch == epoch else ''}",
            flush=True,
        )
    return {
        "rank": ranks.rank,
        "best_epoch": best_epoch,
        "best_dev_loss": best,
        "epochs_done": len(history),
        "wall_time_s": wall(),
        "history": history,
        "diverged": diverged,
    }
