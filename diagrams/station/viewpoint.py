"""Where the camera arm holds the camera: the viewpoint's pose, its IK, and which viewpoint.

Viewpoints (world W, metres, degrees): the camera looks at the view centre p_WV on the task plane.
Untilted, its optical axis (camera +z) is the plane's inward normal -n, image x is to the right and
image y is down (world -z for a vertical plane). A tilt turns the camera about p_WV: first by
``pitch_deg`` about the camera's horizontal x-axis (positive: the camera moves up and looks down),
then by ``yaw_deg`` about the world vertical (positive: the optical axis turns from +x towards +y,
counter-clockwise seen from above). The camera stays ``distance`` from p_WV along its optical axis.

An episode's viewpoint is "default" (the demos' viewpoint: DEFAULT_DISTANCE, image plane parallel
to the task plane) or "random": per scene seed (`random_viewpoint`) the distance uniformly in
DISTANCE_RANGE and the yaw and pitch tilts uniformly in +-MAX_TILT_DEG; a draw the camera arm
cannot reach is redrawn from the same stream (`build_at_viewpoint`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict
from typing import TYPE_CHECKING, TypeVar

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import Context

from rgb2dmp.diagrams.station.arm_models import ArmModel, SolveArmIk, ik_seeds
from rgb2dmp.diagrams.station.scenario import Scenario, ViewpointConfig
from rgb2dmp.system.errors import InputError

if TYPE_CHECKING:
    from rgb2dmp.diagrams.station.station import StationInfo

__all__ = [
    "DEFAULT_DISTANCE",
    "DEFAULT_N_W",
    "DEFAULT_P_WV",
    "DISTANCE_RANGE",
    "MAX_TILT_DEG",
    "VIEWPOINTS",
    "build_at_viewpoint",
    "plane_rotation",
    "random_viewpoint",
    "SetViewpoint",
    "SolveScenarioViewpoint",
    "SolveViewpoint",
    "UnreachableViewpointError",
    "viewpoint_pose",
]

T = TypeVar("T")

DEFAULT_P_WV = np.array([0.0, 0.0, 1.0])
"""View centre on the vine plane, and SolveViewpoint's default (m, world)."""

DEFAULT_N_W = np.array([-1.0, 0.0, 0.0])
"""The vine plane's normal towards the robots, and SolveViewpoint's default."""

VIEWPOINTS = ("default", "random")

MAX_TILT_DEG = 10.0
"""Largest yaw and pitch tilt of a random viewpoint (degrees).

Why 10: beyond it, a camera turned towards the tool arm's side (yaw > 0, pitch < 0) sees the
tool arm's links pass in front of the lens while the gripper holds the leaves (at yaw +13,
pitch -14 deg the arm covers the whole image at the end, whatever the policy): the success
would measure the station's layout, not the policy."""

DEFAULT_DISTANCE = 0.68
"""The demos' camera distance (m)."""

DISTANCE_RANGE = (0.5, 1.0)
"""Random viewpoint distances (m), the camera arm's range."""

_VIEWPOINT_STREAM = 0x56494557  # "VIEW": the viewpoint's random stream, apart from the scene's.
_MAX_VIEWPOINT_DRAWS = 8


def plane_rotation(n_W: Sequence[float]) -> RotationMatrix:
    """R_WC of a camera (or tool) looking into a plane with unit normal `n_W`, untilted.

    Camera z = -n (into the plane); camera y (image down) is world -z projected onto the plane,
    or, for a near-horizontal plane, world -x projected (the image bottom towards the robots);
    camera x = y × z (image right).

    Args:
        n_W: the plane's normal in world, pointing towards the robots (normalised here).

    Raises:
        ValueError: `n_W` is not a finite non-zero 3-vector.
    """
    n = np.asarray(n_W, dtype=float).reshape(-1)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
        raise ValueError(f"n_W must be a finite non-zero 3-vector, got {n_W!r}")
    n = n / np.linalg.norm(n)
    z = -n
    down = np.array([0.0, 0.0, -1.0]) if abs(n[2]) < 0.9 else np.array([-1.0, 0.0, 0.0])
    y = down - np.dot(down, z) * z
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    return RotationMatrix(np.column_stack([x, y, z]))


