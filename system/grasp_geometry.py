"""Planar grasps on a horizontal table: the gripper's yaw in the image and in the world.

A planar grasp keeps the gripper's approach axis horizontal (parallel to the table, world z up)
and its fingers closing in the horizontal plane. Its yaw is the approach axis's direction:

- in the image, ``yaw_C`` (rad) from image +x towards image +y (``atan2(dy, dx)`` in pixels,
  y down); the grasp DMP's third row is ``yaw_C / (2 pi)``;
- in the world, ``yaw_W`` (rad) about world +z from world +x.

The image direction (cos, sin) is the camera-frame direction (cos, sin, 0) (Drake camera frame:
x right, y down); rotated by R_WC and projected on the table plane it gives the world direction.
The mapping is linear in (cos, sin): d_W = M (cos, sin) with M the world-xy rows of R_WC's first
two columns, so the inverse is exact wherever M is invertible (the camera not looking along the
table). Numpy only.
"""

from __future__ import annotations

import numpy as np

__all__ = ["image_yaw_to_world", "planar_tool_rotation", "world_yaw_to_image"]


def _plane_map(R_WC) -> np.ndarray:
    """M, shape (2, 2): camera-frame (x, y) directions -> world (x, y) directions."""
    R = np.asarray(R_WC, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ValueError(f"R_WC must be a finite 3 x 3 rotation; got shape {R.shape}")
    M = R[:2, :2]
    if abs(np.linalg.det(M)) < 1e-6:
        raise ValueError("R_WC: the camera looks along the table plane; no yaw mapping")
    return M


def image_yaw_to_world(yaw_C, R_WC) -> np.ndarray:
    """World yaw(s) (rad) of image yaw(s) `yaw_C` (rad), any shape, through the camera's R_WC.

    The result is continuous along a continuous `yaw_C` (not folded into (-pi, pi]), so a
    path's yaw stays a smooth DoF: a camera looking down mirrors the image (the world yaw
    falls as the image yaw rises, det M < 0), and the offset between the two yaws is
    constant for an untilted camera.
    """
    return _map_yaw(_plane_map(R_WC), yaw_C)


def world_yaw_to_image(yaw_W, R_WC) -> np.ndarray:
    """The inverse of `image_yaw_to_world`: image yaw(s) (rad) of world yaw(s) `yaw_W` (rad)."""
    return _map_yaw(np.linalg.inv(_plane_map(R_WC)), yaw_W)


def _map_yaw(M: np.ndarray, yaw) -> np.ndarray:
    """Direction angle(s) of M (cos, sin), unwrapped around +-yaw (the sign of det M)."""
    yaw = np.asarray(yaw, dtype=float)
    d = np.einsum("ij,j...->i...", M, np.stack([np.cos(yaw), np.sin(yaw)]))
    reference = np.sign(np.linalg.det(M)) * yaw
    return reference + np.angle(np.exp(1j * (np.arctan2(d[1], d[0]) - reference)))


def planar_tool_rotation(yaw_W: float) -> np.ndarray:
    """R_WT, shape (3, 3), of a planar grasp at world yaw `yaw_W` (rad).

    Tool frame T (the gripper's ``tool`` frame): z, the approach axis, horizontal at `yaw_W`;
    y, the fingers' closing axis, horizontal to its left; x = y x z, world down.
    """
    c, s = np.cos(float(yaw_W)), np.sin(float(yaw_W))
    return np.column_stack([[0.0, 0.0, -1.0], [-s, c, 0.0], [c, s, 0.0]])
