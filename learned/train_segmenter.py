"""`rgb2dmp train-segmenter`: trains the clutter segmenter (`rgb2dmp.learned.segmenter`) from
scratch, or on from a segmenter checkpoint's weights (``--init-from``), on one or more
segmentation data sets (`rgb2dmp generate-segmentation`; their splits are joined).

The images are resized to ``--input-hw`` (area interpolation) and their class masks alike
(nearest); each training batch is flipped horizontally and vertically at random and its colours
jittered (a gain and a shift per channel), all drawn from ``[seed, epoch, batch]``, so a resumed
run draws what the uninterrupted one would. The loss is the cross-entropy over the pixels with
class weights (1 / sqrt of each class's pixel share in the training split, scaled to a mean of
1): the objects cover a few percent of an image each. Adam, the learning rate halved every
``--lr-halve-every`` epochs; after each epoch the dev split's per-class IoU is measured at the
camera's full 640 x 480 (`rgb2dmp.learned.evaluate_segmenter.class_iou`) and the model of the
highest mean IoU over the four target kinds is kept.

Outputs in ``--out`` (`rgb2dmp.learned.run_folder`): ``model.safetensors`` + ``config.json``
(`rgb2dmp.learned.segmenter_checkpoint`), ``losses.csv`` / ``losses.png`` per epoch, and
``last/`` to resume the same command; a folder holding another run or a checkpoint is refused,
and an epoch whose loss diverges is logged, never kept, and stops the run; a new run that
keeps no epoch (refused data, Ctrl-C, a diverged first epoch) leaves the folder as it found it.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from torch.nn import functional as F  # noqa: N812 (torch's convention)

from rgb2dmp.learned.batches import describe_device
from rgb2dmp.learned.config_flags import (
    add_config_arguments,
    flag,
)
from rgb2dmp.learned.evaluate_segmenter import class_iou, predicted_classes
from rgb2dmp.learned.run_folder import Panel, RunFolder, run_epochs, trainer_main
from rgb2dmp.learned.segmentation_dataset import SegmentationSplit, segmentation_data_hash
from rgb2dmp.learned.segmenter import (
    CLASSES,
    DEFAULT_INPUT_HW,
    KINDS,
    Segmenter,
    unet_segmenter,
)
from rgb2dmp.learned.segmenter_checkpoint import load_segmenter, save_segmenter
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import dataset_roots

__all__ = [
    "SegmenterTrainConfig",
    "add_arguments",
    "augment_batch",
    "class_weights",
    "main",
    "train_segmenter",
]

CSV_COLUMNS = ("epoch", "lr", "train_loss", "dev_loss", "dev_target_miou", "dev_miou")
PANELS = (
    Panel("weighted cross-entropy (6 classes)", (("train_loss", "train"), ("dev_loss", "dev"))),
    Panel(
        "dev IoU",
        (("dev_target_miou", "mean of the 4 target kinds"), ("dev_miou", "mean of all 6 classes")),
    ),
)
RESUMABLE_CHANGES = frozenset({"epochs", "max_minutes", "threads", "progress"})
"""Fields a resumed run may change; all others must equal the run's."""


