"""`rgb2dmp evaluate`: path RMSE of a checkpoint on dataset splits (the paper's Table I).

For every path, RMSE = sqrt(mean over the 50 points of the squared Euclidean distance) between
the predicted and the demonstrated path, in pixels of the 640 x 480 image. Per split the mean
and the (population) standard deviation over the paths are reported, and a 95 % percentile-
bootstrap interval of the mean that resamples the samples (with their copies: the copies of one
image are not independent), seeded by ``--seed``: with 25 dev samples it is several px wide, the
resolution of a comparison with another figure on the same set.

A checkpoint reads one sample kind (`rgb2dmp.learned.dataset.checkpoint_kind`: its DoFs and
whether a target mask makes its input's fourth channel) and is evaluated on samples of that
kind only. Where the kind's path has a yaw (a grasp checkpoint: 4 channels, x, y and yaw,
`rgb2dmp.learned.grasp_input`, on a grasp set), each path also has its yaw error in degrees:
the mean over the points of the absolute difference, wrapped to [-180, 180]
(`rgb2dmp.learned.losses.yaw_error_deg`), reported per split as the RMSE is
(``yaw_error_*_deg`` keys beside the ``rmse_*_px`` ones).

Protocols:
  * raw: every sample once, centre-cropped and resized, no augmentation.
  * ``--augment-copies N --seed S``: every sample as N copies drawn with the default
    augmentation (`rgb2dmp.learned.augment.AugmentationConfig()`), RMSE over all copies; the
    paper's dev and test sets were N = 100 such copies of each sample. The raw figure is
    reported beside it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch

from rgb2dmp.learned.augment import Augmentation, AugmentationConfig
from rgb2dmp.learned.batches import predict, resolve_device
from rgb2dmp.learned.checkpoint import config_view_features, load_checkpoint
from rgb2dmp.learned.dataset import DemoDataset, checkpoint_kind
from rgb2dmp.learned.dmp_torch import DmpDecoder
from rgb2dmp.learned.losses import path_rmse_px, yaw_error_deg
from rgb2dmp.learned.network_base import INFERENCE_MODES
from rgb2dmp.system.arguments import check_at_least
from rgb2dmp.system.atomic_files import output_folder
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import IMAGE_SIZE_HW, SAMPLE_KINDS
from rgb2dmp.system.sample_sets import SPLITS, list_samples
from rgb2dmp.system.sample_stats import bootstrap_mean_ci

__all__ = [
    "DEFAULT_SPLITS",
    "EVAL_POINTS",
    "add_arguments",
    "evaluate_checkpoint",
    "format_table",
    "main",
]

EVAL_POINTS = 50
DEFAULT_SPLITS = SPLITS
"""The splits evaluated when none are named: those of them the dataset has."""
_DEMO_COLOR = (40, 200, 40)  # RGB
_PRED_COLOR = (230, 40, 40)


@torch.no_grad()
def _split_rmse(model, dataset: DemoDataset, decoder, device, batch_size: int, workers: int):
    """(RMSE px, shape (n,); yaw error in degrees, shape (n,), or None for 2-DoF paths;
    predicted paths, shape (n, n_dofs, N)) of the dataset's items."""
    loader = torch.utils.data.DataLoader(
        dataset, batch_size=batch_size, shuffle=False, num_workers=workers
    )
    rmses, yaws, preds = [], [], []
    for batch in loader:
        pred = decoder(predict(model, batch, device)).cpu()
        rmses.append(path_rmse_px(pred[:, :2], batch["path"][:, :2]))
        if dataset.kind.has_yaw:
            yaws.append(yaw_error_deg(pred, batch["path"]))
        preds.append(pred)
    yaw = torch.cat(yaws).numpy() if yaws else None
    return torch.cat(rmses).numpy(), yaw, torch.cat(preds).numpy()


def _draw_overlay(image: np.ndarray, demo_norm: np.ndarray, pred_norm: np.ndarray) -> np.ndarray:
    """RGB image with the demo (green) and predicted (red) paths, normalised (2, N) each."""
    h, w = image.shape[:2]
    out = image.copy()
    for path, color in ((demo_norm, _DEMO_COLOR), (pred_norm, _PRED_COLOR)):
        pts = np.round(path[:2].T * [w, h]).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(out, [pts], isClosed=False, color=color, thickness=2, lineType=cv2.LINE_AA)
        cv2.circle(out, tuple(int(v) for v in pts[0, 0]), 5, color, -1, lineType=cv2.LINE_AA)
    return out


