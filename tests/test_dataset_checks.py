"""The dataset reader refuses paths without motion and weights that do not fit their path."""

import json

import numpy as np
import pytest
from helpers import refused_line

from rgb2dmp.learned.dataset import DemoDataset
from rgb2dmp.system.dmp_path import decode, fit_weights
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import (
    MIN_PATH_LENGTH_PX,
    WEIGHTS_TOLERANCE_PX,
    WEIGHTS_TOLERANCE_YAW,
    weights_mismatch,
)
from rgb2dmp.system.sample_sets import list_samples
from rgb2dmp.system.samples import load_sample, write_sample

IMAGE = np.full((480, 640, 3), 200, np.uint8)
S = np.linspace(0.0, 1.0, 100)
PATH = np.stack([300 + 120 * S + 20 * np.sin(6 * S), 150 + 200 * S**2], axis=1)


def _edit(sample_dir, edit) -> None:
    demo = json.loads((sample_dir / "demo.json").read_text())
    edit(demo)
    demo.pop("trajectory_normalized_xy", None)
    (sample_dir / "demo.json").write_text(json.dumps(demo))


def _refused_on_read(sample_dir, message: str) -> None:
    """load_sample and DemoDataset refuse the sample, naming its folder."""
    with pytest.raises(InputError, match=message) as info:
        load_sample(sample_dir)
    assert f"sample {sample_dir}:" in str(info.value)
    with pytest.raises(InputError, match=sample_dir.name):
        DemoDataset(sample_dir.parent.parent, sample_dir.parent.name)


def test_a_zero_length_path_is_refused_on_reading_naming_the_sample(tmp_path):
    d = write_sample(tmp_path / "train" / "still", IMAGE, PATH)
    _edit(d, lambda demo: demo.update(trajectory_px_xy=[[320.0, 200.0]] * 100))
    _refused_on_read(d, r"trajectory_px_xy: the path is 0 px long")


def test_a_path_within_one_pixel_is_refused_and_one_just_longer_loads(tmp_path):
    d = write_sample(tmp_path / "train" / "short", IMAGE, PATH)
    for length, refused in ((0.9 * MIN_PATH_LENGTH_PX, True), (1.1 * MIN_PATH_LENGTH_PX, False)):
        path = np.c_[320.0 + length * S, np.full(100, 200.0)]
        w = fit_weights((path / [640, 480]).T, 10)

        def edit(demo, path=path, w=w):
            demo.update(trajectory_px_xy=path.tolist())
            demo["mp"]["weights_normalized_xy"] = w.tolist()

        _edit(d, edit)
        if refused:
            _refused_on_read(d, "px long")
        else:
            assert load_sample(d).path_px.shape == (100, 2)


def test_writing_a_zero_length_path_is_refused():
    with pytest.raises(InputError, match="path_px: the path is 0 px long"):
        write_sample("/nonexistent/train/x", IMAGE, np.full((100, 2), 300.0))


@pytest.mark.parametrize(
    "corrupt",
    [
        lambda w: 1000.0 * w,  # the finding: weights scaled x1000
        lambda w: w * [[640.0], [480.0]],  # weights in pixels, not normalised
        lambda w: w[::-1],  # rows swapped (y, x)
        lambda w: w + [[0.06], [0.0]],  # the path shifted by 38 px in x
    ],
)
def test_weights_that_do_not_reproduce_the_path_are_refused_on_reading(tmp_path, corrupt):
    d = write_sample(tmp_path / "train" / "bad_weights", IMAGE, PATH)
    w = np.array(json.loads((d / "demo.json").read_text())["mp"]["weights_normalized_xy"])
    _edit(d, lambda demo: demo["mp"].update(weights_normalized_xy=corrupt(w).tolist()))
    _refused_on_read(d, r"mp.weights_normalized_xy do not fit trajectory_px_xy: .* px from")


def _shift_weights(sample_dir, dx_px: float) -> None:
    """Moves the stored weights' path by dx_px in x (the kernels sum to one)."""

    def edit(demo):
        w = np.array(demo["mp"]["weights_normalized_xy"])
        w[0] += dx_px / 640
        demo["mp"]["weights_normalized_xy"] = w.tolist()

    _edit(sample_dir, edit)


def test_weights_a_little_off_the_path_still_load_and_farther_off_do_not(tmp_path):
    d = write_sample(tmp_path / "train" / "near", IMAGE, PATH)
    _shift_weights(d, 0.9 * WEIGHTS_TOLERANCE_PX)
    assert load_sample(d).weights.shape == (2, 10)
    _shift_weights(d, 0.2 * WEIGHTS_TOLERANCE_PX)
    _refused_on_read(d, "do not fit trajectory_px_xy")


def test_a_grasp_path_whose_weights_miss_its_yaw_is_refused():
    path = np.c_[PATH, np.full(100, 0.7)]
    weights = fit_weights((path / [640, 480, 2 * np.pi]).T, 10)
    assert weights_mismatch(weights, path, 1.5) is None
    degrees = weights.copy()
    degrees[2] *= 360.0 / (2 * np.pi)  # the yaw in degrees
    assert "rad from the path's yaw" in weights_mismatch(degrees, path, 1.5)
    nudged = weights.copy()
    nudged[2] += 0.9 * WEIGHTS_TOLERANCE_YAW / (2 * np.pi)
    assert weights_mismatch(nudged, path, 1.5) is None


def test_a_path_its_kernels_cannot_follow_is_refused_on_writing(tmp_path):
    zigzag = np.c_[np.linspace(100, 540, 100), 240 + 150 * np.sign(np.sin(12 * np.pi * S))]
    with pytest.raises(InputError, match="path_px: its DMP fit with n_kernels = 10 lies"):
        write_sample(tmp_path / "train" / "zigzag", IMAGE, zigzag)
    assert not (tmp_path / "train" / "zigzag").exists()


def test_show_dataset_refuses_weights_off_the_path_in_one_line(capsys, tmp_path):
    d = write_sample(tmp_path / "data" / "dev" / "x1000", IMAGE, PATH)
    w = np.array(json.loads((d / "demo.json").read_text())["mp"]["weights_normalized_xy"])
    _edit(d, lambda demo: demo["mp"].update(weights_normalized_xy=(1000 * w).tolist()))
    argv = ["show-dataset", str(tmp_path / "data"), "--split", "dev", "--out"]
    line = refused_line(capsys, [*argv, str(tmp_path / "grid.png")])
    assert f"sample {d}: mp.weights_normalized_xy do not fit" in line
    assert not (tmp_path / "grid.png").exists()


def test_the_real_set_lies_well_within_the_weights_tolerance_and_moves(real_data):
    """Every real demo loads; its weights reproduce its path to well under a pixel, and its
    path is far longer than the shortest one allowed."""
    n = 0
    for split in ("train", "dev"):
        for d in list_samples(real_data, split):
            s = load_sample(d)
            decoded = decode(s.weights, np.linspace(0, 1, len(s.path_px)), s.kernel_width_factor)
            off = np.linalg.norm(decoded.T * [640, 480] - s.path_px, axis=1).max()
            assert off < 0.01 < WEIGHTS_TOLERANCE_PX, d
            length = np.linalg.norm(np.diff(s.path_px, axis=0), axis=1).sum()
            assert length > 100 * MIN_PATH_LENGTH_PX, d
            n += 1
    assert n == 118
