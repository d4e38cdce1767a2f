"""Grasp paths from the scene's ground truth: the `straight` baseline and the demonstrator.

Both plan a straight planar path of the tool frame (the finger tips' centre,
`rgb2dmp.diagrams.station.grippers`) on the table top and a constant yaw, and hand it to the grasp
diagram as the 3-DoF DMP weights of its image path (`grasp_weights`), through a
`FixedWeightsPolicy`:

- ``straight``: approach the target's centre along the direction from the tool arm's base,
  the gripper aligned with the approach, starting `START_CLEARANCE` from the target's footprint;
  whatever stands in the way is pushed.
- ``demonstrator``: the approach direction, within +-`MAX_YAW_DEG` of the arm's, whose swept
  corridor (the gripper's footprint from the path's start back to the wrist, out to the path's
  end) keeps the most clearance from the other objects; a box is approached along one of its
  axes so that the fingers close across a side that fits the opening. Its path starts further
  out (`PUSH_RUN`), so the corridor's neighbours are pushed aside before the fingers close.

The grasp ends with the target's centre between the pad centres (`PAD_SETBACK` behind the tips).
"""

from __future__ import annotations

import numpy as np

from rgb2dmp.diagrams.episodes.fixed_weights_policy import weights_from_pixel_path
from rgb2dmp.diagrams.station.grippers import GRIPPER_HALF_WIDTH, GRIPPER_LENGTH, PAD_SETBACK
from rgb2dmp.system.grasp_geometry import world_yaw_to_image
from rgb2dmp.system.pinhole import intrinsics_from_camera_info, project_world_to_pixel

__all__ = [
    "GRASP_POLICIES",
    "demonstrator_grasp",
    "grasp_weights",
    "plan_grasp",
    "straight_grasp",
]

GRASP_POLICIES = ("straight", "demonstrator")
"""The ground-truth grasp policies."""

START_CLEARANCE = 0.03
"""The straight path starts this far (m) from the target's footprint."""

PUSH_RUN = 0.10
"""The demonstrator's path starts this far (m) from the target's footprint."""

MAX_YAW_DEG = 70.0
"""The demonstrator's approach stays within this of the direction from the arm's base."""

N_PATH_POINTS = 50


def grasp_weights(p_W_xy, yaw_W, X_WC, camera_info, n_kernels: int = 10) -> np.ndarray:
    """3-DoF DMP weights of a tool path on the table top.

    Args:
        p_W_xy: the tool frame's path, shape (N, 3) (m, world, on the table top).
        yaw_W: its world yaws (rad), shape (N,).
        X_WC: the camera pose (RigidTransform).
        camera_info: the camera's CameraInfo.
        n_kernels: K.

    Returns:
        W, shape (3, K): x / width, y / height, image yaw / 2 pi.
    """
    intrinsics = intrinsics_from_camera_info(camera_info)
    px = project_world_to_pixel(np.asarray(p_W_xy, dtype=float), *intrinsics, X_WC)
    yaw_C = world_yaw_to_image(np.asarray(yaw_W, dtype=float), X_WC.rotation().matrix())
    return weights_from_pixel_path(
        np.column_stack([px, yaw_C]), (camera_info.width(), camera_info.height()), n_kernels
    )


def _line(centre_xy, yaw: float, start_distance: float, top_z: float):
    """(path, yaws): the tips from `start_distance` before `centre_xy` to PAD_SETBACK past it."""
    a = np.array([np.cos(yaw), np.sin(yaw)])
    u = np.linspace(-start_distance, PAD_SETBACK, N_PATH_POINTS)
    xy = np.asarray(centre_xy)[None, :] + u[:, None] * a[None, :]
    return np.column_stack([xy, np.full(N_PATH_POINTS, top_z)]), np.full(N_PATH_POINTS, yaw)


