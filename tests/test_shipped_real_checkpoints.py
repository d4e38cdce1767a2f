"""The shipped checkpoints read on the real set reproduce their documented dev figures (needs the
authors' real set; every test here evaluates five networks on it, so all are slow)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CHECKPOINTS

from rgb2dmp.learned.evaluate import evaluate_checkpoint
from rgb2dmp.system.sample_stats import bootstrap_mean_ci

pytestmark = pytest.mark.slow

DOCUMENTED_RAW_DEV_PX = {
    "unveil_real_finetuned": 29.11,
    "unveil_real_resnet18": 17.53,
    "unveil_real_resnet18_simpretrained": 16.18,
    "unveil_real_vimednet": 26.29,
    "unveil_sim_image_only": 49.41,
}
"""Raw dev RMSE [px], mean over the 25 dev samples, of `rgb2dmp evaluate --checkpoint ...
--splits dev`: learned/checkpoints/README.md, the "dev, raw" column (two decimals)."""


@pytest.fixture(scope="module")
def raw_dev_samples(real_data) -> dict[str, dict[str, float]]:
    """Each checkpoint's raw dev RMSE [px] per sample, by name."""
    out = {}
    for name in DOCUMENTED_RAW_DEV_PX:
        result = evaluate_checkpoint(CHECKPOINTS / name, real_data, ["dev"], log=lambda _: None)
        assert result["splits"]["dev"]["n"] == 25
        out[name] = {row["name"]: row["raw_rmse_px"] for row in result["splits"]["dev"]["samples"]}
    return out


@pytest.fixture(scope="module")
def raw_dev(raw_dev_samples) -> dict[str, float]:
    return {name: float(np.mean(list(rows.values()))) for name, rows in raw_dev_samples.items()}


@pytest.mark.parametrize("name", sorted(DOCUMENTED_RAW_DEV_PX))
def test_raw_dev_rmse_is_the_documented_figure(raw_dev, name):
    assert raw_dev[name] == pytest.approx(DOCUMENTED_RAW_DEV_PX[name], abs=0.006)


@pytest.mark.parametrize("name", ["unveil_real_resnet18", "unveil_real_resnet18_simpretrained"])
def test_vimednet_is_worse_beyond_the_dev_sets_spread(raw_dev_samples, name):
    """Paired over the 25 dev samples (raw), Resnet-DMP minus VIMEDNet: the whole 95 % bootstrap
    interval is below zero (documented: -8.76 px [-13.34, -4.47] for the 128 px one, -10.11
    [-15.25, -5.36] for the sim-pretrained one; `benchmarks/compare_rmse.py`)."""
    resnet, vimednet = raw_dev_samples[name], raw_dev_samples["unveil_real_vimednet"]
    names = sorted(resnet)
    diff = np.array([resnet[n] - vimednet[n] for n in names])
    low, high = bootstrap_mean_ci(diff, seed=0)
    assert high < 0.0, (low, high)
