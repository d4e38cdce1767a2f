"""Checkpoints are tamper-evident: their weights' SHA-256 in config.json, checked by every load
(path, segmenter, side and grasp checkpoints), by `copy-checkpoint` before it copies (every part
kept) and by `train --init-from`; a checkpoint of the other task refused by name by `episodes`;
every shipped checkpoint verified."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
import torch
from conftest import CHECKPOINTS
from helpers import PROVENANCE, refused_line, untrained_checkpoint
from safetensors.torch import load

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.diagrams.grasp.checkpoint import SEGMENTER_FOLDER, load_grasp_checkpoint
from rgb2dmp.learned.checkpoint import (
    CONFIG_FILE,
    MODEL_FILE,
    SUMS_KEY,
    load_checkpoint,
    read_config_json,
)
from rgb2dmp.learned.segmenter import unet_segmenter
from rgb2dmp.learned.segmenter_checkpoint import load_segmenter, save_segmenter
from rgb2dmp.learned.side_checkpoint import (
    is_side_checkpoint,
    load_side_checkpoint,
    save_side_checkpoint,
)
from rgb2dmp.learned.side_net import NeighbourSideNet
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.samples import write_sample


def _segmenter(folder):
    torch.manual_seed(0)
    net = unet_segmenter(stem=4, widths=(4, 8, 8, 8))
    return save_segmenter(folder, net, (48, 64), dict(PROVENANCE))


def _side(folder):
    """A side checkpoint beside an untrained two-sided path checkpoint in ``paths``."""
    paths = untrained_checkpoint(folder.parent / "paths", n_view_features=3)
    torch.manual_seed(0)
    provenance = {"paths_checkpoint": str(paths), "min_probability": 0.5, "data": []}
    return save_side_checkpoint(folder, NeighbourSideNet(width=4), provenance)


def _grasp(folder):
    """A grasp checkpoint: an untrained 4-channel, 3-DoF network with a segmenter inside."""
    untrained_checkpoint(folder, n_dofs=3, in_channels=4)
    _segmenter(folder / SEGMENTER_FOLDER)
    return folder


MAKERS = {"path": untrained_checkpoint, "segmenter": _segmenter, "side": _side}
LOADERS = {"path": load_checkpoint, "segmenter": load_segmenter, "side": load_side_checkpoint}


def _nudge_a_weight(folder):
    """Flips the lowest mantissa bit of the first value of a float32 tensor (one whose first
    value is not 0) in the folder's model.safetensors, in place (bit rot): the file still
    parses, the weight stays finite and changes by about 1e-7 of itself."""
    path = folder / MODEL_FILE
    data = bytearray(path.read_bytes())
    before = load(bytes(data))
    header_size = int.from_bytes(data[:8], "little")
    header = json.loads(data[8 : 8 + header_size])
    name = next(
        k
        for k, v in header.items()
        if k != "__metadata__" and v["dtype"] == "F32" and before[k].flatten()[0] != 0
    )
    data[8 + header_size + header[name]["data_offsets"][0]] ^= 0x01  # little-endian: low byte
    path.write_bytes(bytes(data))
    after = load(path.read_bytes())
    assert torch.isfinite(after[name]).all() and not torch.equal(after[name], before[name])


@pytest.mark.parametrize("kind", sorted(MAKERS))
def test_a_weight_changed_on_disk_is_refused_naming_its_file(kind, tmp_path):
    folder = MAKERS[kind](tmp_path / kind)
    LOADERS[kind](folder)
    _nudge_a_weight(folder)
    with pytest.raises(InputError, match="changed after it was written") as info:
        LOADERS[kind](folder)
    assert f"{folder / MODEL_FILE} changed" in str(info.value)
    assert "\n" not in str(info.value)


def test_a_side_checkpoints_path_network_changed_on_disk_is_refused_naming_its_file(tmp_path):
    side = _side(tmp_path / "side")
    _nudge_a_weight(tmp_path / "paths")
    with pytest.raises(InputError, match=f"{side / '..' / 'paths' / MODEL_FILE} changed after"):
        load_side_checkpoint(side)


def test_a_checkpoint_without_sums_is_refused_until_sum_checkpoint_records_them(tmp_path, capsys):
    folder = untrained_checkpoint(tmp_path / "old")
    config = read_config_json(folder)
    del config[SUMS_KEY]
    (folder / CONFIG_FILE).write_text(json.dumps(config))
    with pytest.raises(InputError, match="records no SHA-256") as info:
        load_checkpoint(folder)
    assert f"rgb2dmp sum-checkpoint {folder}" in str(info.value)
    assert cli.main(["sum-checkpoint", str(folder)]) == 0
    digest = hashlib.sha256((folder / MODEL_FILE).read_bytes()).hexdigest()
    assert digest in capsys.readouterr().out
    _, loaded = load_checkpoint(folder)
    assert loaded == dict(config, **{SUMS_KEY: {MODEL_FILE: digest}})
    line = refused_line(capsys, ["sum-checkpoint", str(folder)])
    assert f"{folder} records sums already" in line and "never replaced" in line
    line = refused_line(capsys, ["sum-checkpoint", str(tmp_path)])
    assert f"checkpoint {tmp_path} has no config.json" in line


def test_copy_checkpoint_refuses_a_source_whose_weights_changed(tmp_path, capsys):
    source = untrained_checkpoint(tmp_path / "source")
    _nudge_a_weight(source)
    line = refused_line(capsys, ["copy-checkpoint", str(source), str(tmp_path / "copy")])
    assert f"{source / MODEL_FILE} changed after it was written" in line
    assert not (tmp_path / "copy").exists()
    grasp = _grasp(tmp_path / "grasp")
    _nudge_a_weight(grasp / SEGMENTER_FOLDER)
    line = refused_line(capsys, ["copy-checkpoint", str(grasp), str(tmp_path / "grasp_copy")])
    assert f"{grasp / SEGMENTER_FOLDER / MODEL_FILE} changed after" in line
    assert not (tmp_path / "grasp_copy").exists()  # nothing copied before the parts verify


def test_a_copy_of_a_grasp_checkpoint_keeps_its_segmenter_and_loads(tmp_path, capsys):
    source, copy = _grasp(tmp_path / "grasp"), tmp_path / "shipped"
    assert cli.main(["copy-checkpoint", str(source), str(copy)]) == 0
    assert "largest weight change" in capsys.readouterr().out
    policy = load_grasp_checkpoint(copy)
    for folder in (copy, copy / SEGMENTER_FOLDER):
        config = read_config_json(folder)
        assert config["storage_dtype"] == "float16"
        digest = hashlib.sha256((folder / MODEL_FILE).read_bytes()).hexdigest()
        assert config[SUMS_KEY] == {MODEL_FILE: digest}  # the copy's own, written fresh
    original = load_segmenter(source / SEGMENTER_FOLDER)[0]
    rgb = np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8)
    assert (policy.segmenter.predict(rgb) == original.predict(rgb)).mean() > 0.99


def test_init_from_refuses_a_checkpoint_whose_weights_changed(tmp_path, capsys):
    rng = np.random.default_rng(0)
    for split, n in (("train", 2), ("dev", 1)):
        for i in range(n):
            image = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
            path = np.stack([np.linspace(100, 400, 100), np.linspace(100, 300, 100)], axis=1)
            write_sample(tmp_path / "data" / split / f"s{i}", image, path)
    init = untrained_checkpoint(tmp_path / "init")
    _nudge_a_weight(init)
    out = tmp_path / "run"
    argv = ["train", "--model", "resnet18_dmp", "--data", str(tmp_path / "data")]
    argv += ["--out", str(out), "--epochs", "1", "--input-size", "32", "--n-kernels", "6"]
    line = refused_line(capsys, argv + ["--init-from", str(init), "--no-progress"])
    assert f"--init-from {init}: " in line and f"{init / MODEL_FILE} changed after" in line
    assert not (out / MODEL_FILE).exists()


def _episodes(task, policy, seeds):
    return ["episodes", "--task", task, "--policy", str(policy), "--seeds", seeds]


def test_a_grasp_checkpoint_for_the_unveil_task_is_refused_in_one_line(tmp_path, capsys):
    grasp = _grasp(tmp_path / "grasp")
    line = refused_line(capsys, _episodes("unveil", grasp, "7000:7001"))
    assert f"--policy {grasp} is a grasp path checkpoint (n_dofs 3, in_channels 4)" in line
    assert "--task grasp" in line


def test_a_checkpoint_of_the_unveil_task_for_the_grasp_task_is_refused_in_one_line(
    tmp_path, capsys
):
    path, side = untrained_checkpoint(tmp_path / "path"), _side(tmp_path / "side")
    line = refused_line(capsys, _episodes("grasp", path, "130300:130301"))
    assert f"--policy {path} is an unveil path checkpoint (n_dofs 2, in_channels 3)" in line
    assert "--task unveil" in line
    line = refused_line(capsys, _episodes("grasp", side, "130300:130301"))
    assert f"--policy {side} is a side checkpoint" in line and "--task unveil" in line
    segmenter = _segmenter(tmp_path / "segmenter")
    for task, seeds in (("grasp", "130300:130301"), ("unveil", "7000:7001")):
        line = refused_line(capsys, _episodes(task, segmenter, seeds))
        assert f"--policy {segmenter} is a segmenter checkpoint" in line


def test_a_checkpoint_of_a_sample_kind_no_task_reads_is_refused_in_one_line(tmp_path, capsys):
    """x, y and yaw from an RGB image alone: a grasp network reads 4 channels."""
    rgb_yaw = untrained_checkpoint(tmp_path / "rgb_yaw", n_dofs=3)
    expected = f"--policy {rgb_yaw}: a network of n_dofs 3 and in_channels 3, which no task runs"
    for task, seeds in (("grasp", "130300:130301"), ("unveil", "7000:7001")):
        assert expected in refused_line(capsys, _episodes(task, rgb_yaw, seeds))


def test_an_unveil_checkpoint_whose_weights_changed_is_refused_before_any_worker(tmp_path, capsys):
    """A worker process that cannot load its policy would be started again and again."""
    folder = untrained_checkpoint(tmp_path / "path")
    _nudge_a_weight(folder)
    argv = _episodes("unveil", folder, "7000:7002") + ["--workers", "2"]
    assert f"{folder / MODEL_FILE} changed after it was written" in refused_line(capsys, argv)


SHIPPED = sorted(p.parent for p in CHECKPOINTS.glob("*/" + CONFIG_FILE))


def test_every_shipped_checkpoint_loads_with_its_sums_verified():
    assert len(SHIPPED) == 12
    parts = SHIPPED + [p.parent for p in CHECKPOINTS.glob(f"*/{SEGMENTER_FOLDER}/{CONFIG_FILE}")]
    assert len(parts) == 15
    for part in parts:
        recorded = read_config_json(part)[SUMS_KEY]
        actual = hashlib.sha256((part / MODEL_FILE).read_bytes()).hexdigest()
        assert recorded == {MODEL_FILE: actual}, part
    for folder in SHIPPED:
        if (folder / SEGMENTER_FOLDER).is_dir():
            load_grasp_checkpoint(folder)
        elif is_side_checkpoint(folder):
            _, config, _, path_config = load_side_checkpoint(folder)
            assert config["paths_model_sha256"] == path_config[SUMS_KEY][MODEL_FILE]
        else:
            load_checkpoint(folder)
