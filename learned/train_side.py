"""`rgb2dmp train-side`: trains the neighbours' side network beside a two-sided Resnet-DMP.

The data are demo sets whose samples record ``meta.neighbour_balance`` (`rgb2dmp redraw-demos
--first-side neighbours` writes it) and their camera (``meta.camera``, ``meta.task_plane``).
The path network (``--paths``, a two-sided checkpoint, frozen) predicts each raw image's path
start once; the window around it (`rgb2dmp.learned.side_net.side_crop`, the start jittered by
``--start-jitter`` metres on the plane and the colours jittered, both redrawn every epoch from
``[seed, epoch, index]``) is the side network's input and the balance's sign its class
(cross-entropy, classes weighted by their inverse frequency in the training split). Adam,
learning rate halved every ``--lr-halve-every`` epochs; the model of the highest dev side
agreement is kept: how often the combined side (`side_from_logits`: the class's side, the path
network's own where it says "none" or its probability is below ``min_probability``) equals the
demo's own side, which in a set relabelled by the rule "neighbours" is that rule's side. After
each epoch ``min_probability`` is chosen on the dev split from OVERRIDE_PROBABILITIES (the
lowest of the best); the weighted loss makes the classes of the other leaves' sides more
frequent than they are, and the threshold takes that back where it costs sides.

Outputs in ``--out`` (`rgb2dmp.learned.run_folder`): ``model.safetensors`` + ``config.json``
(`rgb2dmp.learned.side_checkpoint`), ``losses.csv`` / ``losses.png`` per epoch, and ``last/`` to
resume the same command; a folder holding another run or a checkpoint is refused, and an epoch
whose loss diverges is logged, never kept, and stops the run; a new run that keeps no epoch
(refused data, Ctrl-C, a diverged first epoch) leaves the folder as it found it.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from torch.nn import functional as F  # noqa: N812 (torch's convention)

from rgb2dmp.learned.batches import describe_device, resolve_device
from rgb2dmp.learned.checkpoint import load_checkpoint
from rgb2dmp.learned.config_flags import (
    add_config_arguments,
    flag,
)
from rgb2dmp.learned.dataset import sample_view_features
from rgb2dmp.learned.perception import network_input
from rgb2dmp.learned.run_folder import Panel, RunFolder, run_epochs, trainer_main
from rgb2dmp.learned.side_checkpoint import load_side_checkpoint, save_side_checkpoint
from rgb2dmp.learned.side_net import (
    SIDE_CLASSES,
    NeighbourSideNet,
    balance_class,
    side_crop,
    side_from_logits,
)
from rgb2dmp.learned.view_head import side_of_logit
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import dataset_hash, dataset_roots, list_samples
from rgb2dmp.system.samples import load_sample

__all__ = ["SideData", "SideTrainConfig", "add_arguments", "main", "path_starts", "train_side"]

CSV_COLUMNS = (
    "epoch",
    "lr",
    "train_loss",
    "dev_loss",
    "dev_agreement",
    "paths_agreement",
    "min_probability",
)
PANELS = (
    Panel("weighted cross-entropy (3 classes)", (("train_loss", "train"), ("dev_loss", "dev"))),
    Panel(
        "dev sides equal to the demos'",
        (("dev_agreement", "with the side network"), ("paths_agreement", "path network alone")),
    ),
)
RESUMABLE_CHANGES = frozenset({"epochs", "max_minutes", "threads", "progress"})
"""Fields a resumed run may change; all others must equal the run's."""
OVERRIDE_PROBABILITIES = tuple(np.round(np.arange(0.0, 1.0, 0.05), 2).tolist())
"""The thresholds `min_probability` is chosen from."""


