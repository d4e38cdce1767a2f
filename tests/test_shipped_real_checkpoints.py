"""The shipped real-set checkpoints keep their measured RMSE (needs the authors' real set)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rgb2dmp.learned.checkpoint import load_config
from rgb2dmp.learned.dataset import default_real_data_root
from rgb2dmp.learned.evaluate import evaluate_checkpoint
from rgb2dmp.system.sample_stats import bootstrap_mean_ci

CHECKPOINTS = Path(__file__).resolve().parents[1] / "learned" / "checkpoints"
REAL = default_real_data_root()

# Raw dev RMSE [px] measured in session 4 (the sim-pretrained one in session 10, VIMEDNet in
# session 13) with `rgb2dmp evaluate --checkpoint ... --splits dev`, rounded up to 0.1 px;
# learned/checkpoints/README.md has the full table.
MEASURED_RAW_DEV_PX = {
    "unveil_real_resnet18": 17.6,  # 17.53
    "unveil_real_resnet18_simpretrained": 16.2,  # 16.181
    "unveil_real_vimednet": 26.3,  # 26.29
}


@pytest.fixture(scope="module")
def raw_dev_samples() -> dict[str, dict[str, float]]:
    """Each checkpoint's raw dev RMSE [px] per sample, by name."""
    if not (REAL / "dev").is_dir():
        pytest.skip(f"real demo set not found at {REAL}; set RGB2DMP_REAL_DATA")
    out = {}
    for name in MEASURED_RAW_DEV_PX:
        result = evaluate_checkpoint(CHECKPOINTS / name, REAL, ["dev"], log=lambda _: None)
        out[name] = {row["name"]: row["raw_rmse_px"] for row in result["splits"]["dev"]["samples"]}
    return out


@pytest.fixture(scope="module")
def raw_dev(raw_dev_samples) -> dict[str, float]:
    return {name: float(np.mean(list(rows.values()))) for name, rows in raw_dev_samples.items()}


@pytest.mark.parametrize("name", sorted(MEASURED_RAW_DEV_PX))
def test_raw_dev_rmse_stays_at_its_measurement(raw_dev, name):
    assert raw_dev[name] <= MEASURED_RAW_DEV_PX[name]


def test_vimednet_is_clearly_worse_than_both_resnet_dmps(raw_dev):
    """Measured (session 13's VIMEDNet, trained on the paper's schedule): 26.29 px raw against
    17.53 and 16.18, i.e. 8.76 px above the worse Resnet-DMP (29.84 against 15.15 over 100
    augmented copies)."""
    resnet = max(raw_dev["unveil_real_resnet18"], raw_dev["unveil_real_resnet18_simpretrained"])
    assert raw_dev["unveil_real_vimednet"] > resnet + 8.0


@pytest.mark.parametrize("name", ["unveil_real_resnet18", "unveil_real_resnet18_simpretrained"])
def test_vimednet_is_worse_beyond_the_dev_sets_spread(raw_dev_samples, name):
    """Paired over the 25 dev samples (raw), Resnet-DMP minus VIMEDNet: the whole 95 % bootstrap
    interval is below zero. Measured in session 19 (`benchmarks/compare_rmse.py`): -8.76 px
    [-13.34, -4.47] for the 128 px one, -10.11 [-15.25, -5.36] for the sim-pretrained one."""
    resnet, vimednet = raw_dev_samples[name], raw_dev_samples["unveil_real_vimednet"]
    names = sorted(resnet)
    diff = np.array([resnet[n] - vimednet[n] for n in names])
    low, high = bootstrap_mean_ci(diff, seed=0)
    assert high < 0.0, (low, high)


def test_the_sim_pretrained_checkpoint_names_its_initial_model():
    """Session 9's weight-averaging run (resumed in session 10) from session 8's 224 px run
    (from session 5's, itself from session 4's sim-pretrained model)."""
    config = load_config(CHECKPOINTS / "unveil_real_resnet18_simpretrained")
    assert config["init_from"] == "runs/real_resnet18_s8_bf16"
    assert "--init-from runs/real_resnet18_s5_224" in config["init_from_command"]
    assert "--average-from 3" in config["command"] and config["averaged_epochs"] == 72
    assert config["input_size"] == config["init_from_input_size"] == 224
    assert "--data ../shared/datasets/unveil_real" in config["init_from_command"]
    assert "--data ../shared/datasets/unveil_real" in config["command"]
    assert "--bfloat16" in config["command"] and config["storage_dtype"] == "float16"
