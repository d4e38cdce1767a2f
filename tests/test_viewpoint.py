"""View features: where the camera looks at the task plane from, in the image's axes."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from rgb2dmp.system.viewpoint import flip_view_features, plane_axes, view_features

# The unveil task's conventions: the vine plane x = -0.05 faces -x; the default camera looks
# along +x with image right = world -y and image down = world -z.
PLANE_POINT, PLANE_NORMAL = np.array([-0.05, 0.0, 1.0]), np.array([-1.0, 0.0, 0.0])
R_STRAIGHT = RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))


def _camera_looking_at(p_WC, target=(-0.05, 0.0, 1.0)) -> RigidTransform:
    """A camera at p_WC whose optical axis passes through target, image x kept horizontal."""
    z = np.asarray(target, float) - np.asarray(p_WC, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return RigidTransform(RotationMatrix(np.column_stack([x, y, z])), p_WC)


def test_straight_on_camera_has_zero_angles_and_its_distance():
    X_WC = RigidTransform(R_STRAIGHT, [-0.73, 0.0, 1.0])
    f = view_features(X_WC, PLANE_POINT, PLANE_NORMAL)
    np.testing.assert_allclose(f, [0, 0, 0.68], atol=1e-12)
    # Either sign of the normal, and a 4 x 4 matrix, give the same.
    f = view_features(X_WC.GetAsMatrix4(), PLANE_POINT, -PLANE_NORMAL)
    np.testing.assert_allclose(f, [0, 0, 0.68], atol=1e-12)


def test_the_angles_say_where_the_camera_stands():
    # World -y is image right, world -z image down.
    right = view_features(_camera_looking_at([-0.65, -0.2, 1.0]), PLANE_POINT, PLANE_NORMAL)
    np.testing.assert_allclose(right, [np.arctan2(0.2, 0.6), 0.0, np.hypot(0.2, 0.6)], atol=1e-9)
    below = view_features(_camera_looking_at([-0.65, 0.0, 0.9]), PLANE_POINT, PLANE_NORMAL)
    np.testing.assert_allclose(below, [0.0, np.arctan2(0.1, 0.6), np.hypot(0.1, 0.6)], atol=1e-9)
    left = view_features(_camera_looking_at([-0.65, 0.2, 1.0]), PLANE_POINT, PLANE_NORMAL)
    np.testing.assert_allclose(flip_view_features(left), right, atol=1e-9)


def test_plane_axes_follow_the_image():
    a, b = plane_axes(_camera_looking_at([-0.65, -0.2, 1.1]), PLANE_NORMAL)
    np.testing.assert_allclose(a, [0, -1, 0], atol=1e-9)
    np.testing.assert_allclose(b, [0, 0, -1], atol=1e-9)


def test_bad_views_fail_clearly():
    sideways = RigidTransform(RollPitchYaw(0, 0, np.pi / 2), [-0.7, 0, 1])  # axis along y
    with pytest.raises(ValueError, match="parallel to the task plane"):
        view_features(sideways, PLANE_POINT, PLANE_NORMAL)
    behind = RigidTransform(R_STRAIGHT, [0.5, 0.0, 1.0])  # past the plane, looking away
    with pytest.raises(ValueError, match="behind the camera"):
        view_features(behind, PLANE_POINT, PLANE_NORMAL)
    with pytest.raises(ValueError, match="non-finite"):
        view_features(np.full((4, 4), np.nan), PLANE_POINT, PLANE_NORMAL)
    with pytest.raises(ValueError, match="shape"):
        flip_view_features([1.0, 2.0])
