"""Image plane -> task plane (the paper's Algorithm 1, `rgb2dmp.system.pinhole`) as a Drake
system."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from rgb2dmp.system.pinhole import (
    check_intrinsics,
    check_plane,
    check_pose,
    intrinsics_from_camera_info,
    project_pixel_to_plane,
)

__all__ = ["ImageToPlaneProjection"]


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

    A ray parallel to the plane, or a plane behind the camera, raises ValueError when the output
    is evaluated.
    """

    def __init__(self, fx, fy, cx, cy, plane_point_W, plane_normal_W, X_WC=None):
        super().__init__()
        self._intrinsics = check_intrinsics(fx, fy, cx, cy)
        self._p0, self._n = check_plane(plane_point_W, plane_normal_W)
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
    def FromCameraInfo(cls, camera_info, plane_point_W, plane_normal_W, X_WC=None):
        """Builds the system with the intrinsics of a pydrake CameraInfo."""
        return cls(
            *intrinsics_from_camera_info(camera_info), plane_point_W, plane_normal_W, X_WC=X_WC
        )

    def _CalcPoint(self, context, output: BasicVector) -> None:
        X_WC = self._X_WC if self._X_WC_port is None else self._X_WC_port.Eval(context)
        output.SetFromVector(
            project_pixel_to_plane(
                self._pixel_port.Eval(context), *self._intrinsics, X_WC, self._p0, self._n
            )
        )
