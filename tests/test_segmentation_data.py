"""`rgb2dmp generate-segmentation`: rendered clutter scenes and their class masks."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from rgb2dmp.diagrams.episodes.seeds import SEGMENTATION_SEEDS
from rgb2dmp.diagrams.grasp.scene import make_clutter_scene
from rgb2dmp.diagrams.grasp.segmentation_data import (
    look_policy,
    look_sample_dir,
    main,
    sample_dir,
    write_scene_sample,
)
from rgb2dmp.learned.segmentation_dataset import read_segmentation_sample
from rgb2dmp.learned.segmenter import class_of_kind
from rgb2dmp.system.pinhole import project_world_to_pixel

SEEDS = (103398, 103399)
"""The last two scenes of the test split's range (the data sets here use its first ones)."""


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    out = tmp_path_factory.mktemp("segmentation")
    for seed in SEEDS:
        job = {
            "seed": seed,
            "split": "test",
            "out": str(out),
            "scenes": "home",
            "viewpoint": "random",
        }
        write_scene_sample(job)
    return out


def test_masks_hold_the_class_of_each_visible_object(samples):
    for seed in SEEDS:
        rgb, mask, objects, record = read_segmentation_sample(sample_dir(samples, "test", seed))
        scene = make_clutter_scene(seed)
        assert record["seed"] == seed and record["target"]["kind"] == scene.target_kind
        assert [o["kind"] for o in record["objects"]] == [o.kind for o in scene.objects]
        assert rgb.shape == (480, 640, 3) and rgb.std() > 10
        # Background exactly where no object is; each object's pixels carry its kind's class.
        np.testing.assert_array_equal(mask > 0, objects > 0)
        for k, entry in enumerate(record["objects"]):
            here = objects == k + 1
            assert entry["pixels"] == here.sum()
            assert np.all(mask[here] == class_of_kind(entry["kind"]))
        visible = {o["kind"] for o in record["objects"] if o["pixels"]}
        assert record["kinds_present"] == sorted(visible) and len(visible) >= 3


def test_the_target_is_where_the_camera_sees_its_top(samples):
    for seed in SEEDS:
        _, _, objects, record = read_segmentation_sample(sample_dir(samples, "test", seed))
        target = make_clutter_scene(seed).target
        camera = record["camera"]
        top_W = target.pose.translation() + [0.0, 0.0, 0.5 * target.height]
        x, y = project_world_to_pixel(
            top_W, camera["fx"], camera["fy"], camera["cx"], camera["cy"], np.array(camera["X_WC"])
        )
        index = next(k for k, o in enumerate(record["objects"]) if o["name"] == target.name)
        # Drake renders pixel (u, v) at intrinsics coordinates (u + 0.5, v + 0.5).
        assert objects[int(round(y - 0.5)), int(round(x - 0.5))] == index + 1


def test_complete_samples_are_skipped_and_seeds_stay_in_their_split(samples, capsys):
    args = argparse.Namespace(
        split="test",
        n=2,
        seed=SEEDS[0],
        out=samples,
        scenes="home",
        viewpoint="random",
        workers=1,
        tasks_per_worker=40,
        no_progress=True,
    )
    assert main(args) == 0
    assert "2 already complete, 0 to render" in capsys.readouterr().out
    args.seed = SEGMENTATION_SEEDS["test"].stop - 1
    with pytest.raises(ValueError, match=r"must lie in the test split's seeds \[103200, 103400\)"):
        main(args)
    ranges = sorted(SEGMENTATION_SEEDS.values(), key=lambda r: r.start)
    assert all(a.stop <= b.start for a, b in zip(ranges, ranges[1:], strict=False))


LOOK_SEED = 103384
"""A test-split scene whose demonstrator grasp holds its target (a mug) and looks."""


@pytest.mark.slow
def test_look_samples_show_the_held_object_following_the_hand(tmp_path, capsys):
    assert look_policy(LOOK_SEED) == "demonstrator"
    args = argparse.Namespace(
        split="test",
        n=1,
        seed=LOOK_SEED,
        out=tmp_path,
        scenes="look",
        viewpoint=None,
        workers=1,
        tasks_per_worker=40,
        no_progress=True,
    )
    assert main(args) == 0
    assert "1 scenes, 2 samples" in capsys.readouterr().out
    looks = [
        read_segmentation_sample(look_sample_dir(tmp_path, "test", LOOK_SEED, k)) for k in (1, 2)
    ]
    centroids = []
    for k, (_, mask, objects, record) in enumerate(looks, start=1):
        assert record["look_image"] == k and record["grasp_policy"] == "demonstrator"
        assert record["target"]["kind"] == "mug" and record["robot_pixels"] > 5000
        index = next(
            i for i, o in enumerate(record["objects"]) if o["name"] == record["target"]["name"]
        )
        held = objects == index + 1
        assert held.sum() > 500 and np.all(mask[held] == class_of_kind("mug"))
        centroids.append(np.argwhere(held).mean(axis=0))
    # The hand carries the mug 10 cm back between the images: it moves in the image.
    assert np.linalg.norm(centroids[1] - centroids[0]) > 20
    # Done scenes are skipped; look scenes keep the episode's own viewpoint.
    assert main(args) == 0
    assert "1 already complete, 0 to render" in capsys.readouterr().out
    args.viewpoint = "random"
    with pytest.raises(ValueError, match="leave --viewpoint out with --scenes look"):
        main(args)
