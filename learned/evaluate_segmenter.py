"""`rgb2dmp evaluate-segmenter`: how well a segmenter checkpoint labels data splits.

Two figures per split, both at the camera's full 640 x 480 (the network's logits bilinearly
upsampled):

* per-class IoU: intersection over union of the predicted and the true pixels of each class,
  summed over the split's images;
* target-mask IoU per kind: for every image and target kind of which the scene holds exactly
  one visible object, the IoU of the mask `Segmenter.target_mask` gives (the largest connected
  component of the kind's predicted pixels) with that object's own pixels (``objects.png``),
  averaged over those images; a kind it finds no pixel of counts as IoU 0 ("not found").
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from rgb2dmp.learned.segmentation_dataset import IMAGE_SIZE_HW, SegmentationSplit
from rgb2dmp.learned.segmenter import CLASSES, KINDS, Segmenter, largest_component
from rgb2dmp.learned.segmenter_checkpoint import load_segmenter
from rgb2dmp.system.errors import InputError

__all__ = [
    "add_arguments",
    "class_iou",
    "evaluate_split",
    "main",
    "predicted_classes",
    "target_mask_iou",
]


def predicted_classes(segmenter: Segmenter, split: SegmentationSplit, batch_size: int = 8):
    """The predicted class of every pixel of the split's images, uint8, shape (N, 480, 640)."""
    out = []
    for i in range(0, len(split), batch_size):
        logits = segmenter.logits(split.inputs[i : i + batch_size], IMAGE_SIZE_HW)
        out.append(logits.argmax(1).to(torch.uint8).numpy())
    return np.concatenate(out)


def class_iou(predicted: np.ndarray, masks: np.ndarray) -> dict[str, float]:
    """IoU of each class over all images (NaN for a class neither predicted nor present).

    Args:
        predicted, masks: class indices, same shape (N, H, W).
    """
    n = len(CLASSES)
    confusion = np.bincount(
        masks.astype(np.int64).ravel() * n + predicted.ravel(), minlength=n * n
    ).reshape(n, n)
    inter = np.diag(confusion).astype(float)
    union = confusion.sum(0) + confusion.sum(1) - inter
    with np.errstate(invalid="ignore"):
        return {c: float(v) for c, v in zip(CLASSES, inter / union, strict=True)}


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.logical_and(a, b).sum() / np.logical_or(a, b).sum())


def target_mask_iou(predicted: np.ndarray, split: SegmentationSplit) -> dict[str, dict]:
    """Per target kind: {"iou" (mean over images, NaN without any), "n" (images), "not_found"}
    of the largest predicted component against the scene's only object of that kind."""
    ious: dict[str, list[float]] = {k: [] for k in KINDS}
    for pred, objects, record in zip(predicted, split.objects, split.records, strict=True):
        for kind in KINDS:
            entries = [k for k, o in enumerate(record["objects"]) if o["kind"] == kind]
            if len(entries) != 1 or not record["objects"][entries[0]]["pixels"]:
                continue
            mask = largest_component(pred == CLASSES.index(kind))
            truth = objects == entries[0] + 1
            ious[kind].append(0.0 if mask is None else _iou(mask, truth))
    return {
        kind: {
            "iou": float(np.mean(v)) if v else float("nan"),
            "n": len(v),
            "not_found": int(sum(x == 0.0 for x in v)),
        }
        for kind, v in ious.items()
    }


def evaluate_split(segmenter: Segmenter, split: SegmentationSplit) -> dict:
    """{"n", "class_iou", "target_class_miou", "target_mask_iou"} of one split."""
    predicted = predicted_classes(segmenter, split)
    per_class = class_iou(predicted, split.masks)
    return {
        "n": len(split),
        "class_iou": per_class,
        "target_class_miou": float(np.mean([per_class[k] for k in KINDS])),
        "target_mask_iou": target_mask_iou(predicted, split),
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--checkpoint", required=True, help="segmenter checkpoint folder")
    parser.add_argument("--data", required=True, help="segmentation data set folder")
    parser.add_argument("--splits", default="dev,test", help="comma-separated (default dev,test)")
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON line")


def main(args: argparse.Namespace) -> int:
    if args.threads < 1:
        raise InputError(f"--threads must be >= 1; got {args.threads}")
    torch.set_num_threads(args.threads)
    segmenter, _ = load_segmenter(args.checkpoint)
    splits = [s for s in args.splits.split(",") if s]
    if not splits:
        raise InputError(f"--splits must name at least one split; got {args.splits!r}")
    figures = {}
    for split in splits:
        data = SegmentationSplit.load(args.data, split, segmenter.input_hw)
        figures[split] = result = evaluate_split(segmenter, data)
        if not args.json:
            print(f"{split} ({result['n']} images)")
            print(
                "  class IoU: " + ", ".join(f"{c} {v:.3f}" for c, v in result["class_iou"].items())
            )
            print(
                "  target-mask IoU: "
                + ", ".join(
                    f"{k} {v['iou']:.3f} (n {v['n']}, not found {v['not_found']})"
                    for k, v in result["target_mask_iou"].items()
                )
            )
    if args.json:
        print(json.dumps({"checkpoint": args.checkpoint, "data": args.data, "splits": figures}))
    return 0
