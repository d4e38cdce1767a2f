"""Dataset format, reader validation, write round trip and the torch Dataset."""

from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pytest
import torch

from rgb2dmp.diagrams.commands.cli import main
from rgb2dmp.learned.augment import Augmentation, AugmentationConfig
from rgb2dmp.learned.dataset import DemoDataset
from rgb2dmp.system.dmp_path import decode
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_kinds import PATH_MARGIN, resample_path
from rgb2dmp.system.sample_sets import dataset_hash, dataset_roots, list_samples
from rgb2dmp.system.samples import load_sample, write_sample
from rgb2dmp.system.viewpoint import view_features


def synthetic_image(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    image = np.full((480, 640, 3), 255, np.uint8)
    for _ in range(12):
        c = tuple(int(v) for v in rng.integers(0, 255, 3))
        p = tuple(int(v) for v in rng.integers([0, 0], [640, 480]))
        cv2.circle(image, p, int(rng.integers(10, 60)), c, -1)
    return image


def synthetic_path(n: int = 100) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    return np.stack([300 + 120 * s + 20 * np.sin(6 * s), 150 + 200 * s**2], axis=1)


@pytest.fixture
def tiny_root(tmp_path):
    for split, n in (("train", 3), ("dev", 2)):
        for i in range(n):
            write_sample(
                tmp_path / split / f"sim_{i:04d}",
                synthetic_image(10 * i + len(split)),
                synthetic_path() + [10 * i, 5 * i],
                meta={"scene_seed": i, "n_bunches": 1 + i % 2, "task": "unveil"},
            )
    return tmp_path


def test_real_set_counts_and_shapes(real_data):
    root = real_data
    assert len(list_samples(root, "train")) == 93
    assert len(list_samples(root, "dev")) == 25
    for d in list_samples(root, "dev")[:5]:
        s = load_sample(d)
        assert s.name == f"dev/{d.name}"
        assert s.image.shape == (480, 640, 3) and s.image.dtype == np.uint8
        assert s.path_px.shape == (100, 2)
        assert s.weights.shape == (2, 8)
        assert s.scene in ("single_grapebunch", "multi_grapebunch")
        assert s.multi_target == s.scene.startswith("multi")
        y = decode(s.weights, np.linspace(0, 1, 100), s.kernel_width_factor).T
        np.testing.assert_allclose(y, s.path_normalized, atol=1e-5)


def test_real_set_is_rgb_not_bgr(real_data):
    # The real images are on a white background with green leaves: G dominates B on average.
    s = load_sample(list_samples(real_data, "train")[0])
    mean = s.image.reshape(-1, 3).mean(axis=0)
    assert mean[1] > mean[2]


def test_write_sample_round_trip(tmp_path):
    image = synthetic_image(0)
    path = synthetic_path()
    meta = {"scene_seed": 7, "camera": {"fx": 600.0, "X_WC": np.eye(4).tolist()}, "n_bunches": 3}
    d = write_sample(tmp_path / "train" / "a", image, path, n_kernels=10, meta=meta)
    s = load_sample(d)
    np.testing.assert_array_equal(s.image, image)
    np.testing.assert_allclose(s.path_px, path)
    assert s.weights.shape == (2, 10)
    assert s.meta == meta and s.scene == "multi_grapebunch" and s.multi_target
    fitted = decode(s.weights, np.linspace(0, 1, len(path))).T * [640, 480]
    assert np.abs(fitted - path).max() < 1.0
    demo = json.loads((d / "demo.json").read_text())
    np.testing.assert_allclose(np.array(demo["trajectory_normalized_xy"]) * [640, 480], path)
    with pytest.raises(ValueError, match="exists"):
        write_sample(d, image, path)
    write_sample(d, image, path + 1, overwrite=True)
    np.testing.assert_allclose(load_sample(d).path_px, path + 1)
    assert [p.name for p in (tmp_path / "train").iterdir()] == ["a"]


def test_write_sample_rejects_bad_input(tmp_path):
    with pytest.raises(ValueError, match="image"):
        write_sample(tmp_path / "x", np.zeros((100, 100, 3), np.uint8), synthetic_path())
    with pytest.raises(ValueError, match="path_px"):
        write_sample(tmp_path / "x", synthetic_image(0), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        write_sample(tmp_path / "x", synthetic_image(0), np.full((5, 2), np.nan))


def _edit_json(d, edit):
    demo = json.loads((d / "demo.json").read_text())
    edit(demo)
    (d / "demo.json").write_text(json.dumps(demo))


@pytest.mark.parametrize(
    "corrupt, message",
    [
        (lambda d: (d / "rgb.png").unlink(), "missing rgb.png"),
        (lambda d: (d / "demo.json").unlink(), "missing demo.json"),
        (lambda d: (d / "demo.json").write_text("{not json"), "malformed JSON"),
        (lambda d: (d / "demo.json").write_text("[1, 2]"), "JSON object"),
        (lambda d: (d / "rgb.png").write_bytes(b"not a png"), "not a readable image"),
        (
            lambda d: cv2.imwrite(str(d / "rgb.png"), np.zeros((240, 320, 3), np.uint8)),
            "must be 640x480",
        ),
        (
            lambda d: cv2.imwrite(str(d / "rgb.png"), np.zeros((480, 640), np.uint8)),
            "3 channels",
        ),
        (lambda d: _edit_json(d, lambda j: j.pop("mp")), "lacks key 'mp'"),
        (lambda d: _edit_json(d, lambda j: j.update(image_size_hw=[240, 320])), "image_size_hw"),
        (
            lambda d: _edit_json(d, lambda j: j["mp"]["weights_normalized_xy"].pop()),
            r"weights_normalized_xy must have shape \(2, 10\)",
        ),
        (
            lambda d: _edit_json(d, lambda j: j["trajectory_px_xy"][3].append(1.0)),
            "trajectory_px_xy",
        ),
        (
            lambda d: _edit_json(
                d, lambda j: j["trajectory_px_xy"][3].__setitem__(0, float("nan"))
            ),
            "non-finite",
        ),
        (
            lambda d: _edit_json(d, lambda j: j["trajectory_normalized_xy"][0].__setitem__(0, 0.9)),
            "disagrees",
        ),
        (lambda d: _edit_json(d, lambda j: j.update(meta=[1])), "meta must be"),
    ],
)
def test_corrupt_sample_names_the_sample(tmp_path, corrupt, message):
    d = write_sample(tmp_path / "train" / "bad_0001", synthetic_image(1), synthetic_path())
    corrupt(d)
    with pytest.raises(ValueError, match=message) as info:
        load_sample(d)
    assert "bad_0001" in str(info.value)
    with pytest.raises(ValueError, match="bad_0001"):
        DemoDataset(tmp_path, "train")


def test_real_sample_copy_with_wrong_size_names_it(tmp_path, real_data):
    src = list_samples(real_data, "dev")[0]
    d = tmp_path / "dev" / src.name
    shutil.copytree(src, d)
    image = cv2.imread(str(d / "rgb.png"))
    cv2.imwrite(str(d / "rgb.png"), image[:, :600])
    with pytest.raises(ValueError, match=f"{src.name}.*640x480"):
        load_sample(d)


def test_list_samples_missing_split(tmp_path):
    (tmp_path / "train").mkdir()
    with pytest.raises(InputError, match=r"split 'test'.*splits there: \['train'\]"):
        list_samples(tmp_path, "test")
    with pytest.raises(InputError, match="dataset directory .*missing does not exist"):
        list_samples(tmp_path / "missing", "train")


def _far_path(offset_px) -> np.ndarray:
    """The synthetic path stretched so that its last point moves by offset_px (x, y), each
    point in proportion to its phase (a smooth path its weights still follow)."""
    path = synthetic_path()
    return path + np.linspace(0.0, 1.0, len(path))[:, None] * np.asarray(offset_px, float)


def _set_last_point(d, point) -> None:
    def edit(demo):
        demo["trajectory_px_xy"][-1] = point
        demo.pop("trajectory_normalized_xy", None)

    _edit_json(d, edit)


def test_a_path_outside_the_image_beyond_the_margin_is_refused(tmp_path):
    w, h = 640, 480
    to_margin = (1 + PATH_MARGIN) * w - synthetic_path()[-1, 0]
    d = write_sample(tmp_path / "train" / "edge", synthetic_image(2), _far_path([to_margin - 1, 0]))
    assert load_sample(d).path_px[-1, 0] == pytest.approx((1 + PATH_MARGIN) * w - 1)
    with pytest.raises(InputError, match=r"path_px: point 99 .* outside the 640x480 image"):
        write_sample(tmp_path / "train" / "far", synthetic_image(2), _far_path([to_margin + 1, 0]))
    # Hand-edited like the outlier seen in a copy (334,250 px): the sample is named.
    for point in ([334250.0, 100.0], [300.0, -PATH_MARGIN * h - 1]):
        _set_last_point(d, point)
        with pytest.raises(InputError, match="trajectory_px_xy: point 99") as info:
            load_sample(d)
        assert str(d) in str(info.value)
        with pytest.raises(InputError, match="edge"):
            DemoDataset(tmp_path, "train")


def test_the_real_set_lies_inside_the_image(real_data):
    """The margin refuses none of the real demos: their paths stay inside the image."""
    for split in ("train", "dev"):
        for d in list_samples(real_data, split):
            p = load_sample(d).path_normalized
            assert p.min() >= 0.0 and p.max() <= 1.0, d


def test_the_same_folder_given_twice_is_refused(tiny_root):
    assert len(DemoDataset([tiny_root], "train")) == 3
    for twice in ([tiny_root, tiny_root], [tiny_root, tiny_root / "dev" / ".."]):
        with pytest.raises(InputError, match="dataset directory .* is given twice"):
            DemoDataset(twice, "train")
        with pytest.raises(InputError, match="count twice"):
            dataset_hash(twice, "train")
    assert dataset_roots(tiny_root) == [tiny_root]


def test_resample_path():
    p = synthetic_path(100)
    q = resample_path(p, 50)
    assert q.shape == (50, 2)
    np.testing.assert_allclose(q[[0, -1]], p[[0, -1]])
    with pytest.raises(ValueError, match="n_points"):
        resample_path(p, 1)
    with pytest.raises(ValueError, match="path"):
        resample_path(np.zeros((3, 4)), 10)  # (N, 3) is a grasp path: x, y, yaw


def test_resampled_real_path_matches_its_weights(real_data):
    s = load_sample(list_samples(real_data, "train")[0])
    decoded = decode(s.weights, np.linspace(0, 1, 50), s.kernel_width_factor).T * [640, 480]
    assert np.abs(resample_path(s.path_px, 50) - decoded).max() < 0.5


def test_dataset_hash(tiny_root):
    h = dataset_hash(tiny_root, ["train", "dev"])
    assert h == dataset_hash(tiny_root, ("train", "dev")) and len(h) == 64
    assert h != dataset_hash(tiny_root, "train")
    d = list_samples(tiny_root, "dev")[0]
    _edit_json(d, lambda j: j.update(scene="other"))
    assert h != dataset_hash(tiny_root, ["train", "dev"])


def test_demo_dataset_items(tiny_root):
    ds = DemoDataset(tiny_root, "train", n_points=40, input_size=96, copies=2)
    assert len(ds) == 6 and ds.n_samples == 3
    item = ds[4]
    assert item["image"].dtype == torch.uint8 and item["image"].shape == (3, 96, 96)
    assert item["path"].dtype == torch.float32 and item["path"].shape == (2, 40)
    assert item["index"] == 4
    expected = resample_path(ds.samples[1].path_normalized, 40).T
    np.testing.assert_allclose(item["path"].numpy(), expected, atol=1e-6)
    gray = DemoDataset(tiny_root, "train", input_size=64, grayscale=True)[0]["image"]
    assert gray.shape == (1, 64, 64)
    with pytest.raises(IndexError):
        ds[6]
    with pytest.raises(ValueError, match="copies"):
        DemoDataset(tiny_root, "train", copies=0)


def test_first_try_only_keeps_the_demos_of_a_first_sweep(tmp_path):
    for i, tries in enumerate((1, 2, 1, 5)):
        write_sample(
            tmp_path / "train" / f"sim_{i:04d}",
            synthetic_image(i),
            synthetic_path(),
            meta={"scene_seed": i, "tries": tries},
        )
    ds = DemoDataset(tmp_path, "train", input_size=32, first_try_only=True)
    assert [s.name for s in ds.samples] == ["train/sim_0000", "train/sim_0002"]
    assert DemoDataset(tmp_path, "train", input_size=32).n_samples == 4
    write_sample(tmp_path / "dev" / "sim_0000", synthetic_image(9), synthetic_path(), meta={})
    with pytest.raises(ValueError, match="dev/sim_0000.*first_try_only needs meta.tries"):
        DemoDataset(tmp_path, "dev", first_try_only=True)
    for i in range(2):
        write_sample(
            tmp_path / "other" / f"sim_{i:04d}",
            synthetic_image(i),
            synthetic_path(),
            meta={"tries": 3},
        )
    with pytest.raises(ValueError, match="no samples at their first try"):
        DemoDataset(tmp_path, "other", first_try_only=True)


def test_demo_dataset_real_set_centre_crop(real_data):
    ds = DemoDataset(real_data, "dev", input_size=224)
    assert len(ds) == 25
    item = ds[0]
    # Centre crop of the middle 480x480 block resized to 224: pixel (112, 112) ~ source (320, 240).
    src = ds.samples[0].image
    centre = item["image"][:, 111:113, 111:113].float().mean(dim=(1, 2)).numpy()
    np.testing.assert_allclose(centre, src[238:242, 318:322].reshape(-1, 3).mean(0), atol=25)


def _epoch_items(ds, num_workers):
    loader = torch.utils.data.DataLoader(ds, batch_size=2, shuffle=False, num_workers=num_workers)
    batches = list(loader)
    return torch.cat([b["image"] for b in batches]), torch.cat([b["path"] for b in batches])


def test_demo_dataset_augmented_is_deterministic_across_workers(tiny_root):
    ds = DemoDataset(
        tiny_root, "train", input_size=64, n_points=20, augmentation=Augmentation(), copies=2
    )
    ds.set_epoch(3)
    images0, paths0 = _epoch_items(ds, 0)
    images2, paths2 = _epoch_items(ds, 2)
    assert torch.equal(images0, images2) and torch.equal(paths0, paths2)
    # Copies of one sample differ, and so do epochs.
    assert not torch.equal(paths0[0], paths0[3])
    ds.set_epoch(4)
    assert not torch.equal(ds[0]["path"], paths0[0])
    # Augmented starts stay in the image.
    assert ((paths0[:, :, 0] >= 0) & (paths0[:, :, 0] <= 1)).all()


@pytest.mark.parametrize("augment", [False, True])
def test_show_dataset_cli(tiny_root, tmp_path, augment):
    out = tmp_path / "grid.png"
    argv = ["show-dataset", str(tiny_root), "--out", str(out), "--split", "train", "--n", "5"]
    assert main(argv + (["--augment"] if augment else [])) == 0
    grid = cv2.imread(str(out))
    assert grid.shape == (240, 4 * 320, 3)  # 3 samples, one row of 4 tiles
    assert (grid[:, 3 * 320 :] == 255).all()  # the empty fourth tile


def _camera_meta(p_WC):
    """meta with a camera at p_WC looking along +x (image right = world -y) at the vine plane."""
    X_WC = np.eye(4)
    X_WC[:3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    X_WC[:3, 3] = p_WC
    return {
        "camera": {"fx": 615.0, "fy": 615.0, "cx": 319.5, "cy": 239.5, "X_WC": X_WC.tolist()},
        "task_plane": {"p_WP": [-0.05, 0.0, 1.0], "n_W": [-1.0, 0.0, 0.0]},
    }


def test_view_features_come_from_the_camera_and_move_with_the_image(tmp_path):
    meta = _camera_meta([-0.75, -0.1, 1.0])
    write_sample(tmp_path / "train" / "sim_0000", synthetic_image(1), synthetic_path(), meta=meta)
    plain = DemoDataset(tmp_path, "train", input_size=32, view_features=True)
    X_WC = np.asarray(meta["camera"]["X_WC"])
    expected = view_features(X_WC, (615, 615, 319.5, 239.5), (640, 480), [-0.05, 0, 1], [-1, 0, 0])
    np.testing.assert_allclose(plain[0]["view"].numpy(), expected, rtol=1e-6)
    assert "view" not in DemoDataset(tmp_path, "train", input_size=32)[0]
    flip = Augmentation(AugmentationConfig.identity(flip_p=1.0))
    flipped = DemoDataset(tmp_path, "train", input_size=32, augmentation=flip, view_features=True)
    mirrored = [(639 - expected[0] * 640) / 640, expected[1], expected[2]]
    np.testing.assert_allclose(flipped[0]["view"].numpy(), mirrored, rtol=1e-6)
    # Any geometric augmentation moves the foot pixel as it moves the path's pixels.
    aug = DemoDataset(tmp_path, "train", input_size=32, augmentation=Augmentation(), copies=4)
    views = DemoDataset(
        tmp_path, "train", input_size=32, augmentation=Augmentation(), copies=4, view_features=True
    )
    for i in range(4):
        torch.testing.assert_close(views[i]["path"], aug[i]["path"])
        assert not np.allclose(views[i]["view"].numpy()[:2], expected[:2], atol=1e-3)
    write_sample(tmp_path / "dev" / "sim_0000", synthetic_image(2), synthetic_path(), meta={})
    with pytest.raises(ValueError, match=r"sim_0000: view features need meta.camera \{fx"):
        DemoDataset(tmp_path, "dev", view_features=True)


# --- grasp samples: x, y, yaw and the target's mask ---------------------------------------------


def grasp_path(n: int = 40, yaw0: float = 2.8) -> np.ndarray:
    """A curved approach whose yaw (the tangent's direction) passes pi: continuous, unwrapped."""
    s = np.linspace(0.0, 1.0, n)
    yaw = yaw0 + 0.8 * s
    return np.stack([400 - 150 * s, 200 + 60 * s**2, yaw], axis=1)


def grasp_mask() -> np.ndarray:
    mask = np.zeros((480, 640), bool)
    mask[180:230, 230:270] = True
    return mask


GRASP_META = {"task": "grasp", "target_kind": "box", "scene_seed": 3}


def _write_grasp_sample(sample_dir, image_seed: int):
    """A grasp sample (`grasp_path`, `grasp_mask`, GRASP_META) of `synthetic_image`."""
    return write_sample(
        sample_dir,
        synthetic_image(image_seed),
        grasp_path(),
        8,
        GRASP_META,
        target_mask=grasp_mask(),
    )


def test_a_grasp_sample_round_trips_with_its_mask(tmp_path):
    d = _write_grasp_sample(tmp_path / "train" / "g", 0)
    s = load_sample(d)
    assert s.n_dofs == 3 and s.weights.shape == (3, 8) and s.scene == "clutter"
    np.testing.assert_array_equal(s.target_mask, grasp_mask())
    np.testing.assert_allclose(s.path_px, grasp_path())
    np.testing.assert_allclose(s.path_normalized[:, 2], grasp_path()[:, 2] / (2 * np.pi))
    fitted = decode(s.weights, np.linspace(0, 1, 40)).T * [640, 480, 2 * np.pi]
    assert np.abs(fitted[:, :2] - grasp_path()[:, :2]).max() < 1.0
    assert np.abs(fitted[:, 2] - grasp_path()[:, 2]).max() < 0.01
    grey = cv2.imread(str(d / "target_mask.png"), cv2.IMREAD_UNCHANGED)
    assert grey.dtype == np.uint8 and set(np.unique(grey)) == {0, 255}
    h = dataset_hash(tmp_path, "train")
    cv2.imwrite(str(d / "target_mask.png"), np.roll(grey, 5, axis=1))
    assert dataset_hash(tmp_path, "train") != h
    np.testing.assert_array_equal(resample_path(s.path_px, 40), s.path_px)
    assert resample_path(s.path_px, 79)[1, 2] == pytest.approx(
        (s.path_px[0, 2] + s.path_px[1, 2]) / 2
    )


def test_a_grasp_sample_is_refused_without_its_kind_mask_or_continuous_yaw(tmp_path):
    image, path, mask = synthetic_image(0), grasp_path(), grasp_mask()
    wrapped = path.copy()
    wrapped[:, 2] = np.angle(np.exp(1j * path[:, 2]))  # wraps past pi to -pi
    cases = [
        (dict(path_px=wrapped), "jumps by .* rad > pi between points"),
        (dict(target_mask=None), "needs its target's mask"),
        (dict(target_mask=np.zeros_like(mask)), "target_mask is empty"),
        (dict(target_mask=mask[:100]), r"target_mask must be .* shape \(480, 640\)"),
        (dict(path_px=path[:, :2]), r"shape \(N >= 3, 3\) \(grasp sample: x, y, yaw\)"),
        (dict(meta=dict(GRASP_META, target_kind="teapot")), r"\['mug', 'can', 'box', 'ball'\]"),
        (dict(meta={"task": "grasp"}), "needs meta.target_kind"),
        (dict(meta={}, path_px=path[:, :2]), "only for a grasp sample"),
    ]
    for change, message in cases:
        args = dict(path_px=path, meta=GRASP_META, target_mask=mask) | change
        with pytest.raises(InputError, match=message):
            write_sample(tmp_path / "train" / "g", image, n_kernels=8, **args)
    assert not (tmp_path / "train" / "g").exists()


@pytest.mark.parametrize(
    "corrupt, message",
    [
        (lambda d: (d / "target_mask.png").unlink(), "needs target_mask.png"),
        (
            lambda d: cv2.imwrite(str(d / "target_mask.png"), np.full((480, 640), 128, np.uint8)),
            "only 0 and 255",
        ),
        (
            lambda d: cv2.imwrite(str(d / "target_mask.png"), np.zeros((480, 640), np.uint8)),
            "empty",
        ),
        (
            lambda d: _edit_json(d, lambda j: j["trajectory_px_xy"][5].__setitem__(2, -3.0)),
            "yaw jumps",
        ),
        (lambda d: _edit_json(d, lambda j: j["meta"].pop("target_kind")), "target_kind"),
    ],
)
def test_a_corrupt_grasp_sample_names_the_sample(tmp_path, corrupt, message):
    d = _write_grasp_sample(tmp_path / "train" / "grasp_0001", 1)
    corrupt(d)
    with pytest.raises(InputError, match=message) as info:
        load_sample(d)
    assert "grasp_0001" in str(info.value)


def test_a_split_of_grasp_and_unveil_samples_is_refused(tiny_root):
    _write_grasp_sample(tiny_root / "train" / "zz_grasp", 2)
    message = "mixes sample kinds: .* is of kind xy, .*zz_grasp of kind grasp"
    with pytest.raises(InputError, match=message):
        DemoDataset(tiny_root, "train")