def _stats(
    rmse: np.ndarray, n_samples: int, seed: int, yaw: np.ndarray | None = None
) -> dict[str, Any]:
    """Mean and std over the paths; the mean's 95 % interval by resampling the samples, in the
    split's (name) order (item i is copy i // n_samples of sample i % n_samples: a sample's
    copies are not independent); the same of the yaw errors where given."""
    stats = {"n": int(len(rmse))}
    errors = [("rmse", rmse, "px")] + ([] if yaw is None else [("yaw_error", yaw, "deg")])
    for name, values, unit in errors:
        per_sample = values.reshape(-1, n_samples).mean(axis=0)
        ci = list(bootstrap_mean_ci(per_sample, seed=seed)) if n_samples > 1 else None
        stats[f"{name}_mean_{unit}"] = float(np.mean(values))
        stats[f"{name}_std_{unit}"] = float(np.std(values))
        stats[f"{name}_mean_ci95_{unit}"] = ci
    return stats


def _per_sample(
    names: list[str], raw: np.ndarray, protocol: np.ndarray, yaw: np.ndarray | None
) -> list[dict[str, Any]]:
    """Each sample's raw RMSE and its RMSE under the protocol (the mean over its copies: item
    i of an augmented split is copy i // n of sample i % n), and its yaw error under the
    protocol where given, largest protocol RMSE first."""
    n = len(names)
    per = protocol.reshape(-1, n).mean(axis=0)
    rows = [
        {"name": name, "rmse_px": float(p), "raw_rmse_px": float(r)}
        for name, p, r in zip(names, per, raw, strict=True)
    ]
    if yaw is not None:
        for row, y in zip(rows, yaw.reshape(-1, n).mean(axis=0), strict=True):
            row["yaw_error_deg"] = float(y)
    return sorted(rows, key=lambda row: -row["rmse_px"])


def _has_samples(data: str | Path, split: str) -> bool:
    return (Path(data) / split).is_dir() and bool(list_samples(data, split))


