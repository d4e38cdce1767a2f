"""`rgb2dmp train`: trains Resnet-DMP or VIMEDNet on a demo dataset (the paper's Section III).

Adam, learning rate halved every `lr_halve_every` epochs, batch 32, online augmentation
(`rgb2dmp.learned.augment`), smooth-L1 loss between the decoded predicted path and the
demonstrated path (both normalised: x / 640, y / 480; yaw / 2 pi for a third DoF), the model of
lowest dev loss kept. An "epoch" is one pass over the `copies` augmented copies of every
training sample (the paper: 100 copies, 150 epochs).

Outputs in ``--out``:
  * ``model.safetensors`` + ``config.json``: the best model so far (`rgb2dmp.learned.checkpoint`).
  * ``losses.csv`` and ``losses.png``: per-epoch train and dev losses (and dev RMSE in px).
  * ``last/``: the resume state after the last finished epoch (model, optimizer flattened into
    safetensors, ``state.json``, and with ``--average-from`` the running weight average);
    running the same command again continues from it.

The dev loss is measured on a fixed set: `dev_copies` augmented copies of every dev sample
drawn once with the default augmentation (the paper's dev protocol) plus the raw samples;
the best model is chosen on the augmented copies, or on the raw samples with dev_copies = 0.
With ``--average-from E`` the weights of epochs E, E + 1, ... are averaged
(`rgb2dmp.learned.weight_average`) and from epoch E on the averaged network is the one
evaluated and kept.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import shlex
import sys
import time
from dataclasses import MISSING, asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import load_file, save_file
from torch import nn
from torch.nn import functional as F  # noqa: N812 (torch's convention)

from rgb2dmp.learned.checkpoint import (
    ARCHITECTURES,
    build_model,
    config_view_features,
    flatten_optimizer,
    load_checkpoint,
    load_config,
    model_config,
    save_checkpoint,
    unflatten_optimizer,
)
from rgb2dmp.learned.cpu_info import cpu_model_name
from rgb2dmp.learned.dataset import IMAGE_SIZE_HW, DemoDataset, dataset_hash, dataset_roots
from rgb2dmp.learned.dmp_torch import DmpDecoder
from rgb2dmp.learned.weight_average import WeightAverage
from rgb2dmp.system.dmp import fit_weights
from rgb2dmp.system.viewpoint import VIEW_FEATURE_NAMES

__all__ = [
    "TrainConfig",
    "add_arguments",
    "command_line",
    "describe_device",
    "dmp_loss",
    "main",
    "mirror_paths",
    "path_rmse_px",
    "predict",
    "resolve_device",
    "train",
]

LAST_DIR = "last"
STATE_FILE = "state.json"
OPTIMIZER_FILE = "optimizer.safetensors"
CSV_FILE = "losses.csv"
PLOT_FILE = "losses.png"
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
# Fields that may change between a run and its resumption; all others must match.
_RESUMABLE_CHANGES = {
    "epochs",
    "max_minutes",
    "workers",
    "device",
    "threads",
    "bfloat16",
    "progress",
    "resume",
}


@dataclass
class TrainConfig:
    """Training settings (the CLI flags).

    Attributes:
        model: "resnet18_dmp" or "vimednet".
        data: dataset directories, each with ``train`` and ``dev`` splits; their samples are
            pooled (a single directory may be given as a string).
        out: checkpoint folder (created).
        epochs: passes over the augmented training copies (paper 150).
        batch_size: images per step (paper 32).
        lr: initial Adam learning rate (paper 1e-3).
        lr_halve_every: epochs between halvings of the learning rate (paper 40).
        input_size: network input side, px (default 224 for resnet18_dmp, 256 for vimednet).
        copies: augmented copies of each training sample per epoch.
        dev_copies: augmented copies of each dev sample in the fixed dev set.
        n_kernels: K.
        n_points: N, path points compared by the loss.
        seed: seed of initialisation, shuffling and augmentation.
        workers: DataLoader worker processes (0: load in the main process).
        device: "cpu", "cuda" or "auto" (CUDA when present).
        threads: torch CPU threads.
        max_minutes: stop after the epoch that would overrun this wall time (all runs of this
            out folder together); None for no limit.
        channels_last: channels-last memory layout (faster on CPU).
        bfloat16: the convolutional trunk under bfloat16 autocast, weights, heads and loss in
            float32 (`rgb2dmp.learned.network_base`; 1.8-3 times faster on a CPU with AMX);
            the saved model is float32 and evaluates in float32.
        smooth_l1_beta: beta of the smooth-L1 loss (in normalised image units).
        flip_p: probability of the augmentation's horizontal flip (the paper's 0.5; 0 where a
            flipped image is not a plausible demo, see learned/checkpoints/README.md).
        flip_consistency: weight of the mirror-consistency term, or None (the default, the
            paper's loss): each batch is trained together with its horizontal mirror (the
            input flipped, the demonstrated path mirrored about the image's vertical centre
            line), and this weight times the smooth-L1 between the prediction of the mirror and
            the mirrored prediction is added (`training_loss`). A batch then holds twice
            ``batch_size`` images, and the logged train loss is this whole objective.
        storage_dtype: "float32" or "float16" for the best model's tensors.
        first_try_only: train and select on the demos whose demonstrator unveiled the stem at
            its first sweep only (`DemoDataset`): in the simulated sets the others (14 %) sweep
            to the other side in scenes that look alike, and a regression network averages the
            two sides into short paths (see learned/checkpoints/README.md).
        init_from: a checkpoint folder whose weights start the run instead of a random
            initialisation (fine-tuning); its architecture config must equal this run's except
            for input_size (the networks' weights do not depend on it) and, for a run with
            view_features, an image-only checkpoint is accepted (its head is the right path,
            the left path starts as its mirror). None (the default, the paper's): from scratch.
        average_from: from this epoch on (1-based) average the weights after each epoch with
            equal weight (stochastic weight averaging, `rgb2dmp.learned.weight_average`) and
            evaluate and keep the averaged network; None (the default, the paper's): no average.
        view_features: a two-sided network conditioned on the camera's viewpoint
            (`rgb2dmp.learned.view_head`; the demos' ``meta.camera`` and ``meta.task_plane``),
            for demos whose side depends on where the camera looks from (the demonstrator's
            rule "camera") or on its earlier tries.
        progress: show a tqdm progress bar.
        resume: continue from ``out/last/`` when it exists (else start over).
    """

    model: str = "resnet18_dmp"
    data: list[str] = field(default_factory=list)
    out: str = ""
    epochs: int = 150
    batch_size: int = 32
    lr: float = 1e-3
    lr_halve_every: int = 40
    input_size: int | None = None
    copies: int = 100
    dev_copies: int = 4
    n_kernels: int = 10
    n_points: int = 50
    seed: int = 0
    workers: int = 0
    device: str = "cpu"
    threads: int = 2
    max_minutes: float | None = None
    channels_last: bool = True
    bfloat16: bool = False
    smooth_l1_beta: float = 1.0
    flip_p: float = 0.5
    flip_consistency: float | None = None
    storage_dtype: str = "float32"
    first_try_only: bool = False
    init_from: str | None = None
    average_from: int | None = None
    view_features: bool = False
    progress: bool = True
    resume: bool = True

    def __post_init__(self):
        if self.model not in ARCHITECTURES:
            raise ValueError(f"model must be one of {sorted(ARCHITECTURES)}; got {self.model!r}")
        if self.input_size is None:
            self.input_size = 256 if self.model == "vimednet" else 224
        for name in ("epochs", "batch_size", "lr_halve_every", "input_size", "copies", "threads"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1; got {getattr(self, name)}")
        if self.dev_copies < 0 or self.workers < 0:
            raise ValueError("dev_copies and workers must be >= 0")
        if not self.lr > 0:
            raise ValueError(f"lr must be > 0; got {self.lr}")
        if self.device not in ("cpu", "cuda", "auto"):
            raise ValueError(f"device must be cpu, cuda or auto; got {self.device!r}")
        if self.max_minutes is not None and not self.max_minutes > 0:
            raise ValueError(f"max_minutes must be > 0; got {self.max_minutes}")
        if not self.out:
            raise ValueError("data and out must be given")
        self.data = [str(d) for d in dataset_roots(self.data)]
        if not (math.isfinite(self.smooth_l1_beta) and self.smooth_l1_beta > 0):
            raise ValueError(f"smooth_l1_beta must be > 0; got {self.smooth_l1_beta}")
        if not 0.0 <= self.flip_p <= 1.0:
            raise ValueError(f"flip_p must be in [0, 1]; got {self.flip_p}")
        if self.flip_consistency is not None:
            if not (math.isfinite(self.flip_consistency) and self.flip_consistency >= 0):
                raise ValueError(f"flip_consistency must be >= 0; got {self.flip_consistency}")
            if self.view_features:
                raise ValueError(
                    "flip_consistency does not work with view_features: the mirror of an "
                    "image would need its view features mirrored too"
                )
        if self.average_from is not None and int(self.average_from) < 1:
            raise ValueError(f"average_from must be an epoch >= 1; got {self.average_from}")


def dmp_loss(
    pred_weights: torch.Tensor, path: torch.Tensor, decoder: DmpDecoder, beta: float = 1.0
) -> torch.Tensor:
    """Smooth-L1 between the decoded prediction and the demo, both (B, n, N), normalised."""
    return F.smooth_l1_loss(decoder(pred_weights), path, beta=beta)


def path_rmse_px(
    pred: torch.Tensor, path: torch.Tensor, image_size_hw: tuple[int, int] = IMAGE_SIZE_HW
) -> torch.Tensor:
    """Per-path RMSE in pixels: sqrt(mean over points of the squared xy distance).

    Args:
        pred: predicted paths, shape (B, n >= 2, N), normalised (x / width, y / height).
        path: demonstrated paths, same shape.
        image_size_hw: (height, width) in px.

    Returns:
        Tensor, shape (B,), px.
    """
    h, w = image_size_hw
    scale = torch.tensor([w, h], dtype=pred.dtype, device=pred.device).view(1, 2, 1)
    d = (pred[:, :2] - path[:, :2]) * scale
    return d.square().sum(dim=1).mean(dim=1).sqrt()


def resolve_device(device: str) -> torch.device:
    """ "auto" -> CUDA when available, else CPU; "cuda" without CUDA raises."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device == "cuda" and not torch.cuda.is_available():
        raise ValueError("device 'cuda' was asked for but torch sees no CUDA device")
    return torch.device(device)


def describe_device(device: torch.device, threads: int) -> str:
    if device.type == "cuda":
        return f"cuda ({torch.cuda.get_device_name(device)})"
    return f"cpu ({cpu_model_name()}, {threads} torch threads)"


def mean_demo_weights(dataset: DemoDataset, n_kernels: int) -> np.ndarray:
    """Mean least-squares DMP weights of the raw training paths, shape (2, n_kernels)."""
    w = [fit_weights(s.path_normalized.T, n_kernels) for s in dataset.samples]
    return np.mean(w, axis=0)


def _augmentation(cfg: TrainConfig):
    from rgb2dmp.learned.augment import Augmentation, AugmentationConfig

    return Augmentation(AugmentationConfig(flip_p=cfg.flip_p))


BN_CALIBRATION_IMAGES = 512
"""Augmented training images on which a weight average's BatchNorm statistics are measured."""


def _stack(dataset: DemoDataset, indices=None) -> dict[str, torch.Tensor]:
    items = [dataset[int(i)] for i in (range(len(dataset)) if indices is None else indices)]
    return {
        key: torch.stack([it[key] for it in items])
        for key in ("image", "path", "view")
        if key in items[0]
    }


def predict(model: nn.Module, batch: dict, device) -> torch.Tensor:
    """The model's weights for a batch dict of `DemoDataset` items (its view when present)."""
    view = batch.get("view")
    x = batch["image"].to(device, non_blocking=True)
    if view is None:
        return model(x)
    return model(x, view.to(device, non_blocking=True))


def _batches(data: dict[str, torch.Tensor], batch_size: int):
    for i in range(0, len(data["image"]), batch_size):
        yield {key: value[i : i + batch_size] for key, value in data.items()}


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
    return _stack(data, np.linspace(0, len(data) - 1, count).round().astype(int))


@torch.no_grad()
def _evaluate(model, data, decoder, beta, device, batch_size=64):
    model.eval()
    losses, rmses = [], []
    for batch in _batches(data, batch_size):
        y = batch["path"].to(device)
        pred = decoder(predict(model, batch, device))
        losses.append(F.smooth_l1_loss(pred, y, beta=beta, reduction="none").mean(dim=(1, 2)))
        rmses.append(path_rmse_px(pred, y))
    return float(torch.cat(losses).mean()), float(torch.cat(rmses).mean())


def _init_model(arch: dict, init_from: str) -> tuple[nn.Module, dict]:
    """The run's model started from a checkpoint: same architecture config but the input size
    (the weights do not depend on it: a 128 px model may start a 224 px run) and the view
    features: an image-only checkpoint starts a two-sided run (its head becomes the right path,
    the left path starts as its mirror), a two-sided one starts an image-only run (its backbone
    and right path)."""
    init_views = config_view_features(load_config(init_from))
    same = {key: value for key, value in arch.items() if key != "input_size"}
    same["model_kwargs"] = {k: v for k, v in arch["model_kwargs"].items() if k != "n_view_features"}
    if init_views:
        same["model_kwargs"]["n_view_features"] = init_views
    init_model, init_config = load_checkpoint(init_from, expect=same)
    if init_views == config_view_features(arch):
        return init_model, init_config
    model = build_model(arch)
    state = {k: v for k, v in init_model.state_dict().items() if not k.startswith("view_head.")}
    result = model.load_state_dict(state, strict=False)
    new = [k for k in result.missing_keys if not k.startswith("view_head.")]
    if new or result.unexpected_keys:
        raise ValueError(
            f"--init-from {init_from}: tensors do not match the run's network "
            f"(missing {new}, unexpected {result.unexpected_keys})"
        )
    if model.view_head is not None:
        model.view_head.init_other_as_mirror(model.head)
    return model, init_config


SIDE_LR_SCALE = 10.0
"""Learning-rate factor of a two-sided network's side classifier: a small, new layer that
fine-tuning at the backbone's rate (1e-4 - 2e-4) leaves near chance for tens of epochs."""


def _parameter_groups(model: nn.Module) -> list[dict]:
    if model.view_head is None:
        return [{"params": list(model.parameters()), "lr_scale": 1.0}]
    side = model.view_head.side
    side_ids = {id(p) for p in side.parameters()}
    rest = [p for p in model.parameters() if id(p) not in side_ids]
    return [
        {"params": rest, "lr_scale": 1.0},
        {"params": list(side.parameters()), "lr_scale": SIDE_LR_SCALE},
    ]


def mirror_paths(paths: torch.Tensor, width: int = IMAGE_SIZE_HW[1]) -> torch.Tensor:
    """Paths (B, 2, N), normalised (x / width, y / height), mirrored about the image's vertical
    centre line: pixel x -> (width - 1) - x, the mirror that flipping the image applies."""
    if paths.ndim != 3 or paths.shape[1] != 2:
        raise ValueError(f"paths must have shape (B, 2, N) (x, y rows); got {tuple(paths.shape)}")
    return torch.stack([(width - 1) / width - paths[:, 0], paths[:, 1]], dim=1)


def training_loss(
    model: nn.Module,
    batch: dict,
    decoder,
    beta: float,
    device,
    flip_consistency: float | None = None,
) -> torch.Tensor:
    """The loss of a batch: smooth-L1 between the predicted and demonstrated paths; for a
    two-sided network (`rgb2dmp.learned.view_head`), the path of the demo's own side (left when
    the demo ends left of its start) plus the logistic loss of the side.

    With ``flip_consistency`` (image-only networks), the batch is extended by its mirror: each
    input flipped left-right (the centre crop is symmetric, so this is the crop of the flipped
    image) with its path mirrored (`mirror_paths`), both halves supervised, plus
    ``flip_consistency`` times the smooth-L1 between the mirror's prediction and the mirrored
    prediction of the original."""
    y = batch["path"].to(device, non_blocking=True)
    if flip_consistency is not None:
        if model.view_head is not None:
            raise ValueError("flip_consistency needs an image-only network (no view features)")
        x = batch["image"].to(device, non_blocking=True)
        paths = decoder(model(torch.cat([x, torch.flip(x, dims=[-1])])))
        n = len(x)
        fit = F.smooth_l1_loss(paths, torch.cat([y, mirror_paths(y)]), beta=beta)
        agree = F.smooth_l1_loss(paths[n:], mirror_paths(paths[:n]), beta=beta)
        return fit + flip_consistency * agree
    if model.view_head is None:
        return dmp_loss(predict(model, batch, device), y, decoder, beta)
    x = batch["image"].to(device, non_blocking=True)
    right, left, logit = model.forward_sides(x, batch["view"].to(device, non_blocking=True))
    demo_left = y[:, 0, -1] < y[:, 0, 0]
    path = torch.where(demo_left.view(-1, 1, 1), left, right)
    side = F.binary_cross_entropy_with_logits(logit, demo_left.to(logit.dtype))
    return dmp_loss(path, y, decoder, beta) + side


def _lr_at(cfg: TrainConfig, epoch: int) -> float:
    return cfg.lr * 0.5 ** (epoch // cfg.lr_halve_every)


def _write_history(out: Path, history: list[dict]) -> None:
    with open(out / CSV_FILE, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
        writer.writeheader()
        for row in history:
            writer.writerow({k: row.get(k, 0) for k in CSV_COLUMNS})
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    epochs = [r["epoch"] + 1 for r in history]
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 4))
    ax0.plot(epochs, [r["train_loss"] for r in history], label="train")
    ax0.plot(epochs, [r["dev_loss"] for r in history], label="dev")
    ax0.set_yscale("log")
    ax0.set_xlabel("epoch")
    ax0.set_ylabel("smooth-L1 loss (normalised path)")
    ax0.legend()
    ax1.plot(epochs, [r["dev_rmse_px"] for r in history], label="dev (augmented)")
    ax1.plot(epochs, [r["dev_raw_rmse_px"] for r in history], label="dev (raw)")
    ax1.set_xlabel("epoch")
    ax1.set_ylabel("path RMSE [px, 640x480]")
    ax1.legend()
    fig.tight_layout()
    fig.savefig(out / PLOT_FILE, dpi=100)
    plt.close(fig)


def _save_resume(out: Path, model, optimizer, config: dict, state: dict, average=None) -> None:
    last = out / LAST_DIR
    save_checkpoint(last, model, config)
    if average is not None:
        average.save(last)
    tensors, meta = flatten_optimizer(optimizer)
    save_file(tensors, str(last / (OPTIMIZER_FILE + ".tmp")))
    (last / (OPTIMIZER_FILE + ".tmp")).replace(last / OPTIMIZER_FILE)
    state = dict(state, optimizer=meta)
    (last / (STATE_FILE + ".tmp")).write_text(json.dumps(state, indent=1) + "\n")
    (last / (STATE_FILE + ".tmp")).replace(last / STATE_FILE)


def _read_resume_state(out: Path, cfg: TrainConfig) -> dict | None:
    """The resume state in ``out/last/`` (None if absent), checked against the settings."""
    last = out / LAST_DIR
    if not (last / STATE_FILE).is_file():
        return None
    try:
        state = json.loads((last / STATE_FILE).read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"out: resume state {last / STATE_FILE} is corrupt ({e})") from e
    old = {f.name: f.default for f in fields(cfg) if f.default is not MISSING}
    old.update(state.get("train_config", {}))
    old["data"] = [str(d) for d in dataset_roots(old["data"])]  # one folder before --data DIR...
    diff = {
        f.name: (old.get(f.name), getattr(cfg, f.name))
        for f in fields(cfg)
        if f.name not in _RESUMABLE_CHANGES and old.get(f.name) != getattr(cfg, f.name)
    }
    if diff:
        raise ValueError(
            f"out: {out} holds a run with other settings {diff} (old, new); "
            "use another --out or --no-resume"
        )
    return state


def _load_resume_tensors(out: Path, state: dict, model, optimizer, average=None) -> None:
    last = out / LAST_DIR
    loaded, _ = load_checkpoint(last)
    model.load_state_dict(loaded.state_dict())
    tensors = load_file(str(last / OPTIMIZER_FILE))
    optimizer.load_state_dict(unflatten_optimizer(tensors, state["optimizer"]))
    if average is not None:
        average.load(last)


def train(cfg: TrainConfig, command: str = "") -> dict[str, Any]:
    """Runs (or resumes) a training run; see the module docstring.

    Args:
        cfg: the settings.
        command: the exact command line, recorded in the checkpoint.

    Returns:
        Summary: best_epoch, best_dev_loss, epochs_done, wall_time_s, history (list of rows).
    """
    from tqdm import tqdm

    torch.set_num_threads(cfg.threads)
    torch.set_flush_denormal(True)  # subnormal activations slow CPU convolutions several-fold
    device = resolve_device(cfg.device)
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    out = Path(cfg.out)
    state = _read_resume_state(out, cfg) if cfg.resume else None
    out.mkdir(parents=True, exist_ok=True)
    grayscale = cfg.model == "vimednet"
    augmentation = _augmentation(cfg)
    common = dict(
        n_points=cfg.n_points,
        input_size=cfg.input_size,
        grayscale=grayscale,
        first_try_only=cfg.first_try_only,
        view_features=cfg.view_features,
    )
    train_set = DemoDataset(
        cfg.data, "train", augmentation=augmentation, copies=cfg.copies, seed=cfg.seed, **common
    )
    dev_raw = DemoDataset(cfg.data, "dev", augmentation=None, **common)
    dev_data = _stack(dev_raw)
    if cfg.dev_copies > 0:
        dev_aug = DemoDataset(
            cfg.data,
            "dev",
            augmentation=augmentation,
            copies=cfg.dev_copies,
            seed=cfg.seed + 1,
            **common,
        )
        dev_aug_data = _stack(dev_aug)
    else:
        dev_aug_data = dev_data

    arch = model_config(
        cfg.model,
        n_kernels=cfg.n_kernels,
        input_size=cfg.input_size,
        n_points=cfg.n_points,
        image_size_hw=IMAGE_SIZE_HW,
        n_view_features=len(VIEW_FEATURE_NAMES) if cfg.view_features else 0,
    )
    if cfg.init_from is None:
        model = build_model(arch)
        # Start the head at the mean demo: the first epochs then learn the image, not the offset.
        model.set_output_bias(torch.as_tensor(mean_demo_weights(train_set, cfg.n_kernels)))
    else:
        model, init_config = _init_model(arch, cfg.init_from)
        init_provenance = {
            "init_from": str(cfg.init_from),
            "init_from_command": init_config.get("command", ""),
            "init_from_data_hash": init_config.get("data_hash", ""),
            "init_from_input_size": init_config["input_size"],
        }
    model.to(device)
    if cfg.channels_last:
        model.use_channels_last()
    model.use_bfloat16_trunk(cfg.bfloat16)
    decoder = DmpDecoder(cfg.n_kernels, cfg.n_points).to(device)
    optimizer = torch.optim.Adam(_parameter_groups(model), lr=cfg.lr)
    provenance = {
        "command": command,
        "data_hash": dataset_hash(cfg.data, ["train", "dev"]),
        "device": describe_device(device, cfg.threads),
        "torch_version": torch.__version__,
        "train_config": asdict(cfg),
    }
    if cfg.init_from is not None:
        provenance.update(init_provenance)

    average = calibration = None
    if cfg.average_from is not None:
        average = WeightAverage(model)
        calibration = _calibration_set(cfg, train_set.n_samples, augmentation, common)
    if state is not None:
        _load_resume_tensors(out, state, model, optimizer, average)
    if state is None:
        start_epoch, best, best_epoch, history, wall0 = 0, math.inf, -1, [], 0.0
    else:
        start_epoch = state["epoch"] + 1
        best, best_epoch = state["best_dev_loss"], state["best_epoch"]
        history, wall0 = state["history"], state["wall_time_s"]
        print(f"resuming {out} after epoch {start_epoch} (best dev loss {best:.3g})")
    t_start = time.perf_counter()

    def wall() -> float:
        return wall0 + time.perf_counter() - t_start

    for epoch in range(start_epoch, cfg.epochs):
        if cfg.max_minutes is not None and history:
            per_epoch = history[-1]["epoch_time_s"]
            if wall() + per_epoch > 60.0 * cfg.max_minutes:
                print(f"stopping before epoch {epoch + 1}: --max-minutes {cfg.max_minutes} reached")
                break
        t_epoch = time.perf_counter()
        lr = _lr_at(cfg, epoch)
        for group in optimizer.param_groups:
            group["lr"] = lr * group.get("lr_scale", 1.0)
        train_set.set_epoch(epoch)
        generator = torch.Generator().manual_seed(cfg.seed * 100003 + epoch)
        loader = torch.utils.data.DataLoader(
            train_set,
            batch_size=cfg.batch_size,
            shuffle=True,
            generator=generator,
            num_workers=cfg.workers,
            pin_memory=device.type == "cuda",
            drop_last=len(train_set) > cfg.batch_size,
        )
        model.train()
        total, count = 0.0, 0
        bar = tqdm(
            loader,
            desc=f"epoch {epoch + 1}/{cfg.epochs}",
            leave=False,
            disable=not cfg.progress,
            file=sys.stderr,
        )
        for batch in bar:
            loss = training_loss(
                model, batch, decoder, cfg.smooth_l1_beta, device, cfg.flip_consistency
            )
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            total += loss.item() * len(batch["path"])
            count += len(batch["path"])
            bar.set_postfix(loss=f"{total / count:.3g}")
        bar.close()
        kept = model
        if average is not None and epoch + 1 >= cfg.average_from:
            average.update(model)
            average.recalibrate_batchnorm(
                _batches(calibration, cfg.batch_size), lambda m, b: predict(m, b, device)
            )
            kept = average.model
        dev_loss, dev_rmse = _evaluate(kept, dev_aug_data, decoder, cfg.smooth_l1_beta, device)
        dev_raw_loss, dev_raw_rmse = _evaluate(kept, dev_data, decoder, cfg.smooth_l1_beta, device)
        row = {
            "epoch": epoch,
            "lr": lr,
            "train_loss": total / max(count, 1),
            "dev_loss": dev_loss,
            "dev_raw_loss": dev_raw_loss,
            "dev_rmse_px": dev_rmse,
            "dev_raw_rmse_px": dev_raw_rmse,
            "epoch_time_s": time.perf_counter() - t_epoch,
            "averaged_epochs": 0 if kept is model else average.count,
        }
        row["wall_time_s"] = wall()
        history.append(row)
        selected = dev_loss if cfg.dev_copies > 0 else dev_raw_loss
        config = dict(arch, **provenance, epoch=epoch, wall_time_s=row["wall_time_s"])
        if selected < best:
            best, best_epoch = selected, epoch
            save_checkpoint(
                out,
                kept,
                dict(config, best_dev_loss=best, averaged_epochs=row["averaged_epochs"]),
                storage_dtype=cfg.storage_dtype,
            )
        _save_resume(
            out,
            model,
            optimizer,
            dict(config, best_dev_loss=best),
            {
                "epoch": epoch,
                "best_dev_loss": best,
                "best_epoch": best_epoch,
                "history": history,
                "wall_time_s": row["wall_time_s"],
                "train_config": asdict(cfg),
            },
            average,
        )
        _write_history(out, history)
        print(
            f"epoch {epoch + 1}/{cfg.epochs} lr {lr:.2e} train {row['train_loss']:.4g} "
            f"dev {dev_loss:.4g} ({dev_rmse:.1f} px; raw {dev_raw_rmse:.1f} px) "
            f"{row['epoch_time_s']:.0f} s"
            f"{f' (average of {average.count})' if kept is not model else ''}"
            f"{' *' if best_epoch == epoch else ''}",
            flush=True,
        )
    return {
        "best_epoch": best_epoch,
        "best_dev_loss": best,
        "epochs_done": len(history),
        "wall_time_s": wall(),
        "history": history,
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    d = TrainConfig
    parser.add_argument("--model", required=True, choices=sorted(ARCHITECTURES))
    parser.add_argument(
        "--data",
        required=True,
        nargs="+",
        help="dataset directories (each with train/, dev/); their samples are pooled",
    )
    parser.add_argument("--out", required=True, help="checkpoint folder")
    parser.add_argument("--epochs", type=int, default=d.epochs)
    parser.add_argument("--batch-size", type=int, default=d.batch_size)
    parser.add_argument("--lr", type=float, default=d.lr)
    parser.add_argument("--lr-halve-every", type=int, default=d.lr_halve_every)
    parser.add_argument(
        "--input-size", type=int, default=None, help="px (224 resnet18_dmp, 256 vimednet)"
    )
    parser.add_argument("--copies", type=int, default=d.copies, help="augmented copies / epoch")
    parser.add_argument("--dev-copies", type=int, default=d.dev_copies)
    parser.add_argument("--n-kernels", type=int, default=d.n_kernels)
    parser.add_argument("--seed", type=int, default=d.seed)
    parser.add_argument("--workers", type=int, default=d.workers)
    parser.add_argument("--device", choices=("cpu", "cuda", "auto"), default=d.device)
    parser.add_argument("--threads", type=int, default=d.threads, help="torch CPU threads")
    parser.add_argument("--max-minutes", type=float, default=None)
    parser.add_argument("--storage-dtype", choices=("float32", "float16"), default="float32")
    parser.add_argument(
        "--smooth-l1-beta",
        type=float,
        default=d.smooth_l1_beta,
        help="beta of the smooth-L1 loss, normalised image units (1: quadratic below 640 px)",
    )
    parser.add_argument(
        "--flip-p",
        type=float,
        default=d.flip_p,
        help="probability of the horizontal-flip augmentation (paper 0.5)",
    )
    parser.add_argument(
        "--flip-consistency",
        type=float,
        default=None,
        metavar="WEIGHT",
        help="train each batch with its horizontal mirror and weigh their disagreement "
        "(image-only networks; a batch holds twice --batch-size images)",
    )
    parser.add_argument(
        "--first-try-only",
        action="store_true",
        help="only the demos unveiled by the demonstrator's first sweep (meta.tries == 1)",
    )
    parser.add_argument(
        "--init-from",
        default=None,
        help="start from this checkpoint's weights (same architecture, any input size)",
    )
    parser.add_argument(
        "--average-from",
        type=int,
        default=None,
        help="average the weights of this epoch (1-based) and later ones; keep the average",
    )
    parser.add_argument(
        "--view-features",
        action="store_true",
        help="condition on the camera's viewpoint (meta.camera.X_WC and meta.task_plane)",
    )
    parser.add_argument(
        "--no-channels-last", action="store_true", help="keep the default memory layout"
    )
    parser.add_argument(
        "--bfloat16",
        action="store_true",
        help="convolutions in bfloat16 autocast (weights, heads, loss float32); faster on AMX CPUs",
    )
    parser.add_argument("--no-resume", action="store_true", help="start over in --out")
    parser.add_argument("--no-progress", action="store_true", help="no tqdm bar")


def command_line(args: argparse.Namespace, subcommand: str = "train") -> str:
    """The ``rgb2dmp <subcommand>`` command with every flag spelled out (reproduces the run);
    the flags must be store_true ones or take values."""
    parts = ["rgb2dmp", subcommand]
    for key, value in vars(args).items():
        flag = "--" + key.replace("_", "-")
        if value is None or value is False:
            continue
        if isinstance(value, (list, tuple)):
            parts += [flag, *(str(v) for v in value)]
        else:
            parts += [flag] if value is True else [flag, str(value)]
    return shlex.join(parts)


def main(args: argparse.Namespace) -> int:
    cfg = TrainConfig(
        model=args.model,
        data=[str(d) for d in args.data],
        out=str(args.out),
        epochs=args.epochs,
        batch_size=args.batch_size,
        lr=args.lr,
        lr_halve_every=args.lr_halve_every,
        input_size=args.input_size,
        copies=args.copies,
        dev_copies=args.dev_copies,
        n_kernels=args.n_kernels,
        seed=args.seed,
        workers=args.workers,
        device=args.device,
        threads=args.threads,
        max_minutes=args.max_minutes,
        channels_last=not args.no_channels_last,
        bfloat16=args.bfloat16,
        storage_dtype=args.storage_dtype,
        flip_p=args.flip_p,
        smooth_l1_beta=args.smooth_l1_beta,
        flip_consistency=args.flip_consistency,
        first_try_only=args.first_try_only,
        init_from=args.init_from,
        average_from=args.average_from,
        view_features=args.view_features,
        progress=not args.no_progress,
        resume=not args.no_resume,
    )
    command = command_line(args)
    summary = train(cfg, command=command)
    try:
        config = load_config(cfg.out)
        print(
            f"best dev loss {summary['best_dev_loss']:.4g} at epoch {summary['best_epoch'] + 1}; "
            f"checkpoint {cfg.out} (epoch {config['epoch'] + 1}); "
            f"{summary['wall_time_s'] / 60:.1f} min"
        )
    except ValueError:
        print("no checkpoint written (no epoch finished)")
    return 0
