"""Where the camera looks at the task plane from: image-aligned plane axes and view features.

The camera pose X_WC is known at run time (the camera arm's kinematics, the same pose
Algorithm 1 projects with), so a policy may use it beside the image. The view features say
where the camera stands in terms of the image itself:

    foot_x, foot_y  the pixel at which the camera sees its foot F, the point of the task plane
                    nearest the camera centre, normalised as the paths (x / width, y / height;
                    outside [0, 1] when F is out of view)
    distance        the camera centre's distance to the plane |(p_WC - p_WP) . n| (m)

Straight on, F is at the principal point. A sweep's side that depends on the camera's side of
the stem (the demonstrator's rule "camera": the camera's lateral angle about the stem beyond a
margin) is then a comparison of two pixels: the stem's and the foot's (to first order
u_stem < foot_x - fx * tan(margin)). A geometric augmentation H of the image moves both pixels
alike, so the features of an augmented image are the foot pixel mapped by H (`augment_view`)
and the comparison keeps its answer.
"""

from __future__ import annotations

import numpy as np

from rgb2dmp.system.pinhole import check_pose, project_world_to_pixel

__all__ = ["VIEW_FEATURE_NAMES", "augment_view", "plane_axes", "view_features"]

VIEW_FEATURE_NAMES = ("foot_x", "foot_y", "distance_m")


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
    R, _ = check_pose(X_WC)
    a = R[:, 0] - n * (R[:, 0] @ n)
    if np.linalg.norm(a) < 1e-9:
        raise ValueError("the camera's x axis is along the plane normal: no image-right axis")
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    if b @ R[:, 1] < 0:
        b = -b
    return a, b


def view_features(X_WC, intrinsics, image_size_wh, plane_point_W, plane_normal_W) -> np.ndarray:
    """The camera's view of the task plane (see the module docstring).

    Args:
        X_WC: the camera pose (RigidTransform or 4x4 matrix, m), Drake camera frame.
        intrinsics: (fx, fy, cx, cy) in pixels of the image.
        image_size_wh: (width, height) of the image in pixels.
        plane_point_W: a point of the task plane (m, world), shape (3,).
        plane_normal_W: its normal (world), shape (3,), either sign.

    Returns:
        [foot_x / width, foot_y / height, distance (m)], shape (3,).

    Raises:
        ValueError: a bad pose, plane, intrinsics or size; a foot the camera cannot see (the
            plane behind or edge-on to the camera).
    """
    w, h = (float(v) for v in image_size_wh)
    if not (np.isfinite(w) and np.isfinite(h) and w > 0 and h > 0):
        raise ValueError(f"image_size_wh must be (width, height) > 0; got {image_size_wh}")
    R, p_WC = check_pose(X_WC)
    p0 = np.asarray(plane_point_W, dtype=float).reshape(-1)
    n = np.asarray(plane_normal_W, dtype=float).reshape(-1)
    if p0.shape != (3,) or n.shape != (3,) or not np.all(np.isfinite(np.r_[p0, n])):
        raise ValueError(f"the plane must be finite 3-vectors; got {p0}, {n}")
    if np.linalg.norm(n) < 1e-12:
        raise ValueError("plane_normal_W must be non-zero")
    n = n / np.linalg.norm(n)
    signed = float((p_WC - p0) @ n)
    p_WF = p_WC - signed * n
    depth = (R.T @ (p_WF - p_WC))[2]
    if not depth > 1e-6 * max(abs(signed), 1e-12):
        raise ValueError(
            "the camera does not see its foot on the task plane (the plane is behind or "
            "edge-on to the camera)"
        )
    u, v = project_world_to_pixel(p_WF, *intrinsics, X_WC)
    return np.array([u / w, v / h, abs(signed)])


def augment_view(features, H, image_size_wh) -> np.ndarray:
    """The view features of an image warped by the homography H (source -> augmented pixels,
    same image size): the foot pixel mapped by H, the distance kept.

    Args:
        features: shape (3,) (see `view_features`).
        H: 3 x 3 homography.
        image_size_wh: (width, height) in pixels.
    """
    f = np.asarray(features, dtype=float).reshape(-1)
    if f.shape != (len(VIEW_FEATURE_NAMES),):
        raise ValueError(f"view features must have shape (3,); got {np.shape(features)}")
    w, h = (float(v) for v in image_size_wh)
    q = np.asarray(H, dtype=float) @ np.array([f[0] * w, f[1] * h, 1.0])
    if not abs(q[2]) > 1e-12:
        raise ValueError("H maps the camera's foot pixel to infinity")
    return np.array([q[0] / q[2] / w, q[1] / q[2] / h, f[2]])
