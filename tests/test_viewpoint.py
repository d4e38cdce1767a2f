"""View features: the pixel of the camera's foot on the task plane, and its distance."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from rgb2dmp.system.pinhole import project_world_to_pixel
from rgb2dmp.system.viewpoint import augment_view, plane_axes, view_features

# The unveil task's conventions: the vine plane x = -0.05 faces -x; the default camera looks
# along +x with image right = world -y and image down = world -z.
PLANE_POINT, PLANE_NORMAL = np.array([-0.05, 0.0, 1.0]), np.array([-1.0, 0.0, 0.0])
R_STRAIGHT = RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
INTRINSICS, SIZE = (615.0, 615.0, 319.5, 239.5), (640, 480)


def _camera_looking_at(p_WC, target=(-0.05, 0.0, 1.0)) -> RigidTransform:
    """A camera at p_WC whose optical axis passes through target, image x kept horizontal."""
    z = np.asarray(target, float) - np.asarray(p_WC, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return RigidTransform(RotationMatrix(np.column_stack([x, y, z])), p_WC)


def _features(X_WC, normal=PLANE_NORMAL):
    return view_features(X_WC, INTRINSICS, SIZE, PLANE_POINT, normal)


def test_straight_on_the_foot_is_the_principal_point():
    X_WC = RigidTransform(R_STRAIGHT, [-0.73, 0.0, 1.0])
    expected = [319.5 / 640, 239.5 / 480, 0.68]
    np.testing.assert_allclose(_features(X_WC), expected, atol=1e-12)
    # Either sign of the normal, and a 4 x 4 matrix, give the same.
    np.testing.assert_allclose(_features(X_WC.GetAsMatrix4(), -PLANE_NORMAL), expected, atol=1e-12)


def test_the_foot_is_where_the_camera_sees_the_nearest_plane_point():
    # A camera to world -y (image right) of the viewed point sees its foot right of centre.
    X_WC = _camera_looking_at([-0.65, -0.2, 0.9])
    f = _features(X_WC)
    foot_px = project_world_to_pixel([-0.05, -0.2, 0.9], *INTRINSICS, X_WC)
    np.testing.assert_allclose(f, [foot_px[0] / 640, foot_px[1] / 480, 0.6], atol=1e-12)
    assert f[0] > 0.5 and f[1] > 0.5  # right of and below the centre
    # For a camera facing the plane, its lateral angle about a plane point seen at pixel u
    # (the rule "camera"'s angle about the stem) is arctan((foot_x - u) / fx): a comparison of
    # pixels.
    X_WC = RigidTransform(R_STRAIGHT, [-0.73, -0.1, 1.0])
    foot_u = _features(X_WC)[0] * 640
    for u in (100.0, 319.5, 500.0):
        p_W = [-0.05, -0.1 - (u - 319.5) * 0.68 / 615.0, 1.0]  # seen at pixel u
        angle = np.arctan2(-(np.array([-0.73, -0.1, 1.0]) - p_W)[1], 0.68)
        assert angle == pytest.approx(np.arctan((foot_u - u) / 615.0), abs=1e-12)


def test_augmentation_moves_the_foot_with_the_image():
    f = _features(_camera_looking_at([-0.65, -0.2, 0.9]))
    shift = np.array([[1.0, 0.0, 30.0], [0.0, 1.0, -12.0], [0.0, 0.0, 1.0]])
    moved = augment_view(f, shift, SIZE)
    np.testing.assert_allclose(moved, [f[0] + 30 / 640, f[1] - 12 / 480, f[2]], atol=1e-12)
    flip = np.array([[-1.0, 0.0, 639.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(augment_view(f, flip, SIZE)[0], (639 - f[0] * 640) / 640)
    with pytest.raises(ValueError, match="shape"):
        augment_view([1.0, 2.0], shift, SIZE)


def test_plane_axes_follow_the_image():
    a, b = plane_axes(_camera_looking_at([-0.65, -0.2, 1.1]), PLANE_NORMAL)
    np.testing.assert_allclose(a, [0, -1, 0], atol=1e-9)
    np.testing.assert_allclose(b, [0, 0, -1], atol=1e-9)


def test_bad_views_fail_clearly():
    behind = RigidTransform(R_STRAIGHT, [0.5, 0.0, 1.0])  # past the plane, looking away
    with pytest.raises(ValueError, match="does not see its foot"):
        _features(behind)
    with pytest.raises(ValueError, match="non-finite"):
        _features(np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="image_size_wh"):
        view_features(
            RigidTransform(R_STRAIGHT, [-0.7, 0, 1]),
            INTRINSICS,
            (0, 480),
            PLANE_POINT,
            PLANE_NORMAL,
        )
