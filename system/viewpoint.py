"""Where the camera looks at the task plane from: image-aligned plane axes and view features.

The camera pose X_WC is known at run time (the camera arm's kinematics, the same pose
Algorithm 1 projects with), so a policy may use it beside the image. The view features are
the camera's position relative to the point V where its optical axis meets the task plane,
expressed in the plane's image-aligned axes (a: image right, b: image down, n: the plane
normal towards the camera):

    lateral angle  = atan2(d . a, d . n)   (rad, > 0: the camera stands to image right of V)
    vertical angle = atan2(d . b, d . n)   (rad, > 0: the camera stands below V, image down)
    distance       = |d|                   (m)

with d = p_WC - p_WV. Straight on, both angles are 0. A horizontal flip of the image mirrors
the scene about the image's vertical axis, which negates the lateral angle only.
"""

from __future__ import annotations

import numpy as np

from rgb2dmp.system.projection import project_pixel_to_plane

__all__ = ["VIEW_FEATURE_NAMES", "flip_view_features", "plane_axes", "view_features"]

VIEW_FEATURE_NAMES = ("lateral_angle_rad", "vertical_angle_rad", "distance_m")


def _rotation_and_position(X_WC) -> tuple[np.ndarray, np.ndarray]:
    if hasattr(X_WC, "rotation"):
        return X_WC.rotation().matrix(), np.asarray(X_WC.translation(), dtype=float)
    m = np.asarray(X_WC, dtype=float)
    if m.shape != (4, 4):
        raise ValueError(f"X_WC must be a RigidTransform or a 4x4 matrix; got shape {m.shape}")
    return m[:3, :3], m[:3, 3]


def plane_axes(X_WC, plane_normal_W) -> tuple[np.ndarray, np.ndarray]:
    """Unit axes (a, b) of the plane aligned with the image: a ~ image right, b ~ image down.

    Args:
        X_WC: the camera pose (RigidTransform or 4x4), Drake camera frame (+x right, +y down).
        plane_normal_W: the plane's normal in world, shape (3,), any non-zero length.

    Raises:
        ValueError: a zero normal, or a camera x axis along the normal (no image-right
            direction in the plane).
    """
    n = np.asarray(plane_normal_W, dtype=float).reshape(-1)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-12:
        raise ValueError(f"plane_normal_W must be a finite non-zero 3-vector; got {n}")
    n = n / np.linalg.norm(n)
    R, _ = _rotation_and_position(X_WC)
    a = R[:, 0] - n * (R[:, 0] @ n)
    if np.linalg.norm(a) < 1e-9:
        raise ValueError("the camera's x axis is along the plane normal: no image-right axis")
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    if b @ R[:, 1] < 0:
        b = -b
    return a, b


def view_features(X_WC, plane_point_W, plane_normal_W) -> np.ndarray:
    """The camera's view of the task plane (see the module docstring).

    Args:
        X_WC: the camera pose (RigidTransform or 4x4 matrix, m).
        plane_point_W: a point of the task plane (m, world), shape (3,).
        plane_normal_W: its normal (world), shape (3,), either sign.

    Returns:
        [lateral angle (rad), vertical angle (rad), distance (m)], shape (3,).

    Raises:
        ValueError: a bad pose or plane; an optical axis that misses the plane (parallel, or
            the plane behind the camera).
    """
    p_WV = project_pixel_to_plane(
        (0.0, 0.0), 1.0, 1.0, 0.0, 0.0, X_WC, plane_point_W, plane_normal_W
    )
    _, p_WC = _rotation_and_position(X_WC)
    d = p_WC - p_WV
    n = np.asarray(plane_normal_W, dtype=float).reshape(-1)
    n = n / np.linalg.norm(n)
    if d @ n < 0:
        n = -n
    a, b = plane_axes(X_WC, n)
    depth = float(d @ n)
    return np.array([np.arctan2(d @ a, depth), np.arctan2(d @ b, depth), np.linalg.norm(d)])


def flip_view_features(features) -> np.ndarray:
    """The view features of the horizontally flipped image: the lateral angle negated.

    Args:
        features: shape (3,) or (N, 3).
    """
    f = np.array(features, dtype=float)
    if f.shape[-1:] != (len(VIEW_FEATURE_NAMES),):
        raise ValueError(f"view features must have shape (..., 3); got {f.shape}")
    f[..., 0] = -f[..., 0]
    return f
