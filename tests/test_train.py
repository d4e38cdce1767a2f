"""Training, checkpoints and evaluation on a tiny synthetic dataset (fast: 32 px inputs)."""

import argparse
import dataclasses
import json
import math
import shlex
import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch
from conftest import CHECKPOINTS
from helpers import untrained_checkpoint
from safetensors.torch import load_file, save_file
from torch.nn import functional as F  # noqa: N812 (torch's convention)

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.learned import train as train_command
from rgb2dmp.learned import train_loop, train_side
from rgb2dmp.learned.checkpoint import (
    MODEL_FILE,
    build_model,
    load_checkpoint,
    load_config,
    model_config,
    save_checkpoint,
    write_checkpoint_files,
)
from rgb2dmp.learned.config_flags import command_line, config_from_args
from rgb2dmp.learned.dataset import DemoDataset
from rgb2dmp.learned.dmp_torch import DmpDecoder
from rgb2dmp.learned.evaluate import evaluate_checkpoint, format_table
from rgb2dmp.learned.losses import dmp_loss, training_loss
from rgb2dmp.learned.train_config import TrainConfig
from rgb2dmp.learned.train_loop import train
from rgb2dmp.learned.weight_average import AVERAGE_FILE, WeightAverage
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import dataset_hash
from rgb2dmp.system.sample_stats import bootstrap_mean_ci
from rgb2dmp.system.samples import write_sample

H, W = 480, 640


def _sample(rng):
    """An image with a red disc and a path that starts at the disc and sweeps sideways."""
    cx, cy = rng.uniform(200, 440), rng.uniform(120, 300)
    image = np.full((H, W, 3), 235, np.uint8)
    yy, xx = np.mgrid[0:H, 0:W]
    image[(xx - cx) ** 2 + (yy - cy) ** 2 < 60**2] = (200, 30, 30)
    s = np.linspace(0, 1, 100)
    path = np.stack([cx + 120 * s, cy + 80 * np.sin(np.pi * s)], axis=1)
    return image, path


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("synthetic")
    rng = np.random.default_rng(0)
    for split, n in (("train", 6), ("dev", 2)):
        for i in range(n):
            image, path = _sample(rng)
            write_sample(root / split / f"single_{i:04d}", image, path, n_kernels=8)
    return root


def _config(data, out, **kwargs):
    base = dict(
        model="resnet18_dmp",
        data=str(data),
        out=str(out),
        epochs=3,
        batch_size=6,
        lr=3e-3,
        lr_halve_every=2,
        input_size=32,
        copies=3,
        dev_copies=1,
        progress=False,
    )
    base.update(kwargs)
    return TrainConfig(**base)


