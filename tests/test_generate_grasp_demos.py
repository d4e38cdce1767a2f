"""`rgb2dmp generate-demos --task grasp`: grasp demos kept when the demonstrator's first
attempt grasps and lifts the target, written as 4-channel, 3-DoF samples."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from rgb2dmp.diagrams.commands import generate_demos
from rgb2dmp.diagrams.episodes.seeds import GRASP_DEMO_SEEDS
from rgb2dmp.learned.dataset import DemoDataset
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import list_samples
from rgb2dmp.system.samples import load_sample
from rgb2dmp.system.target_kinds import TARGET_KINDS


def _Args(out, **kw):
    parser = argparse.ArgumentParser()
    generate_demos.add_arguments(parser)
    argv = ["--task", "grasp", "--n", "2", "--seed", str(GRASP_DEMO_SEEDS.start)]
    argv += ["--out", str(out), "--split", "1,1,0", "--workers", "2"]
    args = parser.parse_args(argv)
    for name, value in kw.items():
        setattr(args, name, value)
    return args


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"task": "push"}, r"--task must be one of \['unveil', 'grasp'\]; got 'push'"),
        ({"seed": 1000}, r"GRASP_DEMO_SEEDS \[120000, 130000\); --seed 1000"),
        ({"seed": GRASP_DEMO_SEEDS.stop - 5}, r"use \[129995, 130001\)"),
        ({"viewpoint": "random"}, "--viewpoint is for --task unveil, not --task grasp"),
    ],
)
def test_bad_task_or_seed_outside_the_grasp_demo_seeds_is_refused(tmp_path, change, message):
    with pytest.raises(InputError, match=message) as error:
        generate_demos.main(_Args(tmp_path / "out", **change))
    assert "\n" not in str(error.value)
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_grasp_demos_load_as_4_channel_3_dof_samples_with_the_target_masked(tmp_path, capsys):
    out = tmp_path / "grasp"
    assert generate_demos.main(_Args(out)) == 0
    assert "accepted 2/2 slots" in capsys.readouterr().out
    summary = json.loads((out / "generation.json").read_text())
    assert summary["task"] == "grasp" and summary["collected"] == 2

    for split in ("train", "dev"):
        dataset = DemoDataset(out, split, input_size=96)
        item = dataset[0]
        assert item["image"].shape == (4, 96, 96) and item["path"].shape[0] == 3
    for sample_dir in list_samples(out, "train") + list_samples(out, "dev"):
        sample = load_sample(sample_dir)
        meta = sample.meta
        assert meta["task"] == "grasp" and meta["scene_seed"] in GRASP_DEMO_SEEDS
        assert meta["target_kind"] == TARGET_KINDS[meta["scene_seed"] % 4]
        assert meta["outcome"]["success_attempt"] == 1
        assert meta["scenes_rejected"] == []
        assert sample.weights.shape == (3, 10)
        (h, w), path = sample.image.shape[:2], sample.path_px
        for x, y in path[[0, -1], :2]:
            assert 0 <= x < w and 0 <= y < h
        # The mask is the target's: a blob of plausible size under the path's end (the target
        # between the pads), its centre near there.
        mask = sample.target_mask > 0
        assert 500 < mask.sum() < 0.05 * h * w
        end = path[-1, :2]
        assert mask[int(end[1]), int(end[0])]
        ys, xs = np.nonzero(mask)
        assert np.hypot(xs.mean() - end[0], ys.mean() - end[1]) < 60.0

    # Resumable: a second run collects nothing.
    assert generate_demos.main(_Args(out)) == 0
    assert "2 already complete, 0 to collect" in capsys.readouterr().out
