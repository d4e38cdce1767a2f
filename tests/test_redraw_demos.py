"""`rgb2dmp redraw-demos`: a demo set's paths redrawn from each demo's recorded ground truth."""

import argparse
import json

import numpy as np
import pytest

from rgb2dmp.diagrams import generate_demos, redraw_demos
from rgb2dmp.diagrams.demonstrator import SweepParams
from rgb2dmp.learned.dataset import list_samples, load_sample


@pytest.fixture(scope="module")
def demo_set(tmp_path_factory):
    """One simulated random-view demo (train) and one default-view demo (dev)."""
    out = tmp_path_factory.mktemp("demos") / "sim"
    args = argparse.Namespace(
        task="unveil",
        n=2,
        seed=1000,
        out=out,
        workers=1,
        split="1,1,0",
        max_tries=6,
        max_scenes=2,
        tasks_per_worker=10,
        viewpoint="random",
        background="white",
        first_side="camera",
    )
    assert generate_demos.main(args) == 0
    return out


def _Args(data, out, first_side=None, **sweep):
    fields = {f: sweep.get(f) for f in redraw_demos.SWEEP_CHANGE_FIELDS}
    return argparse.Namespace(data=data, out=out, workers=1, first_side=first_side, **fields)


def test_first_side_rule_copies_samples_on_its_side_and_redraws_the_others(demo_set, tmp_path):
    flipped = 0
    for rule in ("tool", "camera", "neighbours"):
        out = tmp_path / rule
        assert redraw_demos.main(_Args(demo_set, out, first_side=rule)) == 0
        for split in ("train", "dev"):
            (before_dir,) = list_samples(demo_set, split)
            (after_dir,) = list_samples(out, split)
            before, after = load_sample(before_dir), load_sample(after_dir)
            side = redraw_demos.RuleSide(before.meta, rule)
            assert after.meta["sweep"]["side"] == side
            np.testing.assert_array_equal(after.image, before.image)
            if rule == "neighbours":
                assert after.meta.pop("neighbour_balance") == redraw_demos.RecordedBalance(
                    before.meta
                )
            else:
                assert "neighbour_balance" not in after.meta
            if side == before.meta["sweep"]["side"]:
                assert (after_dir / "rgb.png").read_bytes() == (before_dir / "rgb.png").read_bytes()
                if rule == "neighbours":  # the same demo, its meta with the balance added
                    assert after.meta == before.meta
                    np.testing.assert_array_equal(after.path_px, before.path_px)
                    np.testing.assert_array_equal(after.weights, before.weights)
                else:
                    assert (after_dir / "demo.json").read_bytes() == (
                        before_dir / "demo.json"
                    ).read_bytes()
                continue
            flipped += 1
            assert after.meta["redrawn"]["first_side"] == rule
            assert after.meta["redrawn"]["executed"] is False
            # The new path sweeps to the other side of its start.
            old_dx = before.path_px[-1, 0] - before.path_px[0, 0]
            new_dx = after.path_px[-1, 0] - after.path_px[0, 0]
            assert np.sign(new_dx) == side == -np.sign(old_dx)
    assert flipped  # some rule disagrees with the demos' own (rule "camera" first, retries)


def test_redrawn_paths_keep_image_and_side_and_follow_the_new_sweep(demo_set, tmp_path):
    out = tmp_path / "rr13"
    assert redraw_demos.main(_Args(demo_set, out, radius_ratio=1.3)) == 0
    for split in ("train", "dev"):
        (before_dir,) = list_samples(demo_set, split)
        (after_dir,) = list_samples(out, split)
        before, after = load_sample(before_dir), load_sample(after_dir)
        assert after_dir.name == before_dir.name
        np.testing.assert_array_equal(after.image, before.image)
        assert after.meta["sweep"]["radius_ratio"] == 1.3
        assert after.meta["sweep"]["side"] == before.meta["sweep"]["side"]
        assert after.meta["redrawn"]["executed"] is False
        assert after.meta["redrawn"]["sweep_before"] == before.meta["sweep"]
        # Same start; the sweep's radius grows less, so the end is nearer the start.
        np.testing.assert_allclose(after.path_px[0], before.path_px[0], atol=1.0)
        reach = lambda s: np.linalg.norm(s.path_px[-1] - s.path_px[0])  # noqa: E731
        if before.meta["tries"] <= 2:  # a nominal sweep (radius ratio 1.5)
            assert reach(after) < reach(before) - 5.0
        # The new nominal sweep redrawn with the old parameters gives the old path back.
        (again,) = redraw_demos.RedrawPaths(after.meta, [SweepParams(**before.meta["sweep"])])
        np.testing.assert_allclose(again, before.path_px, atol=1.0)


def test_a_meta_that_does_not_reproduce_its_path_fails_naming_the_sample(demo_set, tmp_path):
    (sample_dir,) = list_samples(demo_set, "train")
    bad = tmp_path / "bad" / "train" / sample_dir.name
    bad.mkdir(parents=True)
    (bad / "rgb.png").write_bytes((sample_dir / "rgb.png").read_bytes())
    demo = json.loads((sample_dir / "demo.json").read_text())
    demo["meta"]["scene_seed"] += 1
    (bad / "demo.json").write_text(json.dumps(demo))
    with pytest.raises(ValueError, match=rf"{sample_dir.name}.*px off the recorded path"):
        redraw_demos.main(_Args(tmp_path / "bad", tmp_path / "out"))
    del demo["meta"]["camera"]
    (bad / "demo.json").write_text(json.dumps(demo))
    with pytest.raises(ValueError, match="meta has no 'camera'"):
        redraw_demos.main(_Args(tmp_path / "bad", tmp_path / "out2"))


def test_bad_arguments_are_refused(demo_set, tmp_path):
    with pytest.raises(ValueError, match="radius_ratio must be in"):
        redraw_demos.main(_Args(demo_set, tmp_path / "x", radius_ratio=9.0))
    (tmp_path / "exists").mkdir()
    with pytest.raises(ValueError, match="exists; redraw into a new folder"):
        redraw_demos.main(_Args(demo_set, tmp_path / "exists"))
    with pytest.raises(ValueError, match="is not a folder"):
        redraw_demos.main(_Args(tmp_path / "missing", tmp_path / "y"))