def straight_grasp(scene, base_xy):
    """The baseline: (path, yaws) from the direction of the arm's base `base_xy` (m)."""
    target = scene.target
    c = target.pose.translation()[:2]
    d = c - np.asarray(base_xy, dtype=float)
    yaw = float(np.arctan2(d[1], d[0]))
    return _line(c, yaw, target.footprint_radius + START_CLEARANCE, scene.table_top_z)


def _clearance(scene, centre_xy, yaw: float, start_distance: float) -> float:
    """The smallest gap (m) between another object's footprint and the gripper's corridor."""
    a = np.array([np.cos(yaw), np.sin(yaw)])
    n = np.array([-a[1], a[0]])
    back, front = -start_distance - GRIPPER_LENGTH, PAD_SETBACK
    gaps = []
    for item in scene.objects:
        if item.name == scene.target_name:
            continue
        d = item.pose.translation()[:2] - centre_xy
        along, across = float(d @ a), float(d @ n)
        # Signed distance from the object's centre to the rectangle [back, front] x [-w, w].
        dx, dy = max(back - along, along - front), abs(across) - GRIPPER_HALF_WIDTH
        outside = float(np.hypot(max(dx, 0.0), max(dy, 0.0)))
        gaps.append((outside if outside > 0 else max(dx, dy)) - item.footprint_radius)
    return min(gaps, default=np.inf)


def _candidate_yaws(scene, base_yaw: float) -> np.ndarray:
    """Approach yaws (rad) within MAX_YAW_DEG of `base_yaw`: every 10 degrees, or for a box
    its axes (across its short side first)."""
    limit = np.deg2rad(MAX_YAW_DEG)
    target = scene.target
    if target.kind != "box":
        return base_yaw + np.deg2rad(np.arange(-MAX_YAW_DEG, MAX_YAW_DEG + 1e-9, 10.0))
    box_yaw = float(target.pose.rotation().ToRollPitchYaw().yaw_angle())
    size = target.dims["size"]
    # Approaching along the box's x axis closes the fingers across its y side.
    along_x = [box_yaw + k * np.pi for k in range(-2, 3)]
    along_y = [box_yaw + np.pi / 2 + k * np.pi for k in range(-2, 3)]
    order = along_x + along_y if size[1] <= size[0] else along_y + along_x
    yaws = [y for y in order if abs(np.angle(np.exp(1j * (y - base_yaw)))) <= limit]
    return base_yaw + np.angle(np.exp(1j * (np.array(yaws) - base_yaw)))


def demonstrator_grasp(scene, base_xy):
    """The demonstrator's (path, yaws): the candidate approach with the most clearance."""
    target = scene.target
    c = target.pose.translation()[:2]
    d = c - np.asarray(base_xy, dtype=float)
    base_yaw = float(np.arctan2(d[1], d[0]))
    start = target.footprint_radius + PUSH_RUN
    yaws = _candidate_yaws(scene, base_yaw)
    if len(yaws) == 0:  # a box whose axes are all beyond the range: the nearest direction
        yaws = np.array([base_yaw])
    # The most clearance; ties (within 5 mm) go to the earlier candidate.
    scores = np.array([_clearance(scene, c, y, start) for y in yaws])
    best = int(np.flatnonzero(scores >= scores.max() - 0.005)[0])
    return _line(c, float(yaws[best]), start, scene.table_top_z)


def plan_grasp(name: str, scene, base_xy, X_WC, camera_info, n_kernels: int = 10) -> np.ndarray:
    """The weights (3, K) of ground-truth policy `name` (one of GRASP_POLICIES) on `scene`.

    Raises:
        ValueError: an unknown name.
    """
    planners = {"straight": straight_grasp, "demonstrator": demonstrator_grasp}
    if name not in planners:
        raise ValueError(f"name must be one of {GRASP_POLICIES}; got {name!r}")
    path, yaws = planners[name](scene, base_xy)
    return grasp_weights(path, yaws, X_WC, camera_info, n_kernels)