@pytest.fixture(scope="module")
def trained(data, tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    summary = train(_config(data, out), command="test")
    return out, summary


def test_tiny_training_lowers_the_loss_and_writes_its_files(trained):
    out, summary = trained
    history = summary["history"]
    assert len(history) == 3
    assert history[-1]["train_loss"] < history[0]["train_loss"]
    assert [r["lr"] for r in history] == [3e-3, 3e-3, 1.5e-3]
    for name in ("model.safetensors", "config.json", "losses.csv", "losses.png"):
        assert (out / name).is_file()
    for name in ("model.safetensors", "config.json", "optimizer.safetensors", "state.json"):
        assert (out / "last" / name).is_file()
    rows = (out / "losses.csv").read_text().splitlines()
    assert rows[0].startswith("epoch,lr,train_loss,dev_loss") and len(rows) == 4


def test_best_checkpoint_round_trips(trained, data):
    out, summary = trained
    model, config = load_checkpoint(out)
    assert config["epoch"] == summary["best_epoch"]
    assert config["best_dev_loss"] == pytest.approx(summary["best_dev_loss"])
    assert config["command"] == "test" and len(config["data_hash"]) == 64
    x = torch.randint(0, 256, (2, 3, 32, 32), dtype=torch.uint8)
    save_checkpoint(out / "copy", model, config)
    again, _ = load_checkpoint(out / "copy")
    with torch.no_grad():
        torch.testing.assert_close(again(x), model(x), rtol=0, atol=0)
    half = save_checkpoint(out / "half", model, config, storage_dtype="float16")
    small, _ = load_checkpoint(half)
    with torch.no_grad():
        torch.testing.assert_close(small(x), model(x), atol=2e-3, rtol=1e-2)


def test_resume_continues_exactly(data, trained, tmp_path):
    _, summary = trained
    out = tmp_path / "resumed"
    train(_config(data, out, epochs=1), command="test")
    resumed = train(_config(data, out, epochs=2), command="test")
    assert len(resumed["history"]) == 2
    for a, b in zip(resumed["history"], summary["history"][:2], strict=True):
        assert a["train_loss"] == pytest.approx(b["train_loss"], rel=1e-4)
    with pytest.raises(ValueError, match="other settings"):
        train(_config(data, out, epochs=5, copies=2), command="test")


def test_weight_average_is_the_mean_and_measures_batchnorm_afresh():
    torch.manual_seed(0)
    a = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.BatchNorm1d(4))
    b = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.BatchNorm1d(4))
    average = WeightAverage(a)
    average.update(a)
    average.update(b)
    means = average.model.parameters()
    for mean, pa, pb in zip(means, a.parameters(), b.parameters(), strict=True):
        torch.testing.assert_close(mean, (pa + pb) / 2)
    x = torch.randn(2, 16, 3)
    average.recalibrate_batchnorm(x, lambda m, batch: m(batch))
    hidden = average.model[0](x.reshape(-1, 3))
    bn = average.model[1]
    torch.testing.assert_close(bn.running_mean, hidden.mean(0).detach())
    assert bn.momentum == 0.1 and not average.model.training


@pytest.mark.slow
def test_an_averaging_run_keeps_the_average_and_resumes_it(data, tmp_path):
    out = tmp_path / "average"
    train(_config(data, out, epochs=2, average_from=2), command="test")
    w2 = load_checkpoint(out / "last")[0].state_dict()
    summary = train(_config(data, out, epochs=3, average_from=2), command="test")
    assert [r["averaged_epochs"] for r in summary["history"]] == [0, 1, 2]
    w3 = load_checkpoint(out / "last")[0].state_dict()
    mean = load_file(str(out / "last" / AVERAGE_FILE))
    name = "backbone.fc.weight"
    torch.testing.assert_close(mean[name], (w2[name] + w3[name]) / 2)
    assert "bn1.running_mean" in " ".join(mean)  # BatchNorm statistics travel with it
    straight = train(_config(data, tmp_path / "straight", average_from=2), command="test")
    for a, b in zip(summary["history"], straight["history"], strict=True):
        assert a["dev_loss"] == pytest.approx(b["dev_loss"], rel=1e-4)
    _, config = load_checkpoint(out)
    assert config["averaged_epochs"] == summary["history"][config["epoch"]]["averaged_epochs"]
    with pytest.raises(ValueError, match="other settings"):
        train(_config(data, out, epochs=4, average_from=3), command="test")
    with pytest.raises(ValueError, match="average_from"):
        _config(data, out, average_from=0)


@pytest.mark.slow
def test_a_bfloat16_run_lowers_the_loss_and_saves_a_float32_model(data, tmp_path):
    summary = train(_config(data, tmp_path / "bf16", bfloat16=True), command="test")
    history = summary["history"]
    assert history[-1]["train_loss"] < history[0]["train_loss"]
    model, config = load_checkpoint(tmp_path / "bf16")
    assert config["train_config"]["bfloat16"] is True
    assert not model.bfloat16_trunk  # a loaded checkpoint evaluates in float32
    assert all(p.dtype == torch.float32 for p in model.parameters())


