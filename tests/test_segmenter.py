"""The clutter segmenter: its network, its checkpoints, its training and its evaluation."""

from __future__ import annotations

import argparse
import json

import cv2
import numpy as np
import pytest
import torch

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.learned.checkpoint import load_checkpoint
from rgb2dmp.learned.copy_checkpoint import copy_checkpoint
from rgb2dmp.learned.evaluate_segmenter import class_iou, target_mask_iou
from rgb2dmp.learned.segmentation_dataset import (
    SegmentationSplit,
    read_segmentation_sample,
    write_segmentation_sample,
)
from rgb2dmp.learned.segmenter import (
    CLASSES,
    KINDS,
    OTHER_CLASS,
    Segmenter,
    class_of_kind,
    largest_component,
    unet_segmenter,
)
from rgb2dmp.learned.segmenter_checkpoint import load_segmenter, save_segmenter
from rgb2dmp.learned.train_segmenter import augment_batch, class_weights
from rgb2dmp.learned.train_segmenter import main as train_main
from rgb2dmp.system.errors import InputError

# A colour per class, so that a tiny network learns the synthetic scenes in two epochs.
_COLOURS = {
    1: (200, 30, 30),
    2: (30, 200, 30),
    3: (30, 30, 200),
    4: (220, 220, 30),
    5: (90, 90, 90),
}


def _synthetic_sample(rng: np.random.Generator):
    """A 640 x 480 'table' with four to six discs and squares of known kinds."""
    rgb = np.full((480, 640, 3), (160, 110, 70), np.uint8)
    mask, objects = np.zeros((480, 640), np.uint8), np.zeros((480, 640), np.uint8)
    kinds = list(rng.permutation(KINDS)[: rng.integers(2, 5)]) + ["book", "block"]
    entries = []
    for k, kind in enumerate(kinds):
        cls = class_of_kind(kind)
        x, y = 60 + 100 * k + int(rng.integers(-10, 10)), int(rng.integers(80, 400))
        shape = np.zeros((480, 640), np.uint8)
        if kind in ("ball", "mug", "can"):
            cv2.circle(shape, (x, y), 35, 1, -1)
        else:
            cv2.rectangle(shape, (x - 30, y - 30), (x + 30, y + 30), 1, -1)
        rgb[shape > 0], mask[shape > 0], objects[shape > 0] = _COLOURS[cls], cls, k + 1
        entries.append({"name": f"object_{k}", "kind": kind, "class": cls, "pixels": 0})
    for k, entry in enumerate(entries):
        entry["pixels"] = int((objects == k + 1).sum())
    record = {
        "seed": 0,
        "kinds_present": sorted(set(kinds)),
        "objects": entries,
        "target": {"name": "object_0", "kind": kinds[0]},
        "classes": list(CLASSES),
    }
    return rgb, mask, objects, record


@pytest.fixture(scope="module")
def synthetic_data(tmp_path_factory):
    root = tmp_path_factory.mktemp("segmentation")
    rng = np.random.default_rng(0)
    for split, n in (("train", 8), ("dev", 4)):
        for i in range(n):
            write_segmentation_sample(root / split / f"scene_{i:06d}", *_synthetic_sample(rng))
    return root


def _train_args(data, out, **kwargs):
    base = dict(
        data=[str(data)],
        out=str(out),
        epochs=2,
        lr=1e-2,
        lr_halve_every=10,
        batch_size=4,
        input_hw=[96, 128],
        width=4,
        seed=0,
        init_from=None,
        threads=1,
        max_minutes=None,
        progress=False,
    )
    base.update(kwargs)
    return argparse.Namespace(**base)


