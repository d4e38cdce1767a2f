"""The pinhole camera and the paper's Algorithm 1 (image plane -> task plane), in numpy.

Camera model: Drake's pinhole `CameraInfo` (the OpenCV model). In the camera frame C, +z is the
optical axis (forward), +x points right in the image and +y down. A point p_C projects to the
pixel (u, v) = (fx x / z + cx, fy y / z + cy), with (u, v) in pixels, measured as Drake's
intrinsic matrix K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] measures them.

Pixel centres (measured on Drake 1.51.1 with RenderEngineVtk, see tests/test_projection.py): the
pixel in row v, column u of a rendered image is centred at (u + 0.5, v + 0.5) in these
coordinates, although CameraInfo's documentation places it at (u, v). Back-project image content
found at integer pixel indices with 0.5 added.

Algorithm 1: the pixel defines the ray p_WC + lambda R_WC K^-1 [u, v, 1]^T, lambda > 0; the
point returned is the ray's intersection with the task plane {p : n . (p - p_0) = 0}.
`rgb2dmp.system.projection` wraps it as a Drake system.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "check_intrinsics",
    "check_plane",
    "check_pose",
    "intrinsics_from_camera_info",
    "project_pixel_to_plane",
    "project_pixel_to_plane_with_camera_info",
    "project_world_to_pixel",
]

# A ray whose direction makes |cos| below this with the plane normal counts as parallel.
PARALLEL_TOL = 1e-9


def check_intrinsics(fx, fy, cx, cy) -> tuple[float, float, float, float]:
    out = []
    for name, v in (("fx", fx), ("fy", fy), ("cx", cx), ("cy", cy)):
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a finite number of pixels; got {v!r}") from None
        if not np.isfinite(v):
            raise ValueError(f"{name} must be a finite number of pixels; got {v}")
        if name in ("fx", "fy") and v <= 0:
            raise ValueError(f"{name} (focal length) must be > 0 pixels; got {v}")
        out.append(v)
    return tuple(out)


def check_pose(X_WC) -> tuple[np.ndarray, np.ndarray]:
    """Returns (R_WC, p_WC) from a RigidTransform (anything with GetAsMatrix4: rigid by
    construction, so not checked again; this runs at every projection) or a checked 4x4
    homogeneous matrix."""
    if hasattr(X_WC, "GetAsMatrix4"):
        m = X_WC.GetAsMatrix4()
        return m[:3, :3], m[:3, 3]
    m = np.asarray(X_WC, dtype=float)
    if m.shape != (4, 4):
        raise ValueError(f"X_WC must be a RigidTransform or a 4x4 matrix; got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError("X_WC contains non-finite values (NaN or inf)")
    r = m[:3, :3]
    if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0], atol=1e-12):
        raise ValueError(f"X_WC's last row must be [0, 0, 0, 1]; got {m[3]}")
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-9) or np.linalg.det(r) < 0:
        raise ValueError("X_WC's upper-left 3x3 block must be a rotation matrix")
    return r, m[:3, 3]


def _check_vector3(name: str, v) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,):
        raise ValueError(f"{name} must have shape (3,); got {np.shape(v)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains non-finite values (NaN or inf)")
    return a


def check_plane(plane_point_W, plane_normal_W) -> tuple[np.ndarray, np.ndarray]:
    p0 = _check_vector3("plane_point_W", plane_point_W)
    n = _check_vector3("plane_normal_W", plane_normal_W)
    norm = np.linalg.norm(n)
    if norm < 1e-12:
        raise ValueError(f"plane_normal_W must be a non-zero vector; got {n}")
    return p0, n / norm


def _check_points(name: str, value, dim: int) -> tuple[np.ndarray, bool]:
    """Points of shape (dim,) or (N, dim) as (N, dim) floats, and whether one was given."""
    points = np.asarray(value, dtype=float)
    single = points.ndim == 1
    points = np.atleast_2d(points)
    if points.ndim != 2 or points.shape[1] != dim:
        raise ValueError(f"{name} must have shape ({dim},) or (N, {dim}); got {np.shape(value)}")
    if not np.all(np.isfinite(points)):
        raise ValueError(f"{name} contains non-finite values (NaN or inf)")
    return points, single


def project_pixel_to_plane(
    pixel_xy, fx, fy, cx, cy, X_WC, plane_point_W, plane_normal_W
) -> np.ndarray:
    """Algorithm 1: the world point on the task plane seen at image pixel(s) pixel_xy.

    Args:
        pixel_xy: image coordinates (x to the right, y down) in pixels, shape (2,) or (N, 2).
        fx, fy: focal lengths (pixels), > 0.
        cx, cy: principal point (pixels).
        X_WC: pose of the camera frame C in world W (Drake convention: +z forward, +x right,
            +y down), a RigidTransform or a 4x4 homogeneous matrix.
        plane_point_W: a point of the task plane in W (m), shape (3,).
        plane_normal_W: the plane's normal in W, shape (3,), any non-zero length.

    Returns:
        p_W (m): shape (3,) for one pixel, (N, 3) for N pixels.

    Raises:
        ValueError: bad arguments; a ray parallel to the plane; a plane behind the camera
            (the intersection is not in front of it).
    """
    fx, fy, cx, cy = check_intrinsics(fx, fy, cx, cy)
    R_WC, p_WC = check_pose(X_WC)
    p0, n = check_plane(plane_point_W, plane_normal_W)
    px, single = _check_points("pixel_xy", pixel_xy, 2)
    ray_C = np.column_stack([(px[:, 0] - cx) / fx, (px[:, 1] - cy) / fy, np.ones(len(px))])
    ray_W = ray_C @ R_WC.T  # (N, 3)
    denom = ray_W @ n
    parallel = np.abs(denom) < PARALLEL_TOL * np.linalg.norm(ray_W, axis=1)
    if np.any(parallel):
        raise ValueError(
            f"the ray of pixel_xy {px[np.argmax(parallel)]} is parallel to the task plane; "
            "it never meets it"
        )
    lam = ((p0 - p_WC) @ n) / denom
    behind = lam <= 0
    if np.any(behind):
        raise ValueError(
            f"the task plane is behind the camera for pixel_xy {px[np.argmax(behind)]} "
            "(the ray meets it at or behind the camera centre)"
        )
    p_W = p_WC[None, :] + lam[:, None] * ray_W
    return p_W[0] if single else p_W


def project_world_to_pixel(p_W, fx, fy, cx, cy, X_WC) -> np.ndarray:
    """The pinhole model: pixel(s) (x, y) at which world point(s) p_W appear.

    Args:
        p_W: points in W (m), shape (3,) or (N, 3); each must be in front of the camera.
        fx, fy, cx, cy: intrinsics (pixels).
        X_WC: camera pose, as in `project_pixel_to_plane`.

    Returns:
        Pixels, shape (2,) or (N, 2).
    """
    fx, fy, cx, cy = check_intrinsics(fx, fy, cx, cy)
    R_WC, p_WC = check_pose(X_WC)
    p, single = _check_points("p_W", p_W, 3)
    p_C = (p - p_WC) @ R_WC  # rows: R_CW (p - p_WC)
    if np.any(p_C[:, 2] <= 0):
        raise ValueError("p_W must lie in front of the camera (z_C > 0)")
    px = np.column_stack([fx * p_C[:, 0] / p_C[:, 2] + cx, fy * p_C[:, 1] / p_C[:, 2] + cy])
    return px[0] if single else px


def intrinsics_from_camera_info(camera_info) -> tuple[float, float, float, float]:
    """(fx, fy, cx, cy) in pixels from a pydrake.systems.sensors.CameraInfo."""
    for attr in ("focal_x", "focal_y", "center_x", "center_y"):
        if not callable(getattr(camera_info, attr, None)):
            raise ValueError(f"camera_info must be a CameraInfo; got {type(camera_info).__name__}")
    return (
        camera_info.focal_x(),
        camera_info.focal_y(),
        camera_info.center_x(),
        camera_info.center_y(),
    )


def project_pixel_to_plane_with_camera_info(
    pixel_xy, camera_info, X_WC, plane_point_W, plane_normal_W
) -> np.ndarray:
    """`project_pixel_to_plane` with the intrinsics of a Drake CameraInfo."""
    return project_pixel_to_plane(
        pixel_xy, *intrinsics_from_camera_info(camera_info), X_WC, plane_point_W, plane_normal_W
    )