def test_copy_checkpoint_stores_float16_and_keeps_the_run_files(trained, tmp_path, capsys):
    out, _ = trained
    copy = tmp_path / "shipped"
    assert cli.main(["copy-checkpoint", str(out), str(copy)]) == 0
    assert "largest weight change" in capsys.readouterr().out
    model, config = load_checkpoint(copy)
    original, _ = load_checkpoint(out)
    assert config["storage_dtype"] == "float16" and config["command"] == "test"
    assert config["shipped_from"].startswith(str(out))
    assert (copy / "losses.csv").read_text() == (out / "losses.csv").read_text()
    assert (copy / "model.safetensors").stat().st_size < 0.6 * (out / MODEL_FILE).stat().st_size
    x = torch.randint(0, 256, (2, 3, 32, 32), dtype=torch.uint8)
    with torch.no_grad():
        torch.testing.assert_close(model(x), original(x), atol=2e-3, rtol=1e-2)
    assert cli.main(["copy-checkpoint", str(out), str(copy)]) == 2
    assert "already holds a checkpoint" in capsys.readouterr().err
    assert cli.main(["copy-checkpoint", str(tmp_path / "missing"), str(tmp_path / "x")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_train_and_evaluate_commands(data, tmp_path, capsys):
    out = tmp_path / "vimednet"
    argv = ["train", "--model", "vimednet", "--data", str(data), "--out", str(out)]
    argv += ["--epochs", "1", "--copies", "1", "--dev-copies", "0", "--input-size", "240"]
    assert cli.main(argv + ["--batch-size", "3", "--no-progress"]) == 0
    _, config = load_checkpoint(out)
    assert config["architecture"] == "vimednet" and config["grayscale"]
    assert config["command"].startswith("rgb2dmp train --model vimednet")
    capsys.readouterr()
    argv = ["evaluate", "--checkpoint", str(out), "--data", str(data)]
    (data / "test").mkdir()  # a split folder without samples, as generate-demos leaves it
    try:
        assert cli.main(argv + ["--json"]) == 0
    finally:
        (data / "test").rmdir()
    text = capsys.readouterr().out
    result = json.loads(text.strip().splitlines()[-1])
    assert "skipped" in text and result["skipped"] == ["test"]
    assert result["splits"]["train"]["n"] == 6 and result["splits"]["dev"]["n"] == 2
    assert result["splits"]["dev"]["rmse_mean_px"] > 0


def test_several_data_folders_are_pooled_and_the_flip_is_a_flag(data, tmp_path):
    other = tmp_path / "other"
    shutil.copytree(data, other)
    out = tmp_path / "pooled"
    argv = ["train", "--model", "vimednet", "--data", str(data), str(other), "--out", str(out)]
    argv += ["--epochs", "1", "--copies", "1", "--dev-copies", "0", "--input-size", "240"]
    assert cli.main(argv + ["--batch-size", "4", "--flip-p", "0", "--no-progress"]) == 0
    _, config = load_checkpoint(out)
    assert config["train_config"]["data"] == [str(data), str(other)]
    assert config["train_config"]["flip_p"] == 0.0
    assert f"--data {data} {other}" in config["command"] and "--flip-p 0.0" in config["command"]
    assert config["data_hash"] == dataset_hash([data, other], ["train", "dev"])
    assert dataset_hash([data], "train") == dataset_hash(data, "train")
    assert dataset_hash([data, other], "train") != dataset_hash(data, "train")
    pooled = DemoDataset([data, other], "train", input_size=32)
    assert pooled.n_samples == 2 * DemoDataset(data, "train", input_size=32).n_samples
    with pytest.raises(InputError, match="flip_p"):
        _config(data, tmp_path / "bad", flip_p=1.5)
    with pytest.raises(ValueError, match="no samples in .*nothing/dev"):
        (tmp_path / "nothing" / "dev").mkdir(parents=True)
        DemoDataset([tmp_path / "nothing"], "dev")


def test_a_run_without_the_flip_changes_its_settings(data, tmp_path):
    out = tmp_path / "flip"
    train(_config(data, out, epochs=1), command="test")
    with pytest.raises(ValueError, match="other settings.*flip_p"):
        train(_config(data, out, epochs=2, flip_p=0.0), command="test")


def test_a_run_can_start_from_a_checkpoint(data, trained, tmp_path):
    out, _ = trained
    start, _ = load_checkpoint(out)
    # A learning rate too small to move a float32 weight: the run ends where it started.
    train(_config(data, tmp_path / "fine", epochs=1, lr=1e-30, init_from=str(out)), "test")
    tuned, config = load_checkpoint(tmp_path / "fine")
    assert config["init_from"] == str(out) and config["init_from_command"] == "test"
    for (name, a), b in zip(start.state_dict().items(), tuned.state_dict().values(), strict=True):
        if a.is_floating_point() and "running" not in name:
            assert torch.equal(a, b), name
    with pytest.raises(ValueError, match="architecture is 'resnet18_dmp', expected 'vimednet'"):
        train(_config(data, tmp_path / "v", model="vimednet", input_size=240, init_from=str(out)))
    with pytest.raises(ValueError, match="n_kernels is 10, expected 6"):
        train(_config(data, tmp_path / "k", n_kernels=6, init_from=str(out)))
    # Another input side keeps the weights (they do not depend on it) and records both sides.
    train(_config(data, tmp_path / "r", epochs=1, lr=1e-30, input_size=48, init_from=str(out)))
    larger, config = load_checkpoint(tmp_path / "r")
    assert config["input_size"] == 48 and config["init_from_input_size"] == 32
    for name, a in start.state_dict().items():
        if a.is_floating_point() and "running" not in name:
            # lr 1e-30 moves a weight of 0 by about 1e-30 and nothing else.
            assert torch.allclose(a, larger.state_dict()[name], rtol=0, atol=1e-25), name


def test_evaluate_augmented_copies_and_overlays(trained, data, tmp_path):
    out, _ = trained
    result = evaluate_checkpoint(
        out, data, ["dev"], augment_copies=3, seed=1, overlays=tmp_path / "ov", log=lambda _: None
    )
    dev = result["splits"]["dev"]
    assert dev["n"] == 6 and dev["raw"]["n"] == 2
    assert sorted(p.name for p in (tmp_path / "ov" / "dev").iterdir()) == [
        "single_0000.png",
        "single_0001.png",
    ]
    # Each sample's figure is the mean over its 3 copies, the largest first.
    samples = dev["samples"]
    assert sorted(row["name"] for row in samples) == ["dev/single_0000", "dev/single_0001"]
    assert samples[0]["rmse_px"] >= samples[1]["rmse_px"]
    assert np.mean([row["rmse_px"] for row in samples]) == pytest.approx(dev["rmse_mean_px"])
    assert np.mean([row["raw_rmse_px"] for row in samples]) == pytest.approx(
        dev["raw"]["rmse_mean_px"]
    )
    # The mean's interval resamples the samples (their means over the copies, in name order),
    # seeded.
    by_name = sorted(samples, key=lambda row: row["name"])
    low, high = dev["rmse_mean_ci95_px"]
    assert (low, high) == bootstrap_mean_ci([row["rmse_px"] for row in by_name], seed=1)
    assert low <= dev["rmse_mean_px"] <= high and low < high
    assert dev["raw"]["rmse_mean_ci95_px"] == list(
        bootstrap_mean_ci([row["raw_rmse_px"] for row in by_name], seed=1)
    )
    table = format_table(result, worst=1)
    assert f"[{low:.1f}, {high:.1f}]" in table
    assert "the 1 largest RMSE" in table and samples[0]["name"] in table
    assert samples[1]["name"] not in table
    again = evaluate_checkpoint(out, data, ["dev"], augment_copies=3, seed=1, log=lambda _: None)
    assert again["splits"]["dev"] == dev
    folded = evaluate_checkpoint(
        out, data, ["dev"], augment_copies=3, seed=1, inference="folded", log=lambda _: None
    )
    assert folded["inference"] == "folded"
    assert folded["splits"]["dev"]["rmse_mean_px"] == pytest.approx(dev["rmse_mean_px"], abs=0.01)
    # These demos carry no demonstrator record: the first-try subset cannot be told.
    with pytest.raises(ValueError, match="dev/single_0000.*meta.tries"):
        evaluate_checkpoint(out, data, ["dev"], first_try_only=True, log=lambda _: None)


# --- checkpoints that must not load -------------------------------------------------------


@pytest.fixture()
def tiny_checkpoint(tmp_path):
    return untrained_checkpoint(tmp_path / "ckpt")


def test_missing_folder_and_files(tiny_checkpoint, tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_checkpoint(tmp_path / "nowhere")
    (tiny_checkpoint / MODEL_FILE).unlink()
    with pytest.raises(ValueError, match="has no model.safetensors"):
        load_checkpoint(tiny_checkpoint)


def test_corrupt_safetensors(tiny_checkpoint):
    path = tiny_checkpoint / MODEL_FILE
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(ValueError, match="not a readable safetensors"):
        load_checkpoint(tiny_checkpoint)


def test_corrupt_or_incomplete_config(tiny_checkpoint):
    path = tiny_checkpoint / "config.json"
    config = json.loads(path.read_text())
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_checkpoint(tiny_checkpoint)
    path.write_text(json.dumps({k: v for k, v in config.items() if k != "input_size"}))
    with pytest.raises(ValueError, match="missing keys"):
        load_checkpoint(tiny_checkpoint)
    path.write_text(json.dumps(dict(config, architecture="resnet50")))
    with pytest.raises(ValueError, match="architecture"):
        load_checkpoint(tiny_checkpoint)


def test_config_that_does_not_match_the_tensors(tiny_checkpoint):
    path = tiny_checkpoint / "config.json"
    config = json.loads(path.read_text())
    path.write_text(json.dumps(dict(config, n_kernels=10)))
    with pytest.raises(ValueError, match=r"shape \(12, 512\).*needs \(20, 512\)"):
        load_checkpoint(tiny_checkpoint)
    path.write_text(json.dumps(dict(config, storage_dtype="float16")))
    with pytest.raises(ValueError, match="config says float16"):
        load_checkpoint(tiny_checkpoint)


def test_missing_or_wrong_tensors(tiny_checkpoint):
    path = tiny_checkpoint / MODEL_FILE
    tensors = load_file(str(path))
    del tensors["backbone.fc.bias"]
    write_checkpoint_files(tiny_checkpoint, tensors, load_config(tiny_checkpoint), overwrite=True)
    with pytest.raises(ValueError, match=r"missing tensors \['backbone.fc.bias'\]"):
        load_checkpoint(tiny_checkpoint)


def test_expectations_of_the_caller(tiny_checkpoint):
    load_checkpoint(tiny_checkpoint, expect={"in_channels": 3, "n_kernels": 6})
    with pytest.raises(ValueError, match="in_channels is 3, expected 4"):
        load_checkpoint(tiny_checkpoint, expect={"in_channels": 4})


def test_a_view_conditioned_run_starts_from_an_image_only_checkpoint(trained, tmp_path):
    root = tmp_path / "views"
    rng = np.random.default_rng(1)
    for split, n in (("train", 4), ("dev", 2)):
        for i in range(n):
            image, path = _sample(rng)
            X_WC = np.eye(4)
            X_WC[:3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
            X_WC[:3, 3] = [-0.75, rng.uniform(-0.1, 0.1), 1.0]
            meta = {
                "camera": {
                    "fx": 615.0,
                    "fy": 615.0,
                    "cx": 319.5,
                    "cy": 239.5,
                    "X_WC": X_WC.tolist(),
                },
                "task_plane": {"p_WP": [-0.05, 0.0, 1.0], "n_W": [-1.0, 0.0, 0.0]},
            }
            write_sample(root / split / f"single_{i:04d}", image, path, n_kernels=8, meta=meta)
    out, _ = trained
    start, _ = load_checkpoint(out)
    train(_config(root, tmp_path / "v", epochs=1, lr=1e-30, view_features=True, init_from=str(out)))
    tuned, config = load_checkpoint(tmp_path / "v")
    assert config["model_kwargs"]["n_view_features"] == 3 and config["init_from"] == str(out)
    for name, a in start.state_dict().items():
        if a.is_floating_point() and "running" not in name:
            assert torch.allclose(a, tuned.state_dict()[name], rtol=0, atol=1e-25), name
    # The image-only head is the right path; the left path starts as its mirror.
    image_only, _ = load_checkpoint(out)
    state = {k: v for k, v in tuned.state_dict().items() if not k.startswith("view_head.")}
    image_only.load_state_dict(state)
    x = torch.randint(0, 256, (2, 3, 32, 32), dtype=torch.uint8)
    with torch.no_grad():
        right, left, _ = tuned.forward_sides(x, torch.rand(2, 3))
        torch.testing.assert_close(right, image_only(x), rtol=0, atol=1e-6)
        assert not torch.allclose(left[:, 0], right[:, 0])
        torch.testing.assert_close(left[:, 1], right[:, 1], rtol=0, atol=1e-6)
    result = evaluate_checkpoint(tmp_path / "v", root, splits=["dev"], log=lambda *_: None)
    assert np.isfinite(result["splits"]["dev"]["rmse_mean_px"])
    # A conditioned checkpoint starts an image-only run with its backbone and right path.
    train(_config(root, tmp_path / "i", epochs=1, lr=1e-30, init_from=str(tmp_path / "v")))
    back, config = load_checkpoint(tmp_path / "i")
    assert "n_view_features" not in config["model_kwargs"] and back.view_head is None
    conditioned = tuned.state_dict()
    for name, a in back.state_dict().items():
        if a.is_floating_point() and "running" not in name:  # lr 1e-30: only BN stats move
            assert torch.allclose(a, conditioned[name], rtol=0, atol=1e-25), name
    # Data without poses fail by name.
    (root / "dev" / "single_0000" / "demo.json").write_text(
        (root / "dev" / "single_0000" / "demo.json").read_text().replace('"camera"', '"cam"')
    )
    with pytest.raises(ValueError, match="single_0000: view features need meta.camera"):
        train(_config(root, tmp_path / "w", epochs=1, view_features=True))


def test_a_two_sided_network_learns_the_path_of_the_demos_own_side():
    torch.manual_seed(0)
    model = build_model(model_config("resnet18_dmp", n_kernels=6, input_size=32, n_view_features=3))
    decoder = DmpDecoder(6, 20)
    s = torch.linspace(0, 1, 20)
    to_right = torch.stack([0.4 + 0.2 * s, 0.5 - 0.1 * s])  # ends right of its start
    to_left = torch.stack([0.4 - 0.2 * s, 0.5 - 0.1 * s])
    batch = {
        "image": torch.randint(0, 256, (2, 3, 32, 32), dtype=torch.uint8),
        "path": torch.stack([to_right, to_left]),
        "view": torch.tensor([[0.5, 0.5, 0.7], [0.6, 0.5, 0.7]]),
    }
    loss = training_loss(model.train(), batch, decoder, "cpu")
    torch.manual_seed(0)  # the same network again (the call above updated its batch norms)
    model = build_model(model_config("resnet18_dmp", n_kernels=6, input_size=32, n_view_features=3))
    right, left, logit = model.train().forward_sides(batch["image"], batch["view"])
    own = torch.stack([right[0], left[1]])
    expected = dmp_loss(own, batch["path"], decoder) + F.binary_cross_entropy_with_logits(
        logit, torch.tensor([0.0, 1.0])
    )
    torch.testing.assert_close(loss, expected)


def test_weight_average_load_names_what_is_wrong(tmp_path):
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.BatchNorm1d(4))
    average = WeightAverage(net)
    average.update(net)
    average.save(tmp_path)
    restored = WeightAverage(torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.BatchNorm1d(4)))
    restored.load(tmp_path)
    assert restored.count == 1
    torch.testing.assert_close(restored.model[0].weight, net[0].weight)
    with pytest.raises(ValueError, match=r"0\.weight has shape \(4, 3\), the network needs \(5, 3"):
        WeightAverage(torch.nn.Sequential(torch.nn.Linear(3, 5), torch.nn.BatchNorm1d(5))).load(
            tmp_path
        )
    with pytest.raises(ValueError, match=r"missing tensors \['2\.bias', '2\.weight'\]"):
        WeightAverage(net.append(torch.nn.Linear(4, 1))).load(tmp_path)
    path = tmp_path / AVERAGE_FILE
    save_file({k: v.contiguous() for k, v in average.model.state_dict().items()}, str(path))
    with pytest.raises(ValueError, match="no valid epoch count"):
        restored.load(tmp_path)
    path.write_bytes(b"not a safetensors file")
    with pytest.raises(ValueError, match="not a readable safetensors file"):
        restored.load(tmp_path)
    with pytest.raises(ValueError, match="is missing"):
        restored.load(tmp_path / "elsewhere")


@pytest.mark.slow
def test_training_and_evaluation_need_no_drake(data, tmp_path):
    """`rgb2dmp train` and `evaluate` run where Drake is not installed (a GPU machine's image):
    the learning side imports the numpy camera model, not the Drake systems."""
    out = tmp_path / "no_drake"
    train_argv = ["train", "--model", "resnet18_dmp", "--data", str(data), "--out", str(out)]
    train_argv += ["--epochs", "1", "--copies", "1", "--dev-copies", "1", "--input-size", "32"]
    train_argv += ["--batch-size", "6", "--no-progress"]
    evaluate_argv = ["evaluate", "--checkpoint", str(out), "--data", str(data), "--splits", "dev"]
    code = f"""
import sys

class NoDrake:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "pydrake":
            raise ImportError(f"Drake is not installed here ({{name}})")

sys.meta_path.insert(0, NoDrake())
from rgb2dmp.diagrams.commands import cli

assert cli.main({train_argv!r}) == 0
assert cli.main({evaluate_argv!r}) == 0
assert not [m for m in sys.modules if m.startswith("pydrake")]
"""
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=600, check=False
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert (out / "model.safetensors").is_file() and "dev:" in run.stdout


# --- nothing lost: what a run refuses to replace ---------------------------------------------


def _argv(data, out, *extra):
    """The `rgb2dmp train` flags of `_config` (the `trained` run's settings)."""
    argv = ["train", "--model", "resnet18_dmp", "--data", str(data), "--out", str(out)]
    argv += ["--epochs", "3", "--batch-size", "6", "--lr", "3e-3", "--lr-halve-every", "2"]
    argv += ["--input-size", "32", "--copies", "3", "--dev-copies", "1", "--no-progress"]
    return argv + list(extra)


def _files(out):
    return {p: p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def test_a_run_of_other_settings_or_no_resume_is_refused_and_replaces_nothing(
    trained, data, capsys
):
    out, _ = trained
    before = _files(out)
    capsys.readouterr()
    assert cli.main(_argv(data, out, "--input-size", "64", "--epochs", "1")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"rgb2dmp train: error: --out {out} holds a run with other settings (input_size 32 -> "
        "64); resuming needs the same settings, a new run an empty or new folder"
    ]
    assert cli.main(_argv(data, out, "--no-resume")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--out {out} holds model.safetensors" in err[0]
    assert "a new run needs an empty or new folder" in err[0]
    # The same settings resume: the run is done, so nothing is trained or written.
    assert cli.main(_argv(data, out)) == 0
    assert "resuming" in capsys.readouterr().out
    assert _files(out) == before


def test_a_checkpoint_folder_without_resume_state_is_refused(trained, data, tmp_path):
    out, _ = trained
    copy = tmp_path / "shipped_like"
    copy.mkdir()
    for name in ("model.safetensors", "config.json", "losses.csv"):
        shutil.copy(out / name, copy / name)
    before = _files(copy)
    with pytest.raises(InputError, match=f"--out {copy} holds .* but no resume state"):
        train(_config(data, copy, epochs=1, input_size=64), command="test")
    assert _files(copy) == before


def test_a_diverged_epoch_is_never_kept_and_stops_the_run(data, tmp_path, monkeypatch, capsys):
    evaluate = train_loop._evaluate
    calls = []

    def diverging(model, data_, *args, **kwargs):  # the second epoch's dev loss is not finite
        calls.append(1)
        loss, rmse = evaluate(model, data_, *args, **kwargs)
        return (math.nan, rmse) if len(calls) in (3, 4) else (loss, rmse)

    monkeypatch.setattr(train_loop, "_evaluate", diverging)
    out = tmp_path / "diverged"
    argv = _argv(data, out, "--epochs", "3", "--copies", "1")
    assert cli.main(argv) == 1
    err = capsys.readouterr().err
    assert "diverged at epoch 2: dev_loss nan, dev_raw_loss nan" in err
    _, config = load_checkpoint(out)
    assert config["epoch"] == 0 and math.isfinite(config["best_dev_loss"])
    state = json.loads((out / "last" / "state.json").read_text())
    assert state["epoch"] == 0 and state["best_epoch"] == 0
    rows = (out / "losses.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[2].split(",")[3] == "nan"  # the log shows the diverged epoch


def test_the_flags_are_the_config_fields_and_the_command_reproduces_the_run(data, tmp_path):
    parser = argparse.ArgumentParser()
    train_command.add_arguments(parser)
    flags = {a.dest for a in parser._actions} - {"help"}
    assert flags == {f.name for f in dataclasses.fields(TrainConfig)}
    for removed in ("--smooth-l1-beta", "--flip-consistency", "--no-channels-last"):
        with pytest.raises(SystemExit):
            parser.parse_args(_argv(data, tmp_path)[1:] + [removed, "1"])
    argv = _argv(data, tmp_path, "--bfloat16", "--average-from", "2", "--max-minutes", "3")
    args = parser.parse_args(argv[1:])
    cfg = config_from_args(TrainConfig, args)
    assert (cfg.bfloat16, cfg.progress, cfg.resume, cfg.average_from) == (True, False, True, 2)
    command = command_line(TrainConfig, args, "train")
    assert "--no-progress" in command and "--no-resume" not in command
    again = parser.parse_args(command.split()[2:])
    assert config_from_args(TrainConfig, again) == cfg


def test_a_shipped_checkpoint_with_settings_since_removed_starts_a_run(data, tmp_path):
    shipped = CHECKPOINTS / "unveil_real_resnet18"
    train_config = json.loads((shipped / "config.json").read_text())["train_config"]
    assert {"smooth_l1_beta", "channels_last"} <= set(train_config)
    out = tmp_path / "fine"
    train(_config(data, out, epochs=1, copies=1, lr=1e-30, init_from=str(shipped)), "test")
    _, config = load_checkpoint(out)
    assert config["init_from"] == str(shipped) and config["init_from_input_size"] == 128
    assert "smooth_l1_beta" not in config["train_config"]


def test_the_shipped_checkpoints_commands_still_parse(capsys):
    """Each shipped checkpoint's command and the command of the run it started from parse with
    today's flags once ``--smooth-l1-beta 1.0`` (the fixed beta, spelled out by the commands of
    that time) is dropped: every other option of their lineage is kept."""
    modules = {"train": train_command, "train-side": train_side}
    commands = []
    for config_file in sorted(CHECKPOINTS.glob("*/config.json")):
        config = json.loads(config_file.read_text())
        commands += [config[k] for k in ("command", "init_from_command") if config.get(k)]
    assert len(commands) >= 6
    for command in commands:
        argv = shlex.split(command.replace(" --smooth-l1-beta 1.0", ""))
        parser = argparse.ArgumentParser(exit_on_error=False)
        modules[argv[1]].add_arguments(parser)
        parser.parse_args(argv[2:])
