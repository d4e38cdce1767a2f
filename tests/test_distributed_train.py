"""`rgb2dmp train` under torchrun: each rank's shard of a global batch, and 2 gloo ranks on the
CPU reaching the one-process losses."""

from __future__ import annotations

import csv
import os
import subprocess
import sys

import numpy as np
import pytest
from test_train import _sample

from rgb2dmp.learned.distributed import Ranks
from rgb2dmp.learned.train_config import TrainConfig
from rgb2dmp.learned.train_loop import train
from rgb2dmp.system.samples import write_sample

FIRST_STEP_RTOL = 1e-5
"""The first step's loss: the same weights and items, only the order of the sums differs
(measured 1.3e-6; each rank normalising its shard by its own BatchNorm statistics: 0.19)."""
LOSS_RTOL = 1e-2
"""Every epoch's train and dev losses over 4 steps at lr 1e-4: Adam carries the sums' rounding
on (measured at most 3.0e-3, the raw dev loss of epoch 4, 2-core Intel Xeon; the same
one-process run on 2 threads instead of 1 differs from it by up to 1.1e-3)."""
SETTINGS = dict(
    model="resnet18_dmp",
    epochs=4,
    batch_size=12,
    copies=2,
    lr=1e-4,
    input_size=32,
    dev_copies=1,
    threads=1,
    progress=False,
)
"""One step an epoch: 6 training samples, 2 copies each, one global batch of 12."""


def test_the_ranks_shards_are_each_global_batch_in_order():
    batches = [list(range(0, 8)), list(range(8, 16)), [16, 17, 18]]
    shards = [list(Ranks(rank, 2).shard(batches)) for rank in (0, 1)]
    assert shards[0] == [[0, 1, 2, 3], [8, 9, 10, 11], [16]]
    assert shards[1] == [[4, 5, 6, 7], [12, 13, 14, 15], [17, 18]]
    assert list(Ranks().shard(batches)) == batches and len(Ranks(1, 2).shard(batches)) == 3
    assert Ranks().sum([1.5, 2.0]) == [1.5, 2.0] and Ranks().agree(True)


def _losses(out) -> dict[str, np.ndarray]:
    with open(out / "losses.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    keys = ("train_loss", "dev_loss", "dev_raw_loss")
    return {k: np.array([float(r[k]) for r in rows]) for k in keys}


@pytest.mark.slow
def test_two_gloo_ranks_reach_the_one_process_losses(tmp_path):
    data = tmp_path / "data"
    rng = np.random.default_rng(0)
    for split, n in (("train", 6), ("dev", 2)):
        for i in range(n):
            image, path = _sample(rng)
            write_sample(data / split / f"single_{i:04d}", image, path, n_kernels=8)
    train(TrainConfig(data=[str(data)], out=str(tmp_path / "one"), **SETTINGS))
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in SETTINGS.items() if k != "progress"]
    command = [sys.executable, "-m", "torch.distributed.run", "--standalone"]
    command += ["--nproc-per-node", "2", "-m", "rgb2dmp.diagrams.commands.cli", "train", *flags]
    command += ["--no-progress", "--data", str(data), "--out", str(tmp_path / "two")]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.count("best dev loss") == 1  # rank 0 reports
    one, two = _losses(tmp_path / "one"), _losses(tmp_path / "two")
    assert len(two["train_loss"]) == SETTINGS["epochs"]
    np.testing.assert_allclose(two["train_loss"][0], one["train_loss"][0], rtol=FIRST_STEP_RTOL)
    for key in one:
        np.testing.assert_allclose(two[key], one[key], rtol=LOSS_RTOL, err_msg=key)