@dataclass
class SegmenterTrainConfig:
    """The settings of ``rgb2dmp train-segmenter`` (the CLI flags); each field's help (its
    metadata) says what it is."""

    data: list[str] = field(
        default_factory=list,
        metadata=flag(
            "segmentation data set(s), each with train/ and dev/ (their splits are joined)",
            required=True,
        ),
    )
    out: str = field(default="", metadata=flag("checkpoint folder (created)", required=True))
    epochs: int = field(default=40, metadata=flag("passes over the training images"))
    lr: float = field(default=1e-3, metadata=flag("initial Adam learning rate"))
    lr_halve_every: int = field(
        default=15, metadata=flag("epochs between halvings of the learning rate")
    )
    batch_size: int = field(default=8, metadata=flag("images per step"))
    input_hw: list[int] = field(
        default=DEFAULT_INPUT_HW,
        metadata=flag("network input height and width, multiples of 16", metavar="PX"),
    )
    width: int = field(default=16, metadata=flag("channels of the stem and the first level"))
    seed: int = field(default=0, metadata=flag("seed of initialisation, order and augmentation"))
    init_from: str | None = field(
        default=None,
        metadata=flag(
            "segmenter checkpoint whose weights start the run (its --width); none: from scratch"
        ),
    )
    threads: int = field(default=1, metadata=flag("torch CPU threads"))
    max_minutes: float | None = field(
        default=None,
        metadata=flag("stop after the epoch that overruns this wall time, min; none: no limit"),
    )
    progress: bool = field(default=True, metadata=flag("no tqdm progress bar"))

    def __post_init__(self):
        for name in ("epochs", "batch_size", "lr_halve_every", "threads", "width"):
            if getattr(self, name) < 1:
                raise InputError(f"{name} must be >= 1; got {getattr(self, name)}")
        if self.seed < 0:
            raise InputError(f"seed must be >= 0; got {self.seed}")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise InputError(f"lr must be a finite number > 0; got {self.lr}")
        self.input_hw = [int(v) for v in self.input_hw]
        if len(self.input_hw) != 2 or any(v < 16 or v % 16 for v in self.input_hw):
            raise InputError(
                f"input_hw must be a height and a width, multiples of 16; got {self.input_hw}"
            )
        if self.max_minutes is not None and not (
            math.isfinite(self.max_minutes) and self.max_minutes > 0
        ):
            raise InputError(f"max_minutes must be a finite number > 0; got {self.max_minutes}")
        if not (self.data and self.out):
            raise InputError("data and out must be given")
        self.data = [str(d) for d in dataset_roots(self.data)]
        self.out = str(self.out)
        if self.init_from is not None:
            self.init_from = str(self.init_from)

    def settings(self) -> dict:
        """The fields a resumed run must share with the run it continues."""
        return {k: v for k, v in asdict(self).items() if k not in RESUMABLE_CHANGES}


def class_weights(labels: torch.Tensor) -> torch.Tensor:
    """Cross-entropy class weights: 1 / sqrt(pixel share) of each class in `labels`, scaled to
    a mean of 1 over the classes (an absent class gets the largest present weight)."""
    share = torch.bincount(labels.reshape(-1), minlength=len(CLASSES)).double() / labels.numel()
    weight = share.clamp_min(1e-12).rsqrt()
    weight[share == 0] = weight[share > 0].max()
    return (weight / weight.mean()).float()