@dataclass
class SideTrainConfig:
    """The settings of ``rgb2dmp train-side`` (the CLI flags); each field's help (its
    metadata) says what it is."""

    paths: str = field(
        default="", metadata=flag("two-sided path checkpoint (frozen)", required=True)
    )
    data: list[str] = field(
        default_factory=list,
        metadata=flag(
            "demo sets with meta.neighbour_balance (each with train/, dev/)", required=True
        ),
    )
    out: str = field(default="", metadata=flag("checkpoint folder (created)", required=True))
    epochs: int = field(default=30, metadata=flag("passes over the training windows"))
    lr: float = field(default=1e-3, metadata=flag("initial Adam learning rate"))
    lr_halve_every: int = field(
        default=10, metadata=flag("epochs between halvings of the learning rate")
    )
    batch_size: int = field(default=32, metadata=flag("windows per step"))
    start_jitter: float = field(
        default=0.005, metadata=flag("start jitter, m on the plane (standard deviation)")
    )
    seed: int = field(default=0, metadata=flag("seed of initialisation, order and jitter"))
    threads: int = field(default=2, metadata=flag("torch CPU threads"))
    max_minutes: float | None = field(
        default=None,
        metadata=flag("stop after the epoch that overruns this wall time, min; none: no limit"),
    )
    progress: bool = field(default=True, metadata=flag("no tqdm progress bar"))

    def __post_init__(self):
        for name in ("epochs", "batch_size", "lr_halve_every", "threads"):
            if getattr(self, name) < 1:
                raise InputError(f"{name} must be >= 1; got {getattr(self, name)}")
        if self.seed < 0:
            raise InputError(f"seed must be >= 0; got {self.seed}")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise InputError(f"lr must be a finite number > 0; got {self.lr}")
        if not (math.isfinite(self.start_jitter) and self.start_jitter >= 0):
            raise InputError(f"start_jitter must be a finite number >= 0; got {self.start_jitter}")
        if self.max_minutes is not None and not (
            math.isfinite(self.max_minutes) and self.max_minutes > 0
        ):
            raise InputError(f"max_minutes must be a finite number > 0; got {self.max_minutes}")
        if not (self.paths and self.data and self.out):
            raise InputError("paths, data and out must be given")
        self.paths = str(self.paths)
        self.out = str(self.out)
        self.data = [str(r) for r in dataset_roots([str(d) for d in self.data])]

    def settings(self) -> dict:
        """The fields a resumed run must share with the run it continues."""
        return {k: v for k, v in asdict(self).items() if k not in RESUMABLE_CHANGES}


def path_starts(model, config: dict, images, views) -> tuple[np.ndarray, np.ndarray]:
    """A two-sided path network's start pixels (the mean of its two paths' starts, as its side
    classifier sees them; (B, 2) pixels of the 640 x 480 images) and its own sides (+1 right)."""
    starts, sides = [], []
    with torch.no_grad():
        for image, view in zip(images, views, strict=True):
            x = network_input(image, config)
            v = torch.tensor(view, dtype=torch.float32)[None]
            right, left, logit = model.forward_sides(x, v)
            start = model.view_head.path_start(right, left)[0].numpy()
            h, w = image.shape[:2]
            starts.append(start * [w, h])
            sides.append(int(side_of_logit(logit)[0]))
    return np.array(starts), np.array(sides)


class SideData:
    """One split of the demo sets: images, camera fx and distance, the path network's starts
    and sides, the balance classes and the demos' sides.

    Raises:
        InputError: a sample without ``meta.neighbour_balance`` or its side (naming it).
    """

    def __init__(self, roots, split: str, model, config: dict):
        samples = [load_sample(d) for r in roots for d in list_samples(r, split)]
        if not samples:
            raise InputError(f"split {split!r}: no samples in {[str(r) for r in roots]}")
        for s in samples:
            if "neighbour_balance" not in s.meta:
                raise InputError(
                    f"sample {s.name}: meta has no 'neighbour_balance'; relabel the set with "
                    "`rgb2dmp redraw-demos --first-side neighbours`"
                )
            if s.meta.get("sweep", {}).get("side") not in (-1, 1):
                raise InputError(f"sample {s.name}: meta.sweep.side must be -1 or 1 (its side)")
        self.images = [s.image for s in samples]
        views = [sample_view_features(s) for s in samples]
        self.fx = np.array([float(s.meta["camera"]["fx"]) for s in samples])
        self.distance = np.array([v[2] for v in views])
        self.labels = np.array([balance_class(s.meta["neighbour_balance"]) for s in samples])
        self.demo_sides = np.array([int(s.meta["sweep"]["side"]) for s in samples])
        self.starts, self.path_sides = path_starts(model, config, self.images, views)

    def __len__(self) -> int:
        return len(self.images)

    def windows(self, indices, rng: np.random.Generator | None, jitter_m: float) -> torch.Tensor:
        """uint8 windows (B, 3, H, W) of `indices`; with `rng`, jittered start and colours."""
        out = []
        for i in indices:
            start = self.starts[i]
            if rng is not None:
                start = start + rng.normal(0.0, jitter_m * self.fx[i] / self.distance[i], 2)
            window = side_crop(self.images[i], start, self.fx[i], self.distance[i])
            if rng is not None:
                gain = rng.uniform(0.8, 1.2, 3)
                shift = rng.uniform(-20.0, 20.0, 3)
                window = np.clip(window * gain + shift, 0, 255).astype(np.uint8)
            out.append(window.transpose(2, 0, 1))
        return torch.from_numpy(np.ascontiguousarray(np.stack(out)))


