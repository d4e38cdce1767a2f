"""Checkpoint files: atomic writes, the weights' SHA-256 in the config, no silent replacement,
refusals by name."""

from __future__ import annotations

import hashlib
import json
import os
import shutil

import pytest
import torch
from conftest import CHECKPOINTS

from rgb2dmp.learned import checkpoint
from rgb2dmp.learned.checkpoint import (
    CONFIG_FILE,
    MODEL_FILE,
    SUMS_KEY,
    load_checkpoint,
    load_config,
    read_weights,
    write_checkpoint_files,
)
from rgb2dmp.system.errors import InputError


def _files(folder):
    return sorted(p.name for p in folder.iterdir())


def test_files_are_written_under_temporary_names_in_the_folder_and_renamed(tmp_path, monkeypatch):
    renamed = []
    real_replace = os.replace

    def replace(src, dst):
        renamed.append((os.path.dirname(src), os.path.basename(src), os.path.basename(dst)))
        real_replace(src, dst)

    monkeypatch.setattr(checkpoint.os, "replace", replace)
    write_checkpoint_files(tmp_path, {"a": torch.zeros(2)}, {"k": 1})
    assert [(d, dst) for d, _, dst in renamed] == [
        (str(tmp_path), MODEL_FILE),
        (str(tmp_path), CONFIG_FILE),
    ]
    assert all(src.startswith(".") and src.endswith(".tmp") for _, src, _ in renamed)
    assert _files(tmp_path) == [CONFIG_FILE, MODEL_FILE]  # no temporary file left


def _config_value(folder):
    return json.loads((folder / CONFIG_FILE).read_text())["k"]


def test_an_existing_checkpoint_is_replaced_only_when_asked(tmp_path):
    write_checkpoint_files(tmp_path, {"a": torch.zeros(2)}, {"k": 1})
    with pytest.raises(InputError, match=f"{tmp_path} already holds model.safetensors and config"):
        write_checkpoint_files(tmp_path, {"a": torch.ones(2)}, {"k": 2})
    assert _config_value(tmp_path) == 1
    write_checkpoint_files(tmp_path, {"a": torch.ones(2)}, {"k": 2}, overwrite=True)
    assert _config_value(tmp_path) == 2


def test_the_config_records_the_sha256_of_the_weights_it_was_written_with(tmp_path):
    stale = {SUMS_KEY: {MODEL_FILE: "0" * 64}}  # a source's sums, as a copy passes them on
    write_checkpoint_files(tmp_path, {"a": torch.arange(3.0)}, {"k": 1, **stale})
    config = json.loads((tmp_path / CONFIG_FILE).read_text())
    digest = hashlib.sha256((tmp_path / MODEL_FILE).read_bytes()).hexdigest()
    assert config[SUMS_KEY] == {MODEL_FILE: digest}
    assert read_weights(tmp_path, config)["a"].tolist() == [0.0, 1.0, 2.0]


def test_a_failed_write_leaves_the_old_checkpoint_and_no_temporary_file(tmp_path, monkeypatch):
    write_checkpoint_files(tmp_path, {"a": torch.zeros(2)}, {"k": 1})
    before = {name: (tmp_path / name).read_bytes() for name in (MODEL_FILE, CONFIG_FILE)}

    def crash(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(checkpoint.os, "replace", crash)
    with pytest.raises(OSError, match="disk full"):
        write_checkpoint_files(tmp_path, {"a": torch.ones(2)}, {"k": 2}, overwrite=True)
    assert {name: (tmp_path / name).read_bytes() for name in before} == before
    assert _files(tmp_path) == [CONFIG_FILE, MODEL_FILE]


def test_a_side_checkpoint_is_refused_by_name_where_a_path_checkpoint_is_needed():
    side = CHECKPOINTS / "unveil_sim_side_net"
    with pytest.raises(InputError, match="is a side checkpoint") as info:
        load_checkpoint(side)
    message = str(info.value)
    assert f"the side network of {os.path.normpath(CHECKPOINTS / 'unveil_sim_resnet18')}" in message
    assert "missing keys" not in message


def test_an_input_size_other_than_the_trained_one_is_refused(tmp_path):
    folder = tmp_path / "resized"
    shutil.copytree(CHECKPOINTS / "unveil_real_vimednet", folder)
    config = json.loads((folder / CONFIG_FILE).read_text())
    assert config["train_config"]["input_size"] == config["input_size"] == 256
    (folder / CONFIG_FILE).write_text(json.dumps(dict(config, input_size=320)))
    with pytest.raises(InputError, match="input_size 320 is not the size its weights were trained"):
        load_config(folder)