@pytest.fixture(scope="module")
def trained(synthetic_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "segmenter"
    assert train_main(_train_args(synthetic_data, out)) == 0
    return out


def test_the_network_gives_logits_of_every_class_at_its_input_size():
    net = unet_segmenter(stem=4, widths=(4, 8, 16, 32)).eval()
    image = torch.randint(0, 256, (2, 3, 32, 48), dtype=torch.uint8)
    assert net(image).shape == (2, len(CLASSES), 32, 48)
    with pytest.raises(ValueError, match="multiples of 16"):
        net(image[..., :40])
    folded = net.for_inference("folded")
    torch.testing.assert_close(folded(image), net(image), atol=1e-4, rtol=1e-4)
    with pytest.raises(ValueError, match="positive integers"):
        unet_segmenter(widths=(4, 8, 16))


def test_classes_and_the_largest_component():
    assert CLASSES[1:5] == KINDS and CLASSES[0] == "background"
    assert [class_of_kind(k) for k in (*KINDS, "bottle", "block", "book")] == [1, 2, 3, 4, 5, 5, 5]
    assert OTHER_CLASS == 5
    mask = np.zeros((20, 30), bool)
    mask[2:5, 2:5], mask[10:18, 10:20] = True, True
    largest = largest_component(mask)
    assert largest.sum() == 80 and largest[12, 12] and not largest[3, 3]
    assert largest_component(np.zeros((20, 30), bool)) is None


def test_an_unknown_kind_is_refused_with_the_kinds():
    segmenter = Segmenter(unet_segmenter(stem=4, widths=(4, 8, 16, 32)), (96, 128))
    rgb = np.zeros((480, 640, 3), np.uint8)
    with pytest.raises(ValueError, match=r"kind must be one of \['mug', 'can', 'box', 'ball'\]"):
        segmenter.target_mask(rgb, "cup")
    with pytest.raises(ValueError, match="rgb must be uint8"):
        segmenter.target_mask(rgb.astype(float), "mug")


def test_ignored_pixels_are_no_candidates_of_the_target(monkeypatch):
    segmenter = Segmenter(unet_segmenter(stem=4, widths=(4, 8, 16, 32)), (96, 128))
    classes = np.zeros((48, 64), np.uint8)
    classes[2:6, 2:6], classes[20:40, 20:40] = 3, 3  # two "box" blobs, the larger one ignored
    monkeypatch.setattr(segmenter, "predict", lambda rgb: classes.copy())
    rgb = np.zeros((48, 64, 3), np.uint8)
    assert segmenter.target_mask(rgb, "box").sum() == 400
    ignore = np.zeros((48, 64), bool)
    ignore[15:45, 15:45] = True
    mask = segmenter.target_mask(rgb, "box", ignore=ignore)
    assert mask.sum() == 16 and mask[3, 3]
    with pytest.raises(ValueError, match="ignore must be a mask"):
        segmenter.target_mask(rgb, "box", ignore=ignore[:10])
    target, occupied = segmenter.look(rgb, "box", ignore=ignore)
    assert np.array_equal(target, mask)
    assert np.array_equal(occupied, (classes != 0) | ignore)  # any object, and the ignored


def test_augmentation_flips_image_and_labels_together():
    x = torch.arange(2 * 3 * 4 * 6, dtype=torch.uint8).reshape(2, 3, 4, 6)
    y = x[:, 0].long()
    ax, ay = augment_batch(x, y, np.random.default_rng(3))
    for i in range(2):
        flips = [d for d in ((1,), (0,), (0, 1)) if torch.equal(ay[i], y[i].flip(d))] or [()]
        flipped = x[i].flip([d + 1 for d in flips[0]]) if flips[0] else x[i]
        # The colour jitter keeps the order of a channel's values, so the flip shows in both.
        assert torch.equal(ax[i, 0].flatten().argsort(), flipped[0].flatten().argsort())
    weights = class_weights(torch.tensor([[0, 0, 0, 1]]))
    assert weights.mean().item() == pytest.approx(1.0) and weights[1] > weights[0]


@pytest.mark.slow
def test_tiny_training_lowers_the_loss_and_writes_a_segmenter(trained, synthetic_data):
    rows = (trained / "losses.csv").read_text().splitlines()
    assert rows[0].split(",")[:3] == ["epoch", "lr", "train_loss"]
    losses = [float(r.split(",")[2]) for r in rows[1:]]
    assert len(losses) == 2 and losses[1] < losses[0]
    segmenter, config = load_segmenter(trained)
    assert config["input_hw"] == [96, 128] and config["classes"] == list(CLASSES)
    assert config["command"].startswith("rgb2dmp train-segmenter --data")
    best = max(float(r.split(",")[4]) for r in rows[1:])
    assert config["dev"]["dev_target_miou"] == pytest.approx(best)
    rgb, _, _, record = read_segmentation_sample(synthetic_data / "dev" / "scene_000000")
    mask = segmenter.target_mask(rgb, record["target"]["kind"])
    assert mask is None or (mask.shape == (480, 640) and mask.dtype == bool)
    with pytest.raises(ValueError, match="holds a run with other settings"):
        train_main(_train_args(synthetic_data, trained, lr=1e-3))


def test_a_run_goes_on_from_a_checkpoint_on_joined_data_sets(trained, synthetic_data, tmp_path):
    more = tmp_path / "more"
    rng = np.random.default_rng(1)
    for split, n in (("train", 4), ("dev", 2)):
        for i in range(n):
            write_segmentation_sample(more / split / f"scene_{i:06d}", *_synthetic_sample(rng))
    out = tmp_path / "tuned"
    args = _train_args(synthetic_data, out, epochs=1, lr=1e-3, init_from=str(trained))
    args.data = [str(synthetic_data), str(more)]
    assert train_main(args) == 0
    _, config = load_segmenter(out)
    assert config["train_images"] == 12 and config["init_from"] == str(trained)
    assert config["init_from_command"].startswith("rgb2dmp train-segmenter --data")
    assert "--init-from" in config["command"] and str(more) in config["command"]
    # Started from the trained weights: its first epoch is below the scratch run's first.
    tuned = float((out / "losses.csv").read_text().splitlines()[1].split(",")[2])
    scratch = float((trained / "losses.csv").read_text().splitlines()[1].split(",")[2])
    assert tuned < scratch
    dev = SegmentationSplit.load([synthetic_data, more], "dev", (96, 128))
    assert len(dev) == 6 and dev.names[-1] == "more/scene_000001"
    with pytest.raises(InputError, match="is not the run's"):
        train_main(_train_args(synthetic_data, tmp_path / "wide", width=8, init_from=str(trained)))
    with pytest.raises(InputError, match="given twice"):
        twice = _train_args(synthetic_data, tmp_path / "twice")
        twice.data = [str(more), str(more / ".." / "more")]
        train_main(twice)


@pytest.mark.slow
def test_evaluation_prints_class_and_target_mask_iou(trained, synthetic_data, capsys):
    argv = ["--checkpoint", str(trained), "--data", str(synthetic_data), "--splits", "dev"]
    assert cli.main(["evaluate-segmenter", *argv, "--threads", "1", "--json"]) == 0
    figures = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["splits"]["dev"]
    assert figures["n"] == 4 and set(figures["class_iou"]) == set(CLASSES)
    assert set(figures["target_mask_iou"]) == set(KINDS)
    assert sum(v["n"] for v in figures["target_mask_iou"].values()) > 0
    # A perfect prediction scores 1 on every measure.
    dev = SegmentationSplit.load(synthetic_data, "dev", (96, 128))
    assert all(v == 1.0 for v in class_iou(dev.masks, dev.masks).values())
    perfect = target_mask_iou(dev.masks, dev)
    assert all(v["iou"] == 1.0 for v in perfect.values() if v["n"])


def test_checkpoints_of_the_wrong_kind_are_refused_and_a_copy_is_float16(tmp_path):
    torch.manual_seed(0)
    net = unet_segmenter(stem=4, widths=(4, 8, 16, 32))
    source = save_segmenter(tmp_path / "segmenter", net, (96, 128), {"command": "test"})
    with pytest.raises(ValueError, match="is a segmenter checkpoint"):
        load_checkpoint(source)
    for architecture, kind in (("resnet18_dmp", "a path"), ("neighbour_side", "a side")):
        folder = tmp_path / architecture
        folder.mkdir()
        (folder / "config.json").write_text(json.dumps({"architecture": architecture}))
        with pytest.raises(ValueError, match=f"is {kind} checkpoint .* not a segmenter"):
            load_segmenter(folder)
    half = tmp_path / "float16"
    assert copy_checkpoint(source, half, "float16") < 1e-3
    segmenter, _ = load_segmenter(source)
    loaded, config = load_segmenter(half)
    assert config["storage_dtype"] == "float16" and config["shipped_from"].startswith(str(source))
    rgb = np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    assert (loaded.predict(rgb) == segmenter.predict(rgb)).mean() > 0.99
