"""The grasp task's learned side: the 4-channel input, grasp samples, training and evaluation of
the 3-DoF Resnet-DMP, and the GraspPerception system in a diagram without the station."""

import json
import math

import numpy as np
import pytest
import torch
from helpers import rgba_image, untrained_checkpoint
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource
from pydrake.systems.sensors import ImageGrey8U

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.learned.augment import Augmentation, AugmentationConfig
from rgb2dmp.learned.checkpoint import (
    MIN_INPUT_SIZES,
    load_checkpoint,
    load_config,
)
from rgb2dmp.learned.dataset import DemoDataset, canonical_yaw
from rgb2dmp.learned.evaluate import evaluate_checkpoint
from rgb2dmp.learned.grasp_input import (
    DISC_FILL,
    enclosing_circle,
    grasp_channels,
    grasp_network_input,
)
from rgb2dmp.learned.grasp_perception import GraspPerception
from rgb2dmp.learned.losses import yaw_error_deg
from rgb2dmp.learned.perception import DmpPerception
from rgb2dmp.learned.train_config import TrainConfig
from rgb2dmp.learned.train_loop import train
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.samples import write_sample
from rgb2dmp.system.target_kinds import TARGET_KINDS

H, W = 480, 640


def disc(cx, cy, r, shape=(H, W)):
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    return (xx - cx) ** 2 + (yy - cy) ** 2 < r**2


def grasp_sample(rng):
    """A table with a few coloured blocks and a blue disc as the target; a straight approach
    from 150 px away, the yaw the approach's direction (atan2 in pixels)."""
    image = np.full((H, W, 3), 200, np.uint8)
    for _ in range(4):
        x0, y0 = rng.integers(100, 540), rng.integers(80, 400)
        image[y0 - 20 : y0 + 20, x0 - 20 : x0 + 20] = rng.integers(0, 256, 3)
    cx, cy = rng.uniform(220, 420), rng.uniform(140, 340)
    mask = disc(cx, cy, 35)
    image[mask] = (30, 60, 220)
    yaw = rng.uniform(-math.pi, math.pi)
    start = np.array([cx, cy]) - 150 * np.array([math.cos(yaw), math.sin(yaw)])
    s = np.linspace(0, 1, 60)[:, None]
    path = np.c_[start + s * (np.array([cx, cy]) - start), np.full(len(s), yaw)]
    return image, path, mask


@pytest.fixture(scope="module")
def grasp_data(tmp_path_factory):
    root = tmp_path_factory.mktemp("grasp")
    rng = np.random.default_rng(0)
    for split, n in (("train", 6), ("dev", 2), ("test", 2)):
        for i in range(n):
            image, path, mask = grasp_sample(rng)
            meta = {"task": "grasp", "target_kind": TARGET_KINDS[i % len(TARGET_KINDS)]}
            write_sample(root / split / f"g{i:03d}", image, path, 8, meta, target_mask=mask)
    return root


@pytest.fixture(scope="module")
def grasp_checkpoint(tmp_path_factory):
    """An untrained grasp checkpoint (3 DoFs, 4 channels, K = 6, 32 px)."""
    return untrained_checkpoint(tmp_path_factory.mktemp("ckpt") / "grasp", n_dofs=3, in_channels=4)


@pytest.fixture(scope="module")
def grasp_network(grasp_checkpoint):
    """(model, config) of `grasp_checkpoint`, loaded once."""
    return load_checkpoint(grasp_checkpoint)


# --- the 4-channel input ------------------------------------------------------------------------


def test_the_disc_encloses_the_mask_and_replaces_its_colour():
    mask = np.zeros((H, W), bool)
    mask[200:230, 300:380] = True  # a 30 x 80 box: circle through its corners
    cx, cy, r = enclosing_circle(mask)
    assert (cx, cy) == pytest.approx((339.5, 214.5), abs=0.01)
    assert r == pytest.approx(math.hypot(39.5, 14.5), abs=0.05)
    rgb = np.random.default_rng(0).integers(0, 256, (H, W, 3), dtype=np.uint8)
    x = grasp_channels(rgb, mask)
    inside = x[:, :, 3] == 255
    assert set(np.unique(x[:, :, 3])) == {0, 255}
    assert inside[mask].all() and inside.sum() > mask.sum()
    assert (x[inside, :3] == DISC_FILL).all()
    np.testing.assert_array_equal(x[~inside, :3], rgb[~inside])


def test_a_wrong_or_empty_mask_is_refused():
    rgb = np.zeros((H, W, 3), np.uint8)
    with pytest.raises(InputError, match=r"shape \(480, 640\)"):
        grasp_network_input(rgb, np.ones((240, 320), bool), 32)
    with pytest.raises(InputError, match="empty"):
        grasp_network_input(rgb, np.zeros((H, W), bool), 32)
    with pytest.raises(InputError, match="empty"):
        enclosing_circle(np.zeros((10, 10), np.uint8))
    outside = np.zeros((H, W), bool)
    outside[200:210, 5:15] = True  # in the image, left of the 480 x 480 centre crop
    with pytest.raises(InputError, match="outside the network's centre crop"):
        grasp_network_input(rgb, outside, 32)