def viewpoint_pose(
    distance: float,
    yaw_deg: float,
    pitch_deg: float,
    p_WV: Sequence[float],
    n_W: Sequence[float],
) -> RigidTransform:
    """X_WC of the camera for a viewpoint (conventions in the module docstring).

    Args:
        distance: camera to view centre along the optical axis (m), in (0, inf).
        yaw_deg: turn about the world vertical through p_WV (degrees).
        pitch_deg: turn about the camera's x-axis through p_WV (degrees).
        p_WV: the view centre on the task plane (m, world).
        n_W: the task plane's unit normal (world), pointing towards the robots.

    Raises:
        ValueError: a non-finite argument or a non-positive distance.
    """
    if not np.isfinite(distance) or distance <= 0:
        raise ValueError(f"distance must be a positive number of metres, got {distance!r}")
    for name, value in (("yaw_deg", yaw_deg), ("pitch_deg", pitch_deg)):
        if not np.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    p_WV = np.asarray(p_WV, dtype=float).reshape(3)
    R_WC0 = plane_rotation(n_W)
    R_pitch = RotationMatrix.MakeXRotation(-np.deg2rad(pitch_deg))
    R_yaw = RotationMatrix.MakeZRotation(np.deg2rad(yaw_deg))
    R_WC = R_yaw @ R_WC0 @ R_pitch
    p_WC = p_WV - distance * R_WC.col(2)
    return RigidTransform(R_WC, p_WC)


class UnreachableViewpointError(InputError):
    """The camera arm cannot reach a viewpoint (raised by SolveViewpoint, names the viewpoint)."""


def SolveViewpoint(
    arm: ArmModel,
    distance: float,
    yaw_deg: float,
    pitch_deg: float,
    p_WV=DEFAULT_P_WV,
    n_W=DEFAULT_N_W,
    q_seeds=(),
) -> tuple[np.ndarray, RigidTransform]:
    """The camera arm's joint positions for a viewpoint, by InverseKinematics.

    Args:
        arm: the camera arm model (end effector "camera_mount").
        distance: camera to p_WV along the optical axis (m), 0.5 to 1.0.
        yaw_deg, pitch_deg: tilts (degrees, see the module docstring).
        p_WV: view centre (m, world).
        n_W: task-plane normal towards the robots.
        q_seeds: IK seeds (rad), each shape (6,), tried before `ik_seeds`' fixed random ones.

    Returns:
        (q, X_WC): joint positions (rad), shape (6,), and the camera pose.

    Raises:
        ValueError: distance outside [0.5, 1.0] m.
        UnreachableViewpointError: no IK solution (an InputError, so a ValueError; the message
            names the viewpoint).
    """
    if not 0.5 <= distance <= 1.0:
        raise ValueError(f"distance must be in [0.5, 1.0] m, got {distance!r}")
    X_WC = viewpoint_pose(distance, yaw_deg, pitch_deg, p_WV, n_W)
    what = f"viewpoint (distance={distance} m, yaw={yaw_deg} deg, pitch={pitch_deg} deg)"
    try:
        q = SolveArmIk(arm, X_WC, ik_seeds(q_seeds), what)
    except ValueError as err:
        raise UnreachableViewpointError(str(err)) from err
    return q, X_WC


def SolveScenarioViewpoint(
    scenario: Scenario, arm: ArmModel, p_WV, n_W
) -> tuple[np.ndarray, RigidTransform]:
    """(q_camera, X_WC) of scenario.viewpoint looking at `p_WV`, seeded by
    scenario.camera_arm.q_seeds (see SolveViewpoint)."""
    viewpoint = scenario.viewpoint
    return SolveViewpoint(
        arm,
        viewpoint.distance,
        viewpoint.yaw_deg,
        viewpoint.pitch_deg,
        p_WV,
        n_W,
        scenario.camera_arm.q_seeds,
    )