def augment_batch(
    inputs: torch.Tensor, labels: torch.Tensor, rng: np.random.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """Images (B, 3, h, w) uint8 and labels (B, h, w), each pair flipped left-right and up-down
    at random (the same flip for image and labels) and the image's colours jittered."""
    inputs, labels = inputs.clone(), labels.clone()
    for i in range(len(inputs)):
        dims = [d for d, flip in ((1, rng.random() < 0.5), (0, rng.random() < 0.5)) if flip]
        if dims:
            inputs[i] = inputs[i].flip([d + 1 for d in dims])
            labels[i] = labels[i].flip(dims)
    gain = torch.from_numpy(rng.uniform(0.8, 1.2, (len(inputs), 3, 1, 1))).float()
    shift = torch.from_numpy(rng.uniform(-20.0, 20.0, (len(inputs), 3, 1, 1))).float()
    jittered = (inputs.float() * gain + shift).clamp(0, 255).round().to(torch.uint8)
    return jittered, labels


def _start_network(cfg: SegmenterTrainConfig):
    """The network the run starts from, and what the checkpoint records of its start: a new
    U-Net of the run's width, or ``cfg.init_from``'s weights (float32).

    Raises:
        InputError: ``init_from`` is not a segmenter checkpoint of the run's width.
    """
    kwargs = {"stem": cfg.width, "widths": [cfg.width * 2**i for i in range(4)]}
    if cfg.init_from is None:
        return unet_segmenter(**kwargs), {}
    segmenter, config = load_segmenter(cfg.init_from)
    if config["model_kwargs"] != kwargs:
        raise InputError(
            f"--init-from {cfg.init_from}: its network {config['model_kwargs']} is not the "
            f"run's (--width {cfg.width}: {kwargs})"
        )
    return segmenter.model.train(), {
        "init_from": cfg.init_from,
        "init_from_command": config.get("command", ""),
        "init_from_data_hash": config.get("data_hash", ""),
    }


def _dev_figures(net, dev: SegmentationSplit, weight: torch.Tensor, input_hw) -> dict:
    net.eval()
    segmenter = Segmenter(net, input_hw)
    losses = []
    with torch.no_grad():
        for i in range(0, len(dev), 16):
            logits = net(dev.inputs[i : i + 16])
            loss = F.cross_entropy(logits, dev.labels[i : i + 16], weight=weight, reduction="sum")
            losses.append(float(loss) / dev.labels[i : i + 16][0].numel())
    iou = class_iou(predicted_classes(segmenter, dev), dev.masks)
    return {
        "dev_loss": float(np.sum(losses) / len(dev)),
        "dev_target_miou": float(np.mean([iou[k] for k in KINDS])),
        "dev_miou": float(np.mean(list(iou.values()))),
        "dev_iou": iou,
    }


def train_segmenter(cfg: SegmenterTrainConfig, command: str) -> dict:
    """Runs (or resumes) a training run; see the module docstring.

    Returns:
        Summary: best (the kept epoch's record, None if none), diverged (the message of a
        diverged run, else None).

    Raises:
        InputError: ``cfg.out`` holds a run this one may not write into (`RunFolder.open`),
            or the data are refused.
    """
    run = RunFolder(cfg.out)
    with run.opened(cfg.settings()) as state:
        return _train_segmenter(cfg, command, run, state)


def _train_segmenter(
    cfg: SegmenterTrainConfig, command: str, run: RunFolder, state: dict | None
) -> dict:
    """`train_segmenter` in its opened folder `run`, from the resume state `state` (None: a new
    run)."""
    torch.manual_seed(cfg.seed)  # the network's initial weights
    torch.set_num_threads(cfg.threads)
    t0 = time.perf_counter()
    train = SegmentationSplit.load(cfg.data, "train", cfg.input_hw, full=False)
    dev = SegmentationSplit.load(cfg.data, "dev", cfg.input_hw)
    weight = class_weights(train.labels)
    print(
        f"train-segmenter: {len(train)} train / {len(dev)} dev images at "
        f"{cfg.input_hw[1]} x {cfg.input_hw[0]}, class weights "
        f"{ {c: round(float(w), 2) for c, w in zip(CLASSES, weight, strict=True)} }, loaded in "
        f"{time.perf_counter() - t0:.0f} s",
        flush=True,
    )
    net, init = _start_network(cfg)
    optimizer = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    data_hash = segmentation_data_hash(cfg.data, ("train", "dev"))

    def batch_loss(epoch: int, offset: int, indices: np.ndarray) -> torch.Tensor:
        idx = torch.from_numpy(indices)
        rng = np.random.default_rng([cfg.seed, epoch, offset])
        x, y = augment_batch(train.inputs[idx], train.labels[idx], rng)
        return F.cross_entropy(net(x), y, weight=weight)

    def describe(record: dict) -> str:
        return (
            f"train loss {record['train_loss']:.3f}, dev loss "
            f"{record['dev_loss']:.3f}, dev IoU of the target kinds "
            f"{record['dev_target_miou']:.3f} (per class "
            f"{ {k: round(v, 3) for k, v in record['dev_iou'].items()} })"
        )

    def save_best(record: dict) -> None:
        save_segmenter(
            run.out,
            net,
            cfg.input_hw,
            {
                "command": command,
                "data": cfg.data,
                "data_hash": data_hash,
                "train_config": asdict(cfg),
                "epoch": record["epoch"],
                "dev": {k: v for k, v in record.items() if k not in ("epoch", "lr")},
                "class_weights": weight.tolist(),
                "train_images": len(train),
                **init,
                "wall_time_s": time.perf_counter() - t0,
                "device": describe_device(torch.device("cpu"), cfg.threads),
            },
            overwrite=True,
        )

    summary = run_epochs(
        run,
        state,
        cfg,
        net,
        optimizer,
        epoch_order=lambda epoch: np.random.default_rng([cfg.seed, epoch]).permutation(len(train)),
        batch_loss=batch_loss,
        evaluate=lambda: _dev_figures(net, dev, weight, cfg.input_hw),
        best_key="dev_target_miou",
        unlogged="dev_iou",
        describe=describe,
        save_best=save_best,
        columns=CSV_COLUMNS,
        panels=PANELS,
        t0=t0,
    )
    if summary["best"] is not None:
        load_segmenter(run.out)  # the kept model loads
    return summary


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser, SegmenterTrainConfig)


def main(args: argparse.Namespace) -> int:
    return trainer_main(args, SegmenterTrainConfig, train_segmenter, "train-segmenter")