def test_a_raw_grasp_item_is_the_perception_input(grasp_data):
    data = DemoDataset(grasp_data, "dev", input_size=64)
    assert data.kind.has_mask and data.n_dofs == 3
    sample = data.samples[1]
    item = data[1]
    x = grasp_network_input(sample.image, sample.target_mask, 64)
    assert x.shape == (1, 4, 64, 64) and x.dtype == torch.uint8
    torch.testing.assert_close(item["image"], x[0], rtol=0, atol=0)
    assert item["path"].shape == (3, 50)
    np.testing.assert_allclose(item["path"][2].numpy(), sample.path_px[0, 2] / (2 * math.pi))


# --- training and evaluation --------------------------------------------------------------------


def test_the_yaw_error_is_in_degrees_and_wraps_at_half_a_turn():
    path = torch.zeros(2, 3, 4)
    pred = torch.zeros(2, 3, 4)
    path[:, 2] = torch.tensor([179.0, -179.0, 90.0, 0.0]) / 360.0  # yaw / 2 pi, in turns
    pred[:, 2] = torch.tensor([-179.0, 179.0, 100.0, 360.0]) / 360.0
    pred[1, 2] += 1.0  # a whole turn more: the same direction
    np.testing.assert_allclose(yaw_error_deg(pred, path).numpy(), [3.5, 3.5], atol=1e-4)


def _config(data, out, **kwargs):
    base = dict(
        model="resnet18_dmp",
        data=str(data),
        out=str(out),
        epochs=1,
        batch_size=6,
        input_size=32,
        copies=1,
        dev_copies=1,
        progress=False,
    )
    return TrainConfig(**dict(base, **kwargs))