def evaluate_checkpoint(
    checkpoint: str | Path,
    data: str | Path,
    splits: list[str] | None,
    *,
    augment_copies: int = 0,
    seed: int = 0,
    overlays: str | Path | None = None,
    batch_size: int = 32,
    workers: int = 0,
    device: str = "cpu",
    first_try_only: bool = False,
    inference: str = "exact",
    log=print,
) -> dict[str, Any]:
    """RMSE per split; see the module docstring.

    Args:
        checkpoint: checkpoint folder.
        data: dataset directory.
        splits: split names, each a split of `data` with samples; None for those of
            `DEFAULT_SPLITS` that `data` has (the others are skipped and logged).
        augment_copies: N > 0 evaluates N augmented copies per sample (raw reported beside).
        seed: seed of the augmented copies.
        overlays: folder for ``<split>/<sample>.png`` overlays of the raw predictions.
        batch_size: images per forward pass.
        workers: DataLoader workers.
        device: "cpu", "cuda" or "auto".
        first_try_only: only the demos unveiled by the demonstrator's first sweep
            (`DemoDataset`), the ones a model trained with ``--first-try-only`` imitates.
        inference: how the network runs, one of INFERENCE_MODES
            (`rgb2dmp.learned.network_base`); "exact", the default, is the reported protocol.
        log: where progress messages go.

    Returns:
        ``{"checkpoint", "data", "protocol", "augment_copies", "seed", "skipped",
        "splits": {split: {"n", "rmse_mean_px", "rmse_std_px", "rmse_mean_ci95_px", "raw": {"n",
        "rmse_mean_px", "rmse_std_px", "rmse_mean_ci95_px"}, "samples": [{"name", "rmse_px",
        "raw_rmse_px"}]}}}``, the interval [low, high] (None for a one-sample split); without
        augmentation the top-level figures are the raw ones; "samples" holds every sample, its
        RMSE the mean over its copies, the largest first. For a grasp checkpoint each split
        entry and its "raw" also hold "yaw_error_mean_deg", "yaw_error_std_deg" and
        "yaw_error_mean_ci95_deg", and each sample "yaw_error_deg".

    Raises:
        InputError: `data` or a requested split is missing, a split has no samples, the
            checkpoint reads no sample kind (`checkpoint_kind`: neither an xy path checkpoint
            nor a grasp one; a side checkpoint is named as such), a split's samples are of
            another kind than the checkpoint's, or any sample or checkpoint file is refused
            on load.
    """
    if augment_copies < 0:
        raise InputError(f"augment_copies must be >= 0; got {augment_copies}")
    if splits is not None and not splits:
        raise InputError("splits must name at least one split")
    if not Path(data).is_dir():
        raise InputError(f"data: dataset directory {data} does not exist")
    skipped = []
    if splits is None:
        skipped = [s for s in DEFAULT_SPLITS if not _has_samples(data, s)]
        splits = [s for s in DEFAULT_SPLITS if s not in skipped]
        if not splits:
            raise InputError(f"data: {data} has none of the splits {list(DEFAULT_SPLITS)}")
    for split in splits:  # list_samples refuses a split that is not there, naming those that are
        if not list_samples(data, split):
            raise InputError(f"split {split!r}: no samples in {Path(data) / split}")
    dev = resolve_device(device)
    model, config = load_checkpoint(checkpoint, device=dev)
    model = model.for_inference(inference)
    kind = checkpoint_kind(config)
    if kind is None:
        kinds = ", ".join(f"{k.name} ({', '.join(k.dof_names)})" for k in SAMPLE_KINDS)
        raise InputError(
            f"checkpoint {checkpoint}: evaluation needs a checkpoint of a sample kind ({kinds}); "
            f"n_dofs={config['n_dofs']}, in_channels={config['in_channels']}"
        )
    decoder = DmpDecoder(config["n_kernels"], EVAL_POINTS, config["kernel_width_factor"]).to(dev)
    common = dict(
        n_points=EVAL_POINTS,
        input_size=config["input_size"],
        grayscale=config["grayscale"],
        first_try_only=first_try_only,
        view_features=config_view_features(config) > 0,
    )
    result: dict[str, Any] = {
        "checkpoint": str(checkpoint),
        "data": str(data),
        "protocol": f"{augment_copies} augmented copies" if augment_copies else "raw",
        "augment_copies": int(augment_copies),
        "seed": int(seed),
        "first_try_only": bool(first_try_only),
        "inference": inference,
        "skipped": skipped,
        "splits": {},
    }
    for split in skipped:
        log(f"split {split!r} is not in {data} or has no samples: skipped")
    for split in splits:
        raw_set = DemoDataset(data, split, augmentation=None, **common)
        if raw_set.kind != kind:
            raise InputError(
                f"checkpoint {checkpoint} reads {kind.name} samples; the samples of "
                f"{Path(data) / split} are {raw_set.kind.name} samples, not {kind.name} samples"
            )
        raw, raw_yaw, raw_pred = _split_rmse(model, raw_set, decoder, dev, batch_size, workers)
        names = [sample.name for sample in raw_set.samples]
        n_samples = len(names)
        raw_stats = _stats(raw, n_samples, seed, raw_yaw)
        entry, protocol_rmse, protocol_yaw = dict(raw_stats, raw=raw_stats), raw, raw_yaw
        if augment_copies:
            aug_set = DemoDataset(
                data,
                split,
                augmentation=Augmentation(AugmentationConfig()),
                copies=augment_copies,
                seed=seed,
                **common,
            )
            aug_set.set_epoch(0)
            protocol_rmse, protocol_yaw, _ = _split_rmse(
                model, aug_set, decoder, dev, batch_size, workers
            )
            entry.update(_stats(protocol_rmse, n_samples, seed, protocol_yaw))
        entry["samples"] = _per_sample(names, raw, protocol_rmse, protocol_yaw)
        result["splits"][split] = entry
        yaw = ""
        if kind.has_yaw:
            yaw = (
                f", yaw {entry['yaw_error_mean_deg']:.2f} ± {entry['yaw_error_std_deg']:.2f} deg "
                f"(raw {entry['raw']['yaw_error_mean_deg']:.2f} deg)"
            )
        log(
            f"{split}: {entry['rmse_mean_px']:.2f} ± {entry['rmse_std_px']:.2f} px "
            f"(n={entry['n']}; raw {entry['raw']['rmse_mean_px']:.2f} ± "
            f"{entry['raw']['rmse_std_px']:.2f} px){yaw}"
        )
        if overlays is not None:
            folder = Path(overlays) / split
            folder.mkdir(parents=True, exist_ok=True)
            for i, sample in enumerate(raw_set.samples):
                demo = raw_set[i]["path"].numpy()
                image = _draw_overlay(sample.image, demo, raw_pred[i])
                name = sample.name.split("/")[-1]
                cv2.imwrite(str(folder / f"{name}.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    return result


def _cell(stats: dict[str, Any], key: str = "rmse_{}_px") -> str:
    """'mean ± std [low, high]' of one `_stats` entry (the RMSE, or the yaw error with `key`
    "yaw_error_{}_deg")."""
    ci = stats[key.format("mean_ci95")]
    interval = f" [{ci[0]:.1f}, {ci[1]:.1f}]" if ci is not None else ""
    return f"{stats[key.format('mean')]:>6.2f} ± {stats[key.format('std')]:.2f}{interval}"


def format_table(result: dict[str, Any], worst: int = 0) -> str:
    """A table like the paper's: one row per split, RMSE mean ± std in px (and for a grasp
    checkpoint the yaw error in degrees); then, with `worst` > 0, that many samples of each
    split with the largest RMSE."""
    protocol = result["protocol"]
    with_yaw = any("yaw_error_mean_deg" in e for e in result["splits"].values())
    yaw = "yaw_error_{}_deg"
    head = f"{'split':<8}{'n':>6}  {'RMSE [px] (' + protocol + ')':<38}{'raw RMSE [px]':<20}"
    if with_yaw:
        head = f"{head:<86}{'yaw error [deg] (' + protocol + ')':<38}raw yaw error [deg]"
    lines = [head, "-" * len(head)]
    for split, e in result["splits"].items():
        row = f"{split:<8}{e['n']:>6}  {_cell(e):<38}{_cell(e['raw'])}"
        if with_yaw:
            row = f"{row:<86}{_cell(e, yaw):<38}{_cell(e['raw'], yaw)}"
        lines.append(row)
    for split in result["skipped"]:
        lines.append(f"{split:<8}  (not in the dataset or empty: skipped)")
    h, w = IMAGE_SIZE_HW
    lines.append(
        f"RMSE over {EVAL_POINTS} points per path, in px of the {w}x{h} image: mean ± std over "
        "the paths [95 % interval of the mean over the samples]."
    )
    if with_yaw:
        lines.append(
            "Yaw error: the mean over the points of |predicted - demonstrated yaw|, wrapped to "
            "[-180, 180] degrees, as the RMSE."
        )
    if worst > 0:
        for split, e in result["splits"].items():
            lines.append(
                f"{split}: the {min(worst, e['raw']['n'])} largest RMSE [px] ({protocol}, raw"
                f"{'; yaw error [deg]' if with_yaw else ''})"
            )
            lines.extend(
                f"  {row['name']:<32}{row['rmse_px']:>7.2f}{row['raw_rmse_px']:>9.2f}"
                + (f"{row['yaw_error_deg']:>9.2f}" if with_yaw else "")
                for row in e["samples"][:worst]
            )
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--checkpoint", required=True, help="checkpoint folder")
    parser.add_argument("--data", required=True, help="dataset directory")
    parser.add_argument(
        "--splits",
        default=None,
        help="comma-separated split names, each one the dataset has (default: those of "
        f"{','.join(DEFAULT_SPLITS)} it has)",
    )
    parser.add_argument("--json", action="store_true", help="last stdout line: a JSON object")
    parser.add_argument("--overlays", default=None, help="folder for prediction-vs-demo PNGs")
    parser.add_argument(
        "--augment-copies", type=int, default=0, help="augmented copies per sample (paper: 100)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the augmented copies")
    parser.add_argument(
        "--first-try-only",
        action="store_true",
        help="only the demos unveiled by the demonstrator's first sweep (meta.tries == 1)",
    )
    parser.add_argument(
        "--inference",
        choices=INFERENCE_MODES,
        default="exact",
        help="run the network as it is or its BatchNorm-folded copy (float32 or bfloat16 trunk)",
    )
    parser.add_argument(
        "--worst",
        type=int,
        default=0,
        help="list the N samples of each split with the largest RMSE",
    )
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--workers", type=int, default=0)
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    parser.add_argument("--device", choices=("cpu", "cuda", "auto"), default="cpu")


def main(args: argparse.Namespace) -> int:
    check_at_least(
        args,
        {"batch_size": 1, "threads": 1, "workers": 0, "augment_copies": 0, "seed": 0, "worst": 0},
    )
    torch.set_num_threads(args.threads)
    torch.set_flush_denormal(True)  # subnormal activations slow CPU convolutions several-fold
    splits = None
    if args.splits is not None:
        splits = [s.strip() for s in args.splits.split(",") if s.strip()]
    with output_folder(args.overlays, "--overlays"):
        result = evaluate_checkpoint(
            args.checkpoint,
            args.data,
            splits,
            augment_copies=args.augment_copies,
            seed=args.seed,
            overlays=args.overlays,
            batch_size=args.batch_size,
            workers=args.workers,
            device=args.device,
            first_try_only=args.first_try_only,
            inference=args.inference,
        )
    print(format_table(result, worst=args.worst))
    if args.json:
        print(json.dumps(result))
    return 0