def SetViewpoint(
    info: StationInfo,
    root_context: Context,
    distance: float,
    yaw_deg: float = 0.0,
    pitch_deg: float = 0.0,
) -> RigidTransform:
    """Moves the camera arm to another viewpoint in `root_context` without rebuilding.

    Solves the viewpoint's IK (seeded by the current viewpoint), sets the camera arm's
    commanded state and its positions (so the camera is there at once).

    Args:
        info: the station's info.
        root_context: the root context of the station or of a diagram containing it (modified).
        distance, yaw_deg, pitch_deg: the viewpoint (see SolveViewpoint).

    Returns:
        X_WC, the camera pose of the new viewpoint.

    Raises:
        ValueError: as SolveViewpoint.
    """
    seeds = [info.q_camera, *info.scenario.camera_arm.q_seeds]
    q, X_WC = SolveViewpoint(
        info.camera_arm_model, distance, yaw_deg, pitch_deg, info.p_WV, info.n_W, seeds
    )
    source_context = info.camera_arm_source.GetMyMutableContextFromRoot(root_context)
    info.camera_arm_source.get_mutable_source_value(source_context).set_value(np.r_[q, np.zeros(6)])
    plant_context = info.plant.GetMyMutableContextFromRoot(root_context)
    info.plant.SetPositions(plant_context, info.camera_arm, q)
    info.plant.SetVelocities(plant_context, info.camera_arm, np.zeros(6))
    return X_WC


def random_viewpoint(seed: int, draw: int = 0) -> ViewpointConfig:
    """The `draw`-th random viewpoint of scene `seed` (same seed and draw, same viewpoint).

    Returns:
        distance in DISTANCE_RANGE (m, rounded to 0.1 mm), yaw and pitch in [-MAX_TILT_DEG,
        MAX_TILT_DEG] degrees (rounded to 0.001).
    """
    rng = np.random.default_rng([_VIEWPOINT_STREAM, int(seed)])
    values = rng.uniform(
        [DISTANCE_RANGE[0], -MAX_TILT_DEG, -MAX_TILT_DEG],
        [DISTANCE_RANGE[1], MAX_TILT_DEG, MAX_TILT_DEG],
        size=(int(draw) + 1, 3),
    )[-1]
    return ViewpointConfig(
        distance=round(float(values[0]), 4),
        yaw_deg=round(float(values[1]), 3),
        pitch_deg=round(float(values[2]), 3),
    )


def build_at_viewpoint(
    seed: int, viewpoint: str, build: Callable[[ViewpointConfig], T]
) -> tuple[T, dict]:
    """``build(viewpoint)`` for a scene's viewpoint, redrawing unreachable random viewpoints.

    With ``viewpoint == "random"``, a draw the camera arm cannot reach (`build` raises
    UnreachableViewpointError) is replaced by the seed's next draw, up to
    _MAX_VIEWPOINT_DRAWS draws; the default viewpoint is built as it is.

    Args:
        seed: the scene seed (it seeds the random draws).
        viewpoint: one of VIEWPOINTS.
        build: builds from a ViewpointConfig (a diagram, or a whole demonstration).

    Returns:
        (build's value, the viewpoint used: {"distance", "yaw_deg", "pitch_deg", "draws"}).

    Raises:
        InputError: an unknown `viewpoint`.
        ValueError: from `build`; the last draw's UnreachableViewpointError when none is
            reachable.
    """
    if viewpoint not in VIEWPOINTS:
        raise InputError(f"viewpoint must be one of {VIEWPOINTS}; got {viewpoint!r}")
    if viewpoint == "default":
        config = ViewpointConfig(distance=DEFAULT_DISTANCE)
        return build(config), {**asdict(config), "draws": 1}
    for draw in range(_MAX_VIEWPOINT_DRAWS):
        config = random_viewpoint(seed, draw)
        try:
            return build(config), {**asdict(config), "draws": draw + 1}
        except UnreachableViewpointError:
            if draw + 1 == _MAX_VIEWPOINT_DRAWS:
                raise
