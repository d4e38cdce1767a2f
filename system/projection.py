"""Image plane -> task plane (the paper's Algorithm 1, `rgb2dmp.system.pinhole`) as a Drake
system."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from rgb2dmp.system.errors import InputError
from rgb2dmp.system.pinhole import (
    check_intrinsics,
    check_plane,
    check_pose,
    intrinsics_from_camera_info,
    project_pixel_to_plane,
)

__all__ = ["DEFAULT_MAX_DISTANCE", "ImageToPlaneProjection"]

DEFAULT_MAX_DISTANCE = 10.0
"""Farthest point (m from the camera) `ImageToPlaneProjection` outputs by default. The stations'
cameras stand 0.5-1.0 m from their plane, tilted by at most 10 degrees; there a pixel anywhere
within a dataset's path margin (`rgb2dmp.system.sample_kinds.PATH_MARGIN`: half an image beyond
each edge) meets the plane within 2.43 m of the camera (1.0 m, both tilts 10 degrees, an outer
corner of the margin); the UR5 arms reach 0.85 m from their bases. A ray that grazes the plane
meets it arbitrarily far away (5e6 m for a ray 1e-7 rad from a plane 0.5 m off): such a point
is no target."""


class ImageToPlaneProjection(LeafSystem):
    """Algorithm 1 as a system: an image pixel in, the world point on the task plane out.

    Input ports:
        pixel_xy: size 2, pixels (x right, y down).
        X_WC: abstract RigidTransform, the camera pose in world (Drake camera frame
            convention); declared only when no fixed X_WC is given at construction (connect,
            e.g., an RgbdSensor's "body_pose_in_world" when the camera frame is its body).

    Output ports:
        p_W: size 3, m, the point in world.

    Args:
        fx, fy, cx, cy: intrinsics (pixels).
        plane_point_W: a point of the task plane in W (m), shape (3,).
        plane_normal_W: its normal in W, shape (3,).
        X_WC: fixed camera pose (RigidTransform or 4x4); None declares the "X_WC" input.
        max_distance: farthest point it outputs (m from the camera), > 0.

    Evaluating the output raises ValueError for a ray parallel to the plane or a plane behind
    the camera, and InputError (naming the pixel, the distance and the ray's angle to the
    plane) for a ray that meets the plane farther than max_distance from the camera. It raises
    rather than outputting NaN: its callers take the point as the tool's target, and the grasp
    motion's finger command takes an InputError from its path inputs as "no target" (as for a
    policy's non-finite weights, refused by `DmpTrajectorySource`), where a NaN point would
    become a NaN finger command and tool pose.
    """

    def __init__(
        self,
        fx,
        fy,
        cx,
        cy,
        plane_point_W,
        plane_normal_W,
        X_WC=None,
        max_distance: float = DEFAULT_MAX_DISTANCE,
    ):
        super().__init__()
        self._intrinsics = check_intrinsics(fx, fy, cx, cy)
        self._p0, self._n = check_plane(plane_point_W, plane_normal_W)
        if (
            isinstance(max_distance, bool)
            or not isinstance(max_distance, (int, float, np.integer, np.floating))
            or not np.isfinite(max_distance)
            or max_distance <= 0
        ):
            raise InputError(f"max_distance must be a finite distance > 0 m; got {max_distance!r}")
        self._max_distance = float(max_distance)
        self._pixel_port = self.DeclareVectorInputPort("pixel_xy", 2)
        deps = {self._pixel_port.ticket()}
        self._X_WC_port = None
        self._X_WC = None
        if X_WC is None:
            self._X_WC_port = self.DeclareAbstractInputPort(
                "X_WC", AbstractValue.Make(RigidTransform())
            )
            deps.add(self._X_WC_port.ticket())
        else:
            R, p = check_pose(X_WC)
            self._X_WC = np.vstack([np.column_stack([R, p]), [0.0, 0.0, 0.0, 1.0]])
        self.DeclareVectorOutputPort("p_W", 3, self._CalcPoint, prerequisites_of_calc=deps)

    @classmethod
    def FromCameraInfo(cls, camera_info, plane_point_W, plane_normal_W, X_WC=None, **kwargs):
        """Builds the system with the intrinsics of a pydrake CameraInfo (keyword arguments,
        e.g. max_distance, go to the constructor)."""
        return cls(
            *intrinsics_from_camera_info(camera_info),
            plane_point_W,
            plane_normal_W,
            X_WC=X_WC,
            **kwargs,
        )

    def _CalcPoint(self, context, output: BasicVector) -> None:
        X_WC = self._X_WC if self._X_WC_port is None else self._X_WC_port.Eval(context)
        pixel = self._pixel_port.Eval(context)
        p_W = project_pixel_to_plane(pixel, *self._intrinsics, X_WC, self._p0, self._n)
        p_WC = check_pose(X_WC)[1]
        distance = float(np.linalg.norm(p_W - p_WC))
        if distance > self._max_distance:
            # The ray's angle to the plane: sin = (camera's distance to the plane) / distance.
            grazing = np.degrees(np.arcsin(min(1.0, abs((self._p0 - p_WC) @ self._n) / distance)))
            raise InputError(
                f"pixel_xy ({pixel[0]:.1f}, {pixel[1]:.1f}): its ray meets the task plane "
                f"{distance:.3g} m from the camera, beyond max_distance {self._max_distance:g} m "
                f"(the ray is {grazing:.2g} degrees from the plane)"
            )
        output.SetFromVector(p_W)