@pytest.mark.slow
def test_a_grasp_set_trains_and_evaluates_a_four_channel_yaw_network(grasp_data, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train", "--model", "resnet18_dmp", "--data", str(grasp_data), "--out", str(out)]
    argv += ["--epochs", "2", "--copies", "1", "--dev-copies", "1", "--input-size", "32"]
    assert cli.main(argv + ["--batch-size", "6", "--no-progress"]) == 0
    config = load_config(out)
    assert (config["n_dofs"], config["in_channels"]) == (3, 4)
    header = (out / "losses.csv").read_text().splitlines()[0].split(",")
    assert header[-2:] == ["dev_yaw_deg", "dev_raw_yaw_deg"]
    capsys.readouterr()
    argv = ["evaluate", "--checkpoint", str(out), "--data", str(grasp_data), "--json"]
    assert cli.main(argv + ["--augment-copies", "1", "--worst", "1"]) == 0
    printed = capsys.readouterr().out
    assert "yaw error [deg]" in printed and "RMSE [px]" in printed
    result = json.loads(printed.splitlines()[-1])
    for split in ("train", "dev", "test"):
        entry = result["splits"][split]
        assert 0 <= entry["yaw_error_mean_deg"] <= 180 and entry["rmse_mean_px"] > 0
        assert 0 <= entry["raw"]["yaw_error_mean_deg"] <= 180
        assert all(0 <= row["yaw_error_deg"] <= 180 for row in entry["samples"])


def test_a_grasp_set_refuses_the_networks_and_flags_it_cannot_feed(grasp_data, tmp_path):
    vimednet = _config(
        grasp_data, tmp_path / "v", model="vimednet", input_size=MIN_INPUT_SIZES["vimednet"]
    )
    with pytest.raises(InputError, match="grey"):
        train(vimednet)
    with pytest.raises(InputError, match="view-features"):
        train(_config(grasp_data, tmp_path / "f", view_features=True))


def test_grasp_and_unveil_checkpoints_and_data_do_not_mix(
    grasp_checkpoint, grasp_network, tmp_path
):
    unveil = tmp_path / "unveil"
    write_sample(unveil / "dev" / "u", np.zeros((H, W, 3), np.uint8), [[1, 2], [3, 4], [5, 6]])
    with pytest.raises(InputError, match="not grasp samples"):
        evaluate_checkpoint(grasp_checkpoint, unveil, ["dev"], log=print)
    with pytest.raises(ValueError, match="GraspPerception"):
        DmpPerception(*grasp_network)
    xy = untrained_checkpoint(tmp_path / "xy")
    with pytest.raises(InputError, match="n_dofs is 2, expected 3"):
        GraspPerception.FromCheckpoint(xy, segmenter=ColourSegmenter())


# --- the perception system ----------------------------------------------------------------------


TARGET_RGB = (30, 60, 220)


class ColourSegmenter:
    """A fake segmenter: the target is what has its colour; None for a kind it lacks."""

    def __init__(self, kind="mug"):
        self.kind, self.calls = kind, 0

    def target_mask(self, rgb, kind):
        self.calls += 1
        return (rgb == TARGET_RGB).all(axis=2) if kind == self.kind else None


def picture(centre, seed=3):
    rgb = np.random.default_rng(seed).integers(0, 200, (H, W, 3), dtype=np.uint8)
    rgb[disc(*centre, 30)] = TARGET_RGB
    return rgb


def _diagram(perception, rgb, kind):
    builder = DiagramBuilder()
    builder.AddNamedSystem("perception", perception)
    image = builder.AddNamedSystem(
        "camera", ConstantValueSource(AbstractValue.Make(rgba_image(rgb)))
    )
    name = builder.AddNamedSystem("kind", ConstantValueSource(AbstractValue.Make(kind)))
    builder.Connect(image.get_output_port(), perception.get_color_image_input_port())
    builder.Connect(name.get_output_port(), perception.get_target_kind_input_port())
    builder.ExportOutput(perception.GetOutputPort("weights"), "weights")
    builder.ExportOutput(perception.GetOutputPort("target_found"), "target_found")
    return builder.Build(), perception


def test_grasp_perception_in_a_diagram_follows_the_mask(grasp_checkpoint, grasp_network):
    segmenter = ColourSegmenter()
    perception = GraspPerception.FromCheckpoint(grasp_checkpoint, segmenter=segmenter)
    diagram, _ = _diagram(perception, picture((300, 200)), "mug")
    context = diagram.CreateDefaultContext()
    weights = diagram.GetOutputPort("weights").Eval(context).copy()
    assert weights.shape == (3 * 6,) and np.isfinite(weights).all()
    assert diagram.GetOutputPort("target_found").Eval(context)[0] == 1.0
    with torch.no_grad():
        x = grasp_network_input(picture((300, 200)), disc(300, 200, 30), 32)
        direct = perception.network(x)[0].numpy()
    # Same size as the training images: the weights are the network's own.
    np.testing.assert_allclose(weights, direct.reshape(-1), atol=1e-6)
    diagram.GetOutputPort("weights").Eval(context)
    assert perception.num_network_evaluations == 1 and segmenter.calls == 1

    moved, _ = _diagram(GraspPerception(*grasp_network, segmenter), picture((380, 300)), "mug")
    assert not np.allclose(
        moved.GetOutputPort("weights").Eval(moved.CreateDefaultContext()), weights
    )


def test_a_target_not_found_and_an_unknown_kind(grasp_network):
    rgb = picture((300, 200))
    perception = GraspPerception(*grasp_network, ColourSegmenter(kind="can"))
    diagram, _ = _diagram(perception, rgb, "box")
    context = diagram.CreateDefaultContext()
    assert diagram.GetOutputPort("target_found").Eval(context)[0] == 0.0
    assert np.isnan(diagram.GetOutputPort("weights").Eval(context)).all()
    assert perception.num_network_evaluations == 0
    diagram, _ = _diagram(GraspPerception(*grasp_network, ColourSegmenter()), rgb, "teapot")
    with pytest.raises(InputError, match=r"\['mug', 'can', 'box', 'ball'\]"):
        diagram.GetOutputPort("weights").Eval(diagram.CreateDefaultContext())


def test_the_oracle_mode_takes_the_mask_and_any_image_size(grasp_network):
    system = GraspPerception(*grasp_network)
    context = system.CreateDefaultContext()
    blocks = np.random.default_rng(4).integers(0, 256, (12, 16, 3), dtype=np.uint8)
    rgb = np.kron(blocks, np.ones((20, 20, 1), np.uint8))
    big = np.kron(rgb, np.ones((2, 2, 1), np.uint8))
    mask = ImageGrey8U(W // 2, H // 2)
    mask.mutable_data[100:140, 140:180, 0] = 255
    system.get_color_image_input_port().FixValue(context, rgba_image(rgb))
    system.get_target_kind_input_port().FixValue(context, "ball")
    system.get_target_mask_input_port().FixValue(context, mask)
    small = system.GetOutputPort("weights").Eval(context).copy()
    big_mask = np.kron(mask.data[:, :, 0], np.ones((2, 2), np.uint8))
    # Twice the size: the same normalised weights, up to the resampling.
    np.testing.assert_allclose(system.Predict(big, "ball", big_mask).reshape(-1), small, atol=0.05)
    mask.mutable_data[:] = 0
    system.get_target_mask_input_port().FixValue(context, mask)
    assert system.GetOutputPort("target_found").Eval(context)[0] == 0.0


def test_flipped_copies_keep_the_yaw_label_on_one_branch(grasp_data):
    """A horizontal flip maps an approach at yaw to pi - yaw: the label is put back on the
    branch of [-pi, pi] at the path's start, so flipped and plain copies share one target."""
    path = np.c_[np.linspace(300, 320, 5), np.linspace(400, 200, 5), np.full(5, -np.pi / 2)]
    assert np.allclose(canonical_yaw(path[:, [0, 1, 2]] + [0, 0, 2 * np.pi]), path)
    assert np.array_equal(canonical_yaw(path[:, :2]), path[:, :2])
    flip = Augmentation(AugmentationConfig(flip_p=1.0))
    data = DemoDataset(grasp_data, "train", input_size=32, augmentation=flip, n_points=20)
    for i in range(len(data)):
        yaw = data[i]["path"][2].numpy() * 2 * np.pi
        assert -np.pi <= yaw[0] <= np.pi
