"""The neighbours' side network: its window, its mirror symmetry, its checkpoint, its training,
and the perception system that lets it choose a two-sided network's side."""

import argparse
import json
import shutil

import numpy as np
import pytest
import torch
from helpers import save_test_checkpoint
from pydrake.math import RigidTransform, RollPitchYaw
from torch import nn

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.episodes.seeds import training_seeds
from rgb2dmp.learned import train_side
from rgb2dmp.learned.checkpoint import build_model, model_config, save_checkpoint
from rgb2dmp.learned.copy_checkpoint import copy_checkpoint
from rgb2dmp.learned.perception import DmpPerception, network_input
from rgb2dmp.learned.side_checkpoint import (
    is_side_checkpoint,
    load_side_checkpoint,
    save_side_checkpoint,
)
from rgb2dmp.learned.side_net import (
    SIDE_CROP_HW,
    SIDE_WINDOW_M,
    SIDE_WINDOW_UP_M,
    NeighbourSideNet,
    balance_class,
    side_crop,
    side_crop_matrix,
    side_from_logits,
)
from rgb2dmp.learned.train_side import main as train_side_main
from rgb2dmp.system.samples import write_sample
from rgb2dmp.system.viewpoint import view_features

FX = 615.0
X_WC = RigidTransform(RollPitchYaw(-np.pi / 2, 0, -np.pi / 2), [-0.7, 0.0, 1.0])
PLANE = {"p_WP": [-0.05, 0.0, 1.0], "n_W": [-1.0, 0.0, 0.0]}
DISTANCE = 0.65  # the camera's distance to that plane (m)