def _evaluate(net, data: SideData, class_weight) -> dict:
    net.eval()
    logits = []
    with torch.no_grad():
        for i in range(0, len(data), 64):
            logits.append(net(data.windows(range(i, min(i + 64, len(data))), None, 0.0)))
    logits = torch.cat(logits)
    labels = torch.from_numpy(data.labels)
    fallback = torch.from_numpy(data.path_sides)
    agreements = [
        float(np.mean(side_from_logits(logits, fallback, p).numpy() == data.demo_sides))
        for p in OVERRIDE_PROBABILITIES
    ]
    best = int(np.argmax(agreements))
    return {
        "dev_loss": float(F.cross_entropy(logits, labels, weight=class_weight)),
        "dev_agreement": agreements[best],
        "min_probability": OVERRIDE_PROBABILITIES[best],
        "dev_agreement_argmax": agreements[0],
        "paths_agreement": float(np.mean(data.path_sides == data.demo_sides)),
        "confusion": [
            [int(np.sum((data.labels == a) & (logits.argmax(1).numpy() == b))) for b in range(3)]
            for a in range(3)
        ],
    }


def train_side(cfg: SideTrainConfig, command: str) -> dict:
    """Runs (or resumes) a training run; see the module docstring.

    Returns:
        Summary: best (the kept epoch's record, None if none), diverged (the message of a
        diverged run, else None).

    Raises:
        InputError: ``cfg.out`` holds a run this one may not write into (`RunFolder.open`),
            ``cfg.paths`` is not a two-sided checkpoint, or the data are refused.
    """
    run = RunFolder(cfg.out)
    with run.opened(cfg.settings()) as state:
        return _train_side(cfg, command, run, state)


def _train_side(cfg: SideTrainConfig, command: str, run: RunFolder, state: dict | None) -> dict:
    """`train_side` in its opened folder `run`, from the resume state `state` (None: a new
    run)."""
    torch.manual_seed(cfg.seed)  # the network's initial weights
    torch.set_num_threads(cfg.threads)
    device = resolve_device("cpu")
    model, config = load_checkpoint(cfg.paths)
    if getattr(model, "view_head", None) is None:
        raise InputError(f"--paths {cfg.paths}: not a two-sided (view-conditioned) checkpoint")
    t0 = time.perf_counter()
    train, dev = (SideData(cfg.data, s, model, config) for s in ("train", "dev"))
    counts = np.bincount(train.labels, minlength=3)
    named = dict(zip(SIDE_CLASSES, counts.tolist(), strict=True))
    if counts.min() == 0:
        raise InputError(f"the training split lacks a class: counts {named}")
    class_weight = torch.tensor(counts.sum() / (3.0 * counts), dtype=torch.float32)
    print(
        f"train-side: {len(train)} train / {len(dev)} dev windows "
        f"(classes {named}), starts in "
        f"{time.perf_counter() - t0:.0f} s",
        flush=True,
    )
    net = NeighbourSideNet()
    optimizer = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    data_hash = dataset_hash(cfg.data, ("train", "dev"))

    def epoch_order(epoch: int) -> np.ndarray:
        epoch_rng = np.random.default_rng([cfg.seed, epoch])
        order = epoch_rng.permutation(len(train))
        torch.manual_seed(int(epoch_rng.integers(2**62)))  # dropout: the same after a resume
        return order

    def batch_loss(epoch: int, offset: int, idx: np.ndarray) -> torch.Tensor:
        rng = np.random.default_rng([cfg.seed, epoch, int(idx[0])])
        x = train.windows(idx, rng, cfg.start_jitter)
        return F.cross_entropy(net(x), torch.from_numpy(train.labels[idx]), weight=class_weight)

    def describe(record: dict) -> str:
        return (
            f"train loss {record['train_loss']:.3f}, dev loss "
            f"{record['dev_loss']:.3f}, dev sides {record['dev_agreement']:.3f} at min "
            f"probability {record['min_probability']} ({record['dev_agreement_argmax']:.3f} at "
            f"0; path network alone {record['paths_agreement']:.3f}), confusion "
            f"{record['confusion']}"
        )

    def save_best(record: dict) -> None:
        save_side_checkpoint(
            run.out,
            net,
            {
                "paths_checkpoint": cfg.paths,
                "min_probability": record["min_probability"],
                "command": command,
                "data": cfg.data,
                "data_hash": data_hash,
                "epoch": record["epoch"],
                "dev": {k: v for k, v in record.items() if k not in ("epoch", "lr")},
                "train_classes": counts.tolist(),
                "wall_time_s": time.perf_counter() - t0,
                "device": describe_device(device, cfg.threads),
            },
            overwrite=True,
        )

    summary = run_epochs(
        run,
        state,
        cfg,
        net,
        optimizer,
        epoch_order=epoch_order,
        batch_loss=batch_loss,
        evaluate=lambda: _evaluate(net, dev, class_weight),
        best_key="dev_agreement",
        unlogged="confusion",
        describe=describe,
        save_best=save_best,
        columns=CSV_COLUMNS,
        panels=PANELS,
        t0=t0,
    )
    if summary["best"] is not None:
        load_side_checkpoint(run.out)  # the kept model loads and matches its path network
    return summary


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_config_arguments(parser, SideTrainConfig)


def main(args: argparse.Namespace) -> int:
    return trainer_main(args, SideTrainConfig, train_side, "train-side")
