"""Every shipped checkpoint loads, fits the size budget and names the command that made it."""

from __future__ import annotations

from pathlib import Path

import pytest

from rgb2dmp.learned.checkpoint import CONFIG_FILE, MODEL_FILE, load_checkpoint
from rgb2dmp.learned.side_checkpoint import is_side_checkpoint, load_side_checkpoint

CHECKPOINTS = Path(__file__).resolve().parents[1] / "learned" / "checkpoints"
FOLDERS = sorted(p.name for p in CHECKPOINTS.iterdir() if p.is_dir())
SIDE = [name for name in FOLDERS if is_side_checkpoint(CHECKPOINTS / name)]
SHIPPED = [name for name in FOLDERS if name not in SIDE]
MAX_BYTES = 50 * 1024 * 1024
"""The size budget of one shipped checkpoint's weights."""


def test_the_shipped_set_is_the_documented_one():
    assert SIDE == ["unveil_sim_side_net"]
    assert SHIPPED == [
        "unveil_real_resnet18",
        "unveil_real_resnet18_simpretrained",
        "unveil_real_vimednet",
        "unveil_sim_resnet18",
        "unveil_sim_vimednet",
    ]


@pytest.mark.parametrize("name", SHIPPED)
def test_loads_fits_and_names_its_command(name):
    folder = CHECKPOINTS / name
    assert (folder / MODEL_FILE).stat().st_size <= MAX_BYTES
    model, config = load_checkpoint(folder)
    assert config["command"].startswith("rgb2dmp train --model ")
    assert f"--model {config['architecture']} " in config["command"]
    assert f"--input-size {config['input_size']} " in config["command"]
    for extra in ("losses.csv", "losses.png"):
        assert (folder / extra).stat().st_size > 0, extra
    assert (folder / CONFIG_FILE).is_file()
    assert not model.training  # ready for inference


@pytest.mark.parametrize("name", ["unveil_sim_resnet18", "unveil_sim_vimednet"])
def test_the_sim_networks_are_two_sided_and_given_the_viewpoint(name):
    """Both sim networks by one recipe (learned/checkpoints/README.md, "Session 6" and 7)."""
    model, config = load_checkpoint(CHECKPOINTS / name)
    assert config["model_kwargs"]["n_view_features"] == 3 and model.view_head is not None
    assert "--view-features" in config["command"]
    assert "data/unveil_sim_camera_default" in config["train_config"]["data"]
    assert "--view-features" in config["init_from_command"]  # runs/sim10_*


def test_the_side_checkpoint_completes_the_shipped_sim_resnet_dmp():
    """learned/checkpoints/README.md, "Session 16"."""
    (name,) = SIDE
    folder = CHECKPOINTS / name
    assert (folder / MODEL_FILE).stat().st_size <= MAX_BYTES
    net, config, model, path_config = load_side_checkpoint(folder)
    assert (folder / config["paths_checkpoint"]).resolve() == CHECKPOINTS / "unveil_sim_resnet18"
    assert config["command"].startswith("rgb2dmp train-side --paths ")
    assert all(d.endswith("_nb") for d in config["data"])  # relabelled by the rule "neighbours"
    assert 0.0 <= config["min_probability"] < 1.0
    for extra in ("losses.csv", "losses.png"):
        assert (folder / extra).stat().st_size > 0, extra
    assert not net.training and not model.training
