"""Augmentation keeps image and path consistent, is seeded, and validates its config."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from rgb2dmp.learned.augment import Augmentation, AugmentationConfig
from rgb2dmp.learned.preprocess import apply_to_points, center_crop_resize_matrix

H, W = 480, 640
# Trajectory points to mark, spread over the image but far enough in to stay in view.
POINTS = np.array([[320.0, 240.0], [200.0, 150.0], [450.0, 170.0], [260.0, 330.0], [400.0, 300]])
COLOURS = [(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 0, 255), (0, 255, 255)]


def marked_image(radius: int = 5) -> np.ndarray:
    image = np.full((H, W, 3), 255, np.uint8)
    for (x, y), c in zip(POINTS, COLOURS, strict=True):
        cv2.circle(image, (int(x), int(y)), radius, c, -1, lineType=cv2.LINE_AA)
    return image


def find_markers(image: np.ndarray) -> np.ndarray:
    """Centroid (x, y) of each marker colour, weighted by closeness to the pure colour."""
    found = []
    img = image.astype(float)
    for c in COLOURS:
        dist = np.linalg.norm(img - np.array(c, float), axis=2)
        weight = np.clip(1.0 - dist / 100.0, 0.0, None)
        assert weight.sum() > 0, f"marker {c} not found"
        ys, xs = np.mgrid[: image.shape[0], : image.shape[1]]
        found.append([(weight * xs).sum() / weight.sum(), (weight * ys).sum() / weight.sum()])
    return np.array(found)


GEOMETRIC = {
    "flip": dict(flip_p=1.0),
    "rotation": dict(rotation_deg=10.0),
    "scale": dict(scale=(0.9, 1.2)),
    "translation": dict(translate_x_px=150.0, translate_y_px=60.0),
    "perspective": dict(perspective_p=1.0, perspective_scale=0.5),
    "composed": dict(
        flip_p=0.5,
        rotation_deg=10.0,
        scale=(0.9, 1.2),
        translate_x_px=150.0,
        translate_y_px=60.0,
        perspective_p=0.5,
    ),
}


@pytest.mark.parametrize("name", list(GEOMETRIC))
def test_marker_follows_each_geometric_transform(name):
    aug = Augmentation(AugmentationConfig.identity(border="replicate", **GEOMETRIC[name]))
    image = marked_image()
    reference = find_markers(image)
    np.testing.assert_allclose(reference, POINTS, atol=0.3)
    moved_any = False
    for seed in range(6):
        out, path = aug(image, POINTS, np.random.default_rng(seed), multi_target=False)
        assert out.shape == image.shape and path.shape == POINTS.shape
        inside = (path[:, 0] > 8) & (path[:, 0] < W - 9) & (path[:, 1] > 8) & (path[:, 1] < H - 9)
        if not inside.all():
            continue
        err = np.linalg.norm(find_markers(out) - path, axis=1)
        assert err.max() < 2.0, f"{name} seed {seed}: marker off by {err.max():.2f} px"
        moved_any |= np.abs(path - POINTS).max() > 5.0
    assert moved_any, f"{name} never moved the points"


def test_marker_follows_composition_with_crop_resize():
    aug = Augmentation(AugmentationConfig.identity(border="replicate", **GEOMETRIC["composed"]))
    image = marked_image(radius=8)
    crop = center_crop_resize_matrix(H, W, 224)
    for seed in range(4):
        out, path = aug(
            image, POINTS, np.random.default_rng(seed), multi_target=True, output_size=224
        )
        assert out.shape == (224, 224, 3)
        expected = apply_to_points(crop, path)
        if not ((expected > 6) & (expected < 224 - 7)).all():
            continue
        # 2 px at 640x480 is 2 * 224 / 480 px at 224x224.
        err = np.linalg.norm(find_markers(out) - expected, axis=1)
        assert err.max() < 2.0 * 224 / 480, f"seed {seed}: off by {err.max():.2f} px at 224"


def test_flip_mirrors_the_path_and_keeps_its_order():
    aug = Augmentation(AugmentationConfig.identity(flip_p=1.0))
    _, path = aug(marked_image(), POINTS, np.random.default_rng(0), multi_target=False)
    np.testing.assert_allclose(path[:, 0], W - 1 - POINTS[:, 0])
    np.testing.assert_allclose(path[:, 1], POINTS[:, 1])


def test_start_outside_image_is_redrawn():
    cfg = AugmentationConfig(translate_x_px=150.0, flip_p=0.0)
    aug = Augmentation(cfg)
    start = np.array([[20.0, 240.0]])
    outside_without_check = 0
    for seed in range(40):
        m_free = aug.sample_matrix(np.random.default_rng(seed), H, W, False)
        x, y = apply_to_points(m_free, start)[0]
        outside_without_check += not (0 <= x <= W - 1 and 0 <= y <= H - 1)
        m = aug.sample_matrix(np.random.default_rng(seed), H, W, False, start_xy=start[0])
        x, y = apply_to_points(m, start)[0]
        assert 0 <= x <= W - 1 and 0 <= y <= H - 1
    assert outside_without_check > 5  # the check did have draws to reject
    # A start that no draw can bring inside: the identity is returned.
    tight = Augmentation(AugmentationConfig.identity(translate_x_px=5.0, max_redraws=3))
    m = tight.sample_matrix(np.random.default_rng(0), H, W, False, start_xy=[-50.0, 240.0])
    np.testing.assert_array_equal(m, np.eye(3))


def test_multi_target_uses_the_small_x_range():
    aug = Augmentation(AugmentationConfig.identity(translate_x_px=150.0, translate_x_multi_px=20.0))
    tx = [aug.sample_matrix(np.random.default_rng(s), H, W, True)[0, 2] for s in range(50)]
    assert max(abs(t) for t in tx) <= 20.0
    tx = [aug.sample_matrix(np.random.default_rng(s), H, W, False)[0, 2] for s in range(50)]
    assert max(abs(t) for t in tx) > 20.0


def test_same_seed_same_output():
    aug = Augmentation()
    image = marked_image()
    a = aug(image, POINTS, np.random.default_rng(5), multi_target=False, output_size=224)
    b = aug(image, POINTS, np.random.default_rng(5), multi_target=False, output_size=224)
    c = aug(image, POINTS, np.random.default_rng(6), multi_target=False, output_size=224)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


def test_photometric_transforms():
    grey = np.full((64, 64, 3), 100, np.uint8)
    rng = np.random.default_rng(0)
    bright = Augmentation(AugmentationConfig.identity(brightness=(1.5, 1.5))).photometric(grey, rng)
    assert abs(int(bright[0, 0, 0]) - 150) <= 1
    red = np.zeros((8, 8, 3), np.uint8)
    red[..., 0] = 200
    hue = Augmentation(AugmentationConfig.identity(hue=0.5)).photometric(red, rng)
    assert not np.array_equal(hue, red) and hue.max() <= 201
    desat = Augmentation(AugmentationConfig.identity(saturation=(0.0, 0.0))).photometric(red, rng)
    assert np.ptp(desat[0, 0].astype(int)) <= 1  # grey
    noisy = Augmentation(AugmentationConfig.identity(noise_p=1.0, noise_std=0.2))
    n = noisy.photometric(np.full((100, 100, 3), 128, np.uint8), rng).astype(float)
    assert 0.15 * 255 < n.std() < 0.22 * 255
    identity = Augmentation(AugmentationConfig.identity())
    assert identity.photometric(grey, rng) is grey


@pytest.mark.parametrize(
    "changes, name",
    [
        (dict(brightness=(2.0, 1.0)), "brightness"),
        (dict(contrast=(-1.0, 1.0)), "contrast"),
        (dict(scale=(0.0, 1.0)), "scale"),
        (dict(hue=0.7), "hue"),
        (dict(flip_p=1.5), "flip_p"),
        (dict(noise_std=-0.1), "noise_std"),
        (dict(translate_y_px=float("nan")), "translate_y_px"),
        (dict(border="wrap"), "border"),
        (dict(max_redraws=0), "max_redraws"),
    ],
)
def test_config_validation(changes, name):
    with pytest.raises(ValueError, match=name):
        AugmentationConfig(**changes)


def test_bad_call_arguments():
    aug = Augmentation()
    with pytest.raises(ValueError, match="image"):
        aug(np.zeros((H, W), np.uint8), POINTS, np.random.default_rng(0), multi_target=False)
    with pytest.raises(ValueError, match="path_px"):
        aug(marked_image(), np.zeros(3), np.random.default_rng(0), multi_target=False)
    with pytest.raises(ValueError, match="config"):
        Augmentation({"flip_p": 0.5})


def test_start_stays_inside_the_network_crop():
    aug = Augmentation()
    crop = center_crop_resize_matrix(H, W, 224)
    path = np.array([[100.0, 240.0], [300.0, 200.0]])  # start inside the crop, near its edge
    for seed in range(30):
        _, out = aug(
            marked_image(), path, np.random.default_rng(seed), multi_target=False, output_size=224
        )
        u, v = apply_to_points(crop, out[:1])[0]
        assert -0.5 <= u <= 223.5 and -0.5 <= v <= 223.5


def test_the_returned_matrix_maps_the_path():
    image = np.zeros((480, 640, 3), np.uint8)
    path = np.stack([np.linspace(300, 400, 20), np.linspace(200, 150, 20)], axis=1)
    aug = Augmentation(AugmentationConfig())
    for seed in range(5):
        out, path_out, H = aug(
            image, path, np.random.default_rng(seed), multi_target=False, return_matrix=True
        )
        np.testing.assert_allclose(path_out, apply_to_points(H, path))
        assert out.shape == image.shape


# --- grasp paths: the yaw and the target's mask follow the image --------------------------------


def bar_image(p, yaw, length=80):
    """A white image with a thick black bar from p along yaw (rad, image x towards image y)."""
    image = np.full((H, W, 3), 255, np.uint8)
    q = p + length * np.array([np.cos(yaw), np.sin(yaw)])
    cv2.line(image, tuple(int(v) for v in p), tuple(int(v) for v in q), (0, 0, 0), 7)
    return image


def axis_angle(image):
    """The principal axis of the dark pixels, rad in [0, pi)."""
    ys, xs = np.nonzero(image[:, :, 0] < 128)
    cov = np.cov(np.stack([xs, ys]))
    vals, vecs = np.linalg.eigh(cov)
    v = vecs[:, np.argmax(vals)]
    return np.arctan2(v[1], v[0]) % np.pi


def test_the_yaw_follows_flip_rotation_scale_and_translation_exactly():
    yaw = np.linspace(2.9, 3.6, 20)  # continuous through pi
    path = np.c_[np.linspace(280, 360, 20), np.linspace(200, 260, 20), yaw]
    image = np.zeros((H, W, 3), np.uint8)
    transforms = {
        "flip": (dict(flip_p=1.0), lambda m: np.pi - yaw),
        "rotation": (dict(rotation_deg=10.0), lambda m: yaw + np.arctan2(m[1, 0], m[0, 0])),
        "scale": (dict(scale=(0.9, 1.2)), lambda m: yaw),
        "translation": (dict(translate_x_px=150.0, translate_y_px=60.0), lambda m: yaw),
    }
    for name, (changes, expected) in transforms.items():
        aug = Augmentation(AugmentationConfig.identity(**changes))
        for seed in range(5):
            _, out, m = aug(
                image, path, np.random.default_rng(seed), multi_target=False, return_matrix=True
            )
            np.testing.assert_allclose(out[:, :2], apply_to_points(m, path[:, :2]), err_msg=name)
            np.testing.assert_allclose(out[:, 2], expected(m), atol=1e-9, err_msg=name)
    rotation = Augmentation(AugmentationConfig.identity(rotation_deg=10.0))
    thetas = [
        np.arctan2(
            *rotation(
                image, path, np.random.default_rng(s), multi_target=False, return_matrix=True
            )[2][[1, 0], 0]
        )
        for s in range(20)
    ]
    assert min(thetas) < -0.05 and max(thetas) > 0.05  # both senses were checked


def test_the_yaw_points_along_what_the_image_shows_after_any_transform():
    p = np.array([300.0, 220.0])
    aug = Augmentation(AugmentationConfig.identity(**GEOMETRIC["composed"], fill=255))
    for seed, yaw in enumerate(np.linspace(-3.0, 3.0, 8)):
        path = np.array([[*p, yaw], [*(p + [40 * np.cos(yaw), 40 * np.sin(yaw)]), yaw]])
        out, path_out = aug(
            bar_image(p, yaw), path, np.random.default_rng(seed), multi_target=False
        )
        shown = axis_angle(out)
        mapped = path_out[0, 2] % np.pi
        diff = abs((shown - mapped + np.pi / 2) % np.pi - np.pi / 2)
        assert np.degrees(diff) < 2.5, (seed, np.degrees(shown), np.degrees(mapped))
        # The direction, not only the axis: the mapped yaw points from the first point to the
        # second (a straight bar stays straight under a homography).
        step = path_out[1, :2] - path_out[0, :2]
        assert np.cos(np.arctan2(step[1], step[0]) - path_out[0, 2]) > 0.99


def test_the_mask_follows_the_image_by_nearest_neighbour_and_stays_in_view():
    image = np.full((H, W, 3), 255, np.uint8)
    mask = np.zeros((H, W), bool)
    mask[300:340, 430:470] = True  # near the right edge of the centre crop
    image[mask] = (255, 0, 0)
    path = np.array([[100.0, 100.0, 0.3], [450.0, 320.0, 0.3]])  # starts outside the crop
    aug = Augmentation(
        AugmentationConfig(
            brightness=(1.0, 1.0), saturation=(1.0, 1.0), contrast=(1.0, 1.0), hue=0.0, noise_p=0.0
        )
    )
    for seed in range(20):
        out, _, warped, m = aug(
            image,
            path,
            np.random.default_rng(seed),
            multi_target=False,
            output_size=64,
            return_matrix=True,
            mask=mask,
        )
        assert warped.dtype == bool and warped.shape == (64, 64) and warped.any()
        red = (out[:, :, 1] < 128) & (out[:, :, 0] > 128)
        assert (warped & red).sum() / (warped | red).sum() > 0.7
    unchanged = Augmentation(AugmentationConfig.identity())
    out, _, warped = unchanged(image, path, np.random.default_rng(0), multi_target=False, mask=mask)
    np.testing.assert_array_equal(warped, mask)
    with pytest.raises(ValueError, match="empty"):
        unchanged(image, path, np.random.default_rng(0), multi_target=False, mask=mask & False)