def test_the_window_is_metric_and_centred_on_the_start():
    h, w = SIDE_CROP_HW
    start = np.array([300.0, 250.0])
    M = side_crop_matrix(start, FX, DISTANCE)
    px_per_m = FX / DISTANCE
    # The start is on the centre line; SIDE_WINDOW_M to its right is the right edge, as far
    # up as SIDE_WINDOW_UP_M the top edge (pixel edges: -0.5 and w - 0.5).
    np.testing.assert_allclose(M @ [*start, 1.0], [w / 2 - 0.5, h * 0.8 - 0.5], atol=1e-9)
    edge = start + [SIDE_WINDOW_M * px_per_m, -SIDE_WINDOW_UP_M * px_per_m]
    np.testing.assert_allclose(M @ [*edge, 1.0], [w - 0.5, -0.5], atol=1e-9)
    # A twice as distant camera sees the same metric window in half the pixels.
    far = side_crop_matrix(start, FX, 2 * DISTANCE)
    np.testing.assert_allclose(far[:, :2], 2 * M[:, :2])
    rgb = np.zeros((480, 640, 3), np.uint8)
    x_mark = int(start[0] + 0.08 * px_per_m)  # a bright column 8 cm right of the start
    rgb[:, x_mark - 1 : x_mark + 2] = 255
    window = side_crop(rgb, start, FX, DISTANCE)
    assert window.shape == (h, w, 3) and window.dtype == np.uint8
    column = int(np.argmax(window[h // 2, :, 0]))
    assert abs(column - (w / 2 + w / 4)) <= 2  # a quarter of the width right of the centre
    for bad in (([np.nan, 1.0], FX, DISTANCE), (start, 0.0, DISTANCE), (start, FX, -1.0)):
        with pytest.raises(ValueError, match="start_px must be finite and fx_px, distance_m > 0"):
            side_crop_matrix(*bad)
    with pytest.raises(ValueError, match="rgb must be uint8"):
        side_crop(rgb.astype(float), start, FX, DISTANCE)


def test_the_network_answers_a_mirrored_window_with_the_mirrored_class():
    torch.manual_seed(0)
    net = NeighbourSideNet().eval()
    window = torch.randint(0, 256, (4, 3, *SIDE_CROP_HW), dtype=torch.uint8)
    with torch.no_grad():
        logits, mirrored = net(window), net(window.flip(3))
    np.testing.assert_allclose(mirrored.numpy(), logits.flip(1).numpy(), atol=1e-5)
    assert not torch.allclose(logits[:, 0], logits[:, 2])
    with pytest.raises(ValueError, match="window must have shape"):
        net(window[:, :, :50])
    with pytest.raises(ValueError, match="uint8 or floating point"):
        net(window.to(torch.int32))


def test_the_inference_copy_folds_batchnorm_and_leaves_the_network_alone(tmp_path):
    torch.manual_seed(5)
    net = NeighbourSideNet().eval()
    gen = torch.Generator().manual_seed(3)
    for m in net.modules():  # statistics far from the identity, so that folding them shows
        if isinstance(m, nn.BatchNorm2d):
            m.running_mean.copy_(0.2 * torch.randn(m.num_features, generator=gen))
            m.running_var.copy_(0.5 + torch.rand(m.num_features, generator=gen))
    window = torch.randint(0, 256, (3, 3, *SIDE_CROP_HW), dtype=torch.uint8)
    with torch.no_grad():
        ref = net(window)
        folded, fast = net.for_inference("folded"), net.for_inference("folded-bfloat16")
        torch.testing.assert_close(folded(window), ref, atol=1e-4, rtol=1e-4)
        torch.testing.assert_close(fast(window), ref, atol=0.05, rtol=0.05)
        torch.testing.assert_close(net(window), ref, rtol=0, atol=0)
    assert not any(isinstance(m, nn.BatchNorm2d) for m in fast.modules())
    assert any(isinstance(m, nn.BatchNorm2d) for m in net.modules()) and not net.inference_only
    with pytest.raises(ValueError, match="inference copy"):
        fast.train()
    with pytest.raises(ValueError, match="inference copy"):
        save_side_checkpoint(tmp_path / "side", fast, {"paths_checkpoint": str(tmp_path)})
    with pytest.raises(ValueError, match="eval mode"):
        NeighbourSideNet().train().fold_batchnorm()


def test_classes_and_sides():
    assert [balance_class(b) for b in (-2, -1, 0, 1, 3)] == [0, 0, 1, 2, 2]
    with pytest.raises(ValueError, match="balance must be an integer"):
        balance_class(0.5)
    logits = torch.tensor([[3.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 3.0], [0.0, 3.0, 0.0]])
    fallback = torch.tensor([1, 1, -1, -1])
    assert side_from_logits(logits, fallback).tolist() == [-1, 1, 1, -1]
    unsure = torch.tensor([[1.0, 0.0, 0.5], [0.0, 0.0, 3.0]])  # p(left) 0.51, p(right) 0.91
    assert side_from_logits(unsure, torch.tensor([1, -1]), 0.6).tolist() == [1, 1]
    with pytest.raises(ValueError, match="min_probability must be in"):
        side_from_logits(logits, fallback, 1.5)


def _paths_checkpoint(folder, data=None):
    """A two-sided 32 px Resnet-DMP whose paths start at the image centre (320, 240), trained
    (as its config says) on `data`."""
    arch = model_config("resnet18_dmp", n_kernels=6, input_size=32, n_view_features=3)
    torch.manual_seed(0)
    model = build_model(arch)
    with torch.no_grad():
        for layer in (model.head, model.view_head.other):
            layer.weight.mul_(1e-3)
            layer.bias.fill_(0.5)
    trained_on = {} if data is None else {"train_config": {"data": [str(data)]}}
    return save_test_checkpoint(folder, model, arch, **trained_on)


def _demo_set(root, seed=0):
    """Samples with two dark 'hinges' above the image centre: right, left or on both sides."""
    rng = np.random.default_rng(seed)
    px_per_m = FX / DISTANCE
    camera = {"fx": FX, "fy": FX, "cx": 319.5, "cy": 239.5, "X_WC": X_WC.GetAsMatrix4().tolist()}
    for split, n in (("train", 12), ("dev", 6)):
        for i in range(n):
            balance = (-1, 0, 1)[i % 3]
            rgb = np.full((480, 640, 3), rng.integers(180, 240), np.uint8)
            offsets = {-1: [-0.06], 0: [-0.06, 0.06], 1: [0.06]}[balance]
            for off in offsets:
                x = int(320 + off * px_per_m + rng.integers(-5, 6))
                rgb[150:235, x - 3 : x + 4] = (40, 90, 30)
            side = balance if balance else 1
            path = np.stack([320 + side * 100 * np.linspace(0, 1, 50), np.full(50, 240.0)], 1)
            meta = {
                "scene_seed": seed + (100 if split == "train" else 200) + i,
                "camera": camera,
                "task_plane": PLANE,
                "sweep": {"side": side},
                "neighbour_balance": balance,
            }
            write_sample(root / split / f"sim_{i:05d}", rgb, path, 6, meta)
    return root


def _args(paths, data, out, **kwargs):
    base = dict(
        paths=paths,
        data=[data],
        out=out,
        epochs=4,
        lr=3e-3,
        lr_halve_every=10,
        batch_size=6,
        start_jitter=0.002,
        seed=0,
        threads=1,
        max_minutes=None,
        progress=False,
    )
    base.update(kwargs)
    return argparse.Namespace(**base)


@pytest.fixture(scope="module")
def side_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("side")
    paths = _paths_checkpoint(root / "paths", _demo_set(root / "paths_data", seed=1000))
    data = _demo_set(root / "data")
    out = root / "side"
    assert train_side_main(_args(paths, data, out)) == 0
    return paths, data, out


def test_tiny_training_lowers_the_loss_and_keeps_the_best_dev_model(side_run):
    paths, data, out = side_run
    history = (out / "losses.csv").read_text().splitlines()
    assert history[0].split(",")[:3] == ["epoch", "lr", "train_loss"]
    losses = [float(row.split(",")[2]) for row in history[1:]]
    assert len(losses) == 4 and losses[-1] < losses[0]
    assert (out / "losses.png").stat().st_size > 0
    net, config, model, path_config = load_side_checkpoint(out)
    assert is_side_checkpoint(out) and not is_side_checkpoint(paths)
    assert config["paths_checkpoint"] == "../paths"
    assert config["command"].startswith("rgb2dmp train-side --paths")
    agreements = [float(row.split(",")[4]) for row in history[1:]]
    assert config["dev"]["dev_agreement"] == pytest.approx(max(agreements))
    assert config["min_probability"] == config["dev"]["min_probability"]
    assert config["dev"]["dev_agreement"] >= config["dev"]["dev_agreement_argmax"]
    # The path network alone always sweeps one way: right on a third of the dev demos at most.
    assert config["dev"]["paths_agreement"] <= 2 / 3
    assert path_config["model_kwargs"]["n_view_features"] == 3


def test_a_run_resumes_where_it_stopped_and_refuses_other_settings(side_run, tmp_path):
    paths, data, out = side_run
    first = tmp_path / "first"
    assert train_side_main(_args(paths, data, first, epochs=1)) == 0
    assert train_side_main(_args(paths, data, first, epochs=2)) == 0
    resumed = (first / "losses.csv").read_text().splitlines()
    straight = (out / "losses.csv").read_text().splitlines()
    assert len(resumed) == 3
    for a, b in zip(resumed[1:], straight[1:3], strict=True):
        np.testing.assert_allclose(
            [float(v) for v in a.split(",")], [float(v) for v in b.split(",")], rtol=1e-4
        )
    with pytest.raises(ValueError, match="holds a run with other settings"):
        train_side_main(_args(paths, data, first, lr=1e-2))


def test_side_checkpoints_fail_clearly(side_run, tmp_path):
    paths, data, out = side_run
    bad = tmp_path / "bad"
    shutil.copytree(out, bad / "side")
    shutil.copytree(paths, bad / "paths")
    load_side_checkpoint(bad / "side")
    config_file = bad / "side" / "config.json"
    config = json.loads(config_file.read_text())
    config_file.write_text(json.dumps(dict(config, window={"half_width_m": 0.1})))
    with pytest.raises(ValueError, match="window .* differs"):
        load_side_checkpoint(bad / "side")
    config_file.write_text(json.dumps(dict(config, min_probability=2.0)))
    with pytest.raises(ValueError, match="min_probability must be a number in"):
        load_side_checkpoint(bad / "side")
    config_file.write_text(json.dumps(config))
    (bad / "side" / "model.safetensors").write_bytes(b"not safetensors")
    with pytest.raises(ValueError, match="side checkpoint .* is not a readable safetensors file"):
        load_side_checkpoint(bad / "side")
    torch.manual_seed(1)  # another path network in the place of the one trained with
    path_config = json.loads((paths / "config.json").read_text())
    save_checkpoint(bad / "paths", build_model(path_config), path_config, overwrite=True)
    with pytest.raises(ValueError, match="not the one the side network was trained with"):
        load_side_checkpoint(bad / "side")
    shutil.rmtree(bad / "paths")
    with pytest.raises(ValueError, match="has no model.safetensors"):
        load_side_checkpoint(bad / "side")
    with pytest.raises(ValueError, match="architecture must be"):
        load_side_checkpoint(paths)
    with pytest.raises(ValueError, match="no config.json"):
        load_side_checkpoint(tmp_path)
    with pytest.raises(ValueError, match="needs a two-sided"):
        DmpPerception(
            build_model(model_config("resnet18_dmp", input_size=32)),
            model_config("resnet18_dmp", input_size=32),
            side_net=NeighbourSideNet(),
        )


def test_the_training_scenes_of_a_side_checkpoint_are_its_own_and_its_path_networks(side_run):
    paths, data, out = side_run
    seeds, folders = training_seeds(out)
    own = {*range(100, 112), *range(200, 206)}
    assert seeds == own | {1000 + s for s in own}
    assert folders == f"{data}, {paths.parent / 'paths_data'}"


def test_a_side_checkpoint_is_copied_with_the_way_to_its_path_network(side_run, tmp_path):
    paths, data, out = side_run
    shipped = tmp_path / "shipped" / "side"
    assert copy_checkpoint(out, shipped, "float32") == 0.0
    net, config, _, _ = load_side_checkpoint(shipped)
    assert (shipped / config["paths_checkpoint"]).resolve() == paths.resolve()
    assert (
        config["shipped_from"] == str(out)
        and config["command"] == json.loads((out / "config.json").read_text())["command"]
    )
    assert (shipped / "losses.png").is_file()
    with pytest.raises(ValueError, match="stored as float32"):
        copy_checkpoint(out, tmp_path / "half", "float16")


class _FixedClass(nn.Module):
    """A side network that answers one class for every window (and records the windows)."""

    def __init__(self, cls):
        super().__init__()
        self.cls, self.windows = cls, []

    def forward(self, window):
        self.windows.append(window)
        return nn.functional.one_hot(torch.tensor([self.cls]), 3).float() * 5.0


def test_the_side_network_chooses_the_two_sided_networks_path(side_run):
    paths, data, out = side_run
    perception = DmpPerception.FromCheckpoint(out)
    model = perception.network
    rgb = np.random.default_rng(1).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    view = view_features(X_WC, (FX, FX, 319.5, 239.5), (640, 480), PLANE["p_WP"], PLANE["n_W"])
    with torch.no_grad():
        right, left, logit = model.forward_sides(
            network_input(rgb, perception.config), torch.tensor(view, dtype=torch.float32)[None]
        )
    own = left if float(logit[0]) > 0 else right
    start = model.view_head.path_start(right, left)[0].numpy() * [640, 480]
    assert np.allclose(start, [320, 240], atol=2)  # the checkpoint's paths start at the centre
    for cls, expected in ((0, left), (2, right), (1, own)):
        perception._side_net = _FixedClass(cls)
        w = perception.Predict(rgb, view=view, fx=FX)
        np.testing.assert_allclose(w, expected[0].numpy(), atol=1e-6)
        assert perception.last_side == {0: -1, 2: 1, 1: -1 if float(logit[0]) > 0 else 1}[cls]
        # The window it saw is the one around the paths' start (the image centre).
        seen = perception._side_net.windows[0][0].numpy().transpose(1, 2, 0)
        expected_window = side_crop(rgb, start, FX, view[2]).astype(float)
        assert np.abs(seen.astype(float) - expected_window).mean() < 0.5
    with pytest.raises(ValueError, match="needs the camera's fx"):
        perception.Predict(rgb, view=view)
    exact = DmpPerception.FromCheckpoint(out)
    folded = DmpPerception.FromCheckpoint(out, side_inference="folded")
    for system in (exact, folded):
        w = system.Predict(rgb, view=view, fx=FX)
        np.testing.assert_allclose(w, exact.Predict(rgb, view=view, fx=FX), atol=1e-6)
    assert folded._side_net.inference_only and not exact._side_net.inference_only


def test_demos_without_the_balance_are_named(side_run, tmp_path, capsys):
    paths, data, _ = side_run
    unlabelled = tmp_path / "data"
    shutil.copytree(data, unlabelled)
    demo_file = unlabelled / "train" / "sim_00003" / "demo.json"
    demo = json.loads(demo_file.read_text())
    del demo["meta"]["neighbour_balance"]
    demo_file.write_text(json.dumps(demo))
    with pytest.raises(ValueError, match=r"sim_00003: meta has no 'neighbour_balance'"):
        train_side_main(_args(paths, unlabelled, tmp_path / "out"))
    one_sided = tmp_path / "one_sided"
    arch = model_config("resnet18_dmp", n_kernels=6, input_size=32)
    save_test_checkpoint(one_sided, build_model(arch), arch)
    argv = ["train-side", "--paths", str(one_sided), "--data", str(data)]
    assert cli.main(argv + ["--out", str(tmp_path / "out2"), "--no-progress"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"rgb2dmp train-side: error: --paths {one_sided}: not a two-sided (view-conditioned) "
        "checkpoint"
    ]


def test_a_side_run_never_replaces_a_checkpoint_or_keeps_a_diverged_epoch(
    side_run, tmp_path, monkeypatch, capsys
):
    paths, data, _ = side_run
    before = (paths / "model.safetensors").read_bytes()
    argv = ["train-side", "--paths", str(paths), "--data", str(data), "--no-progress"]
    assert cli.main(argv + ["--out", str(paths)]) == 2  # the path network's own folder
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and f"--out {paths} holds model.safetensors, config.json" in err[0]
    assert (paths / "model.safetensors").read_bytes() == before

    evaluate = train_side._evaluate
    calls = []

    def diverging(net, dev, class_weight):  # the second epoch's dev loss is not finite
        calls.append(1)
        record = evaluate(net, dev, class_weight)
        return dict(record, dev_loss=float("nan")) if len(calls) == 2 else record

    monkeypatch.setattr(train_side, "_evaluate", diverging)
    out = tmp_path / "diverged"
    args = _args(paths, data, out, epochs=2)
    assert train_side_main(args) == 1
    assert "diverged at epoch 2: dev_loss nan" in capsys.readouterr().err
    config = json.loads((out / "config.json").read_text())
    assert config["epoch"] == 0
    assert json.loads((out / "last" / "state.json").read_text())["epoch"] == 0
    assert len((out / "losses.csv").read_text().splitlines()) == 3
