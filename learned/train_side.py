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

Outputs in ``--out``: ``model.safetensors`` + ``config.json`` (`rgb2dmp.learned.side_checkpoint`),
``losses.csv`` / ``losses.png`` per epoch, and ``last/`` to resume the same command.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load_file, save_file
from torch.nn import functional as F  # noqa: N812 (torch's convention)

from rgb2dmp.learned.checkpoint import flatten_optimizer, load_checkpoint, unflatten_optimizer
from rgb2dmp.learned.dataset import (
    dataset_hash,
    dataset_roots,
    list_samples,
    load_sample,
    sample_view_features,
)
from rgb2dmp.learned.perception import network_input
from rgb2dmp.learned.side_checkpoint import load_side_checkpoint, save_side_checkpoint
from rgb2dmp.learned.side_net import (
    SIDE_CLASSES,
    NeighbourSideNet,
    balance_class,
    side_crop,
    side_from_logits,
)
from rgb2dmp.learned.train import (
    CSV_FILE,
    PLOT_FILE,
    command_line,
    describe_device,
    resolve_device,
)
from rgb2dmp.learned.view_head import side_of_logit

__all__ = ["SideData", "add_arguments", "main", "path_starts", "train_side"]

CSV_COLUMNS = (
    "epoch",
    "lr",
    "train_loss",
    "dev_loss",
    "dev_agreement",
    "paths_agreement",
    "min_probability",
)
RESUME_FIELDS = ("paths", "data", "epochs", "lr", "lr_halve_every", "batch_size", "seed")
OVERRIDE_PROBABILITIES = tuple(np.round(np.arange(0.0, 1.0, 0.05), 2).tolist())
"""The thresholds `min_probability` is chosen from."""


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
        ValueError: a sample without ``meta.neighbour_balance`` or its camera (naming it).
    """

    def __init__(self, roots, split: str, model, config: dict):
        samples = [load_sample(d) for r in roots for d in list_samples(r, split)]
        if not samples:
            raise ValueError(f"split {split!r}: no samples in {[str(r) for r in roots]}")
        for s in samples:
            if "neighbour_balance" not in s.meta:
                raise ValueError(
                    f"sample {s.name}: meta has no 'neighbour_balance'; relabel the set with "
                    "`rgb2dmp redraw-demos --first-side neighbours`"
                )
            if s.meta.get("sweep", {}).get("side") not in (-1, 1):
                raise ValueError(f"sample {s.name}: meta.sweep.side must be -1 or 1 (its side)")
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


def _write_history(out: Path, history: list[dict]) -> None:
    with open(out / CSV_FILE, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(history)
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    epochs = [r["epoch"] + 1 for r in history]
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10, 4))
    for key in ("train_loss", "dev_loss"):
        ax0.plot(epochs, [r[key] for r in history], label=key.split("_")[0])
    ax0.set(xlabel="epoch", ylabel="weighted cross-entropy (3 classes)")
    ax0.legend()
    ax1.plot(epochs, [r["dev_agreement"] for r in history], label="with the side network")
    ax1.plot(epochs, [r["paths_agreement"] for r in history], label="path network alone")
    ax1.set(xlabel="epoch", ylabel="dev sides equal to the demos'")
    ax1.legend()
    fig.tight_layout()
    fig.savefig(out / PLOT_FILE, dpi=100)
    plt.close(fig)


def train_side(args: argparse.Namespace, command: str) -> dict:
    """Runs (or resumes) a training run; see the module docstring. Returns the best record."""
    from tqdm import tqdm

    torch.manual_seed(args.seed)  # the network's initial weights
    torch.set_num_threads(args.threads)
    device = resolve_device("cpu")
    out = Path(args.out)
    roots = dataset_roots([str(d) for d in args.data])
    model, config = load_checkpoint(args.paths)
    if getattr(model, "view_head", None) is None:
        raise ValueError(f"--paths {args.paths}: not a two-sided (view-conditioned) checkpoint")
    t0 = time.perf_counter()
    train, dev = (SideData(roots, s, model, config) for s in ("train", "dev"))
    counts = np.bincount(train.labels, minlength=3)
    named = dict(zip(SIDE_CLASSES, counts.tolist(), strict=True))
    if counts.min() == 0:
        raise ValueError(f"the training split lacks a class: counts {named}")
    class_weight = torch.tensor(counts.sum() / (3.0 * counts), dtype=torch.float32)
    print(
        f"train-side: {len(train)} train / {len(dev)} dev windows "
        f"(classes {named}), starts in "
        f"{time.perf_counter() - t0:.0f} s",
        flush=True,
    )
    net = NeighbourSideNet()
    optimizer = torch.optim.Adam(net.parameters(), lr=args.lr)
    settings = {k: getattr(args, k) for k in RESUME_FIELDS}
    settings["data"] = [str(r) for r in roots]
    settings["paths"] = str(args.paths)
    history, best, start_epoch = [], None, 0
    last = out / "last"
    if (last / "state.json").is_file():
        state = json.loads((last / "state.json").read_text())
        old = {k: state["settings"].get(k) for k in RESUME_FIELDS if k != "epochs"}
        new = {k: settings[k] for k in RESUME_FIELDS if k != "epochs"}
        if old != new:
            raise ValueError(
                f"--out {out} holds a run with other settings {old}; use another --out"
            )
        net.load_state_dict(load_file(str(last / "model.safetensors")))
        optimizer.load_state_dict(
            unflatten_optimizer(load_file(str(last / "optimizer.safetensors")), state["optimizer"])
        )
        history, best, start_epoch = state["history"], state["best"], state["epoch"] + 1
    data_hash = dataset_hash([str(r) for r in roots], ("train", "dev"))
    for epoch in range(start_epoch, args.epochs):
        lr = args.lr * 0.5 ** (epoch // args.lr_halve_every)
        for group in optimizer.param_groups:
            group["lr"] = lr
        net.train()
        epoch_rng = np.random.default_rng([args.seed, epoch])
        order = epoch_rng.permutation(len(train))
        torch.manual_seed(int(epoch_rng.integers(2**62)))  # dropout: the same after a resume
        losses, t_epoch = [], time.perf_counter()
        batches = range(0, len(order), args.batch_size)
        for i in tqdm(batches, desc=f"epoch {epoch + 1}/{args.epochs}", disable=args.no_progress):
            idx = order[i : i + args.batch_size]
            rng = np.random.default_rng([args.seed, epoch, int(idx[0])])
            x = train.windows(idx, rng, args.start_jitter)
            loss = F.cross_entropy(net(x), torch.from_numpy(train.labels[idx]), weight=class_weight)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            losses.append(loss.item())
        record = {"epoch": epoch, "lr": lr, "train_loss": float(np.mean(losses))}
        record.update(_evaluate(net, dev, class_weight))
        history.append({k: v for k, v in record.items() if k != "confusion"})
        print(
            f"epoch {epoch + 1}: train loss {record['train_loss']:.3f}, dev loss "
            f"{record['dev_loss']:.3f}, dev sides {record['dev_agreement']:.3f} at min "
            f"probability {record['min_probability']} ({record['dev_agreement_argmax']:.3f} at "
            f"0; path network alone {record['paths_agreement']:.3f}), confusion "
            f"{record['confusion']}, "
            f"{time.perf_counter() - t_epoch:.0f} s",
            flush=True,
        )
        if best is None or record["dev_agreement"] > best["dev_agreement"]:
            best = record
            save_side_checkpoint(
                out,
                net,
                {
                    "paths_checkpoint": str(args.paths),
                    "min_probability": record["min_probability"],
                    "command": command,
                    "data": settings["data"],
                    "data_hash": data_hash,
                    "epoch": epoch,
                    "dev": {k: v for k, v in record.items() if k not in ("epoch", "lr")},
                    "train_classes": counts.tolist(),
                    "wall_time_s": time.perf_counter() - t0,
                    "device": describe_device(device, args.threads),
                },
            )
        _write_history(out, history)
        last.mkdir(parents=True, exist_ok=True)
        save_file(
            {k: v.contiguous() for k, v in net.state_dict().items()},
            str(last / "model.safetensors"),
        )
        tensors, meta = flatten_optimizer(optimizer)
        save_file(tensors, str(last / "optimizer.safetensors"))
        state = {
            "settings": settings,
            "epoch": epoch,
            "history": history,
            "best": best,
            "optimizer": meta,
        }
        (last / "state.json").write_text(json.dumps(state, indent=1) + "\n")
        if args.max_minutes and time.perf_counter() - t0 > 60 * args.max_minutes:
            print(f"stopping after epoch {epoch + 1}: --max-minutes {args.max_minutes}", flush=True)
            break
    load_side_checkpoint(out)  # the kept model loads and matches its path network
    return best


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--paths", required=True, type=Path, help="two-sided path checkpoint")
    parser.add_argument("--data", required=True, type=Path, nargs="+", help="demo sets")
    parser.add_argument("--out", required=True, type=Path, help="checkpoint folder")
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--lr-halve-every", type=int, default=10)
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument(
        "--start-jitter", type=float, default=0.005, help="start jitter, m on the plane (std)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    parser.add_argument("--max-minutes", type=float, default=None)
    parser.add_argument("--no-progress", action="store_true", help="no tqdm bar")


def main(args: argparse.Namespace) -> int:
    for name in ("epochs", "batch_size", "lr_halve_every", "threads"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1; got {getattr(args, name)}")
    if not args.lr > 0 or not args.start_jitter >= 0:
        raise ValueError(
            f"--lr must be > 0 and --start-jitter >= 0; got {args.lr}, {args.start_jitter}"
        )
    best = train_side(args, command_line(args, "train-side"))
    print(json.dumps({"out": str(args.out), "best": best}))
    return 0
