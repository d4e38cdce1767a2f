"""From a path point in world to the tool arm's desired pose: approach, follow, hold.

The tool first reaches the DMP's initial point with a pre-planned fifth-order (minimum-jerk)
polynomial approach, then follows the projected DMP path, then holds its last point. The
approach passes through a stand-off point in front of the task plane so that the tool enters
the plane along its normal instead of sweeping through the scene on its way.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from rgb2dmp.system.dmp_path import (
    DEFAULT_KERNEL_WIDTH_FACTOR,
    check_weights,
    kernel_centers,
    kernel_matrix,
)


def quintic_blend(u):
    """Minimum-jerk blend 10u^3 - 15u^4 + 6u^5 of u clamped to [0, 1]: zero rate at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def approach_position(t, p_start_W, p_target_W, plane_normal_W, t_begin, duration, standoff):
    """Tool position (m, world) at time t (s) of the two-segment approach.

    Segment 1 (first 70 % of `duration`): p_start -> p_target + standoff * n; segment 2: along
    -n into p_target. Both are quintic blends; before t_begin the tool holds p_start, after
    t_begin + duration it is at p_target.
    """
    p_start_W = np.asarray(p_start_W, dtype=float)
    p_target_W = np.asarray(p_target_W, dtype=float)
    p_pre_W = p_target_W + standoff * np.asarray(plane_normal_W, dtype=float)
    u = (t - t_begin) / duration
    split = 0.7
    if u < split:
        return p_start_W + (p_pre_W - p_start_W) * quintic_blend(u / split)
    return p_pre_W + (p_target_W - p_pre_W) * quintic_blend((u - split) / (1.0 - split))


def tool_rotation(z_axis_W, motion_direction_W) -> RotationMatrix:
    """Tool orientation R_WT: z along `z_axis_W` (the camera's optical axis), y along the
    motion direction projected normal to z. The unveiling gripper spaces its two fingers along
    tool y, so they travel one behind the other with their faces normal to the motion (measured
    by the demonstrator: 20 of 24 nominal sweeps succeed this way, 12 of 24 with the pair
    turned across the motion).

    Raises:
        ValueError: if the motion direction is (nearly) parallel to the z axis or zero.
    """
    z = np.asarray(z_axis_W, dtype=float)
    z = z / np.linalg.norm(z)
    d = np.asarray(motion_direction_W, dtype=float)
    d = d - z * (d @ z)
    norm = np.linalg.norm(d)
    if not np.isfinite(norm) or norm < 1e-9:
        raise ValueError(
            f"motion_direction_W {motion_direction_W} has no component normal to the tool axis"
        )
    y = d / norm
    x = np.cross(y, z)
    return RotationMatrix(np.column_stack([x, y, z]))


class PathEndpoints(LeafSystem):
    """The start W phi(0) and end W phi(1) of the reparameterised path y_s = W phi(s).

    Input port: weights (n_dofs * n_kernels, row-major W). Output ports: start, end (n_dofs).
    """

    def __init__(
        self, n_dofs: int, n_kernels: int, kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR
    ):
        super().__init__()
        kernel_centers(n_kernels)  # validates K
        if n_dofs < 1:
            raise ValueError(f"n_dofs must be >= 1; got {n_dofs}")
        self._shape = (n_dofs, n_kernels)
        self._phi_ends = kernel_matrix([0.0, 1.0], n_kernels, kernel_width_factor)
        self._weights = self.DeclareVectorInputPort("weights", BasicVector(n_dofs * n_kernels))
        # Depends on the weights only, so it is not recomputed at every time step.
        only_weights = {self._weights.ticket()}
        self.DeclareVectorOutputPort(
            "start", n_dofs, lambda c, o: self._calc(c, o, 0), prerequisites_of_calc=only_weights
        )
        self.DeclareVectorOutputPort(
            "end", n_dofs, lambda c, o: self._calc(c, o, 1), prerequisites_of_calc=only_weights
        )

    def _calc(self, context, output, column):
        w = check_weights(self._weights.Eval(context).reshape(self._shape))
        output.SetFromVector(w @ self._phi_ends[:, column])


class ApproachThenFollow(LeafSystem):
    """Desired tool pose X_WT: hold, quintic approach to the path's start, follow, hold.

    Input ports:
        p_W_path (3): the projected DMP path point in world (m), followed from
            `follow_start_time` on (the DMP source holds its last point at the end).
        p_W_start, p_W_end (3): the path's first and last points in world (m): the approach
            target and, with the tool axis, the tool orientation.
    Output port:
        X_WT (RigidTransform): desired pose of the tool frame T in world.

    Args:
        X_WT_initial: the tool's pose at t = 0.
        z_axis_W: the tool approach axis in world (the camera's optical axis).
        plane_normal_W: normal of the task plane, pointing towards the robot.
        t_begin, approach_duration: start and length (s) of the approach; the follow phase
            begins at t_begin + approach_duration (feed the same time to the DMP source).
        standoff: distance (m) in front of the plane that the approach passes through.
    """

    def __init__(
        self,
        X_WT_initial: RigidTransform,
        z_axis_W,
        plane_normal_W,
        *,
        t_begin: float = 0.5,
        approach_duration: float = 2.0,
        standoff: float = 0.08,
    ):
        super().__init__()
        if not np.isfinite(approach_duration) or approach_duration <= 0:
            raise ValueError(f"approach_duration must be > 0 s; got {approach_duration}")
        if not np.isfinite(t_begin) or t_begin < 0:
            raise ValueError(f"t_begin must be >= 0 s; got {t_begin}")
        n = np.asarray(plane_normal_W, dtype=float)
        if n.shape != (3,) or not np.isfinite(n).all() or np.linalg.norm(n) < 1e-9:
            raise ValueError(f"plane_normal_W must be a non-zero 3-vector; got {plane_normal_W}")
        self._X_WT_initial = RigidTransform(X_WT_initial)
        self._z_W = np.asarray(z_axis_W, dtype=float)
        self._n_W = n / np.linalg.norm(n)
        self._t_begin = float(t_begin)
        self._duration = float(approach_duration)
        self._standoff = float(standoff)
        self._path = self.DeclareVectorInputPort("p_W_path", BasicVector(3))
        self._start = self.DeclareVectorInputPort("p_W_start", BasicVector(3))
        self._end = self.DeclareVectorInputPort("p_W_end", BasicVector(3))
        # Depends on the endpoints only (they change once per image), not on the time: the
        # pose itself is evaluated at every IK step.
        self._rotation = self.DeclareCacheEntry(
            description="tool rotation R_WT for the start -> end direction",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(RotationMatrix()),
                calc=self._calc_rotation,
            ),
            prerequisites_of_calc={self._start.ticket(), self._end.ticket()},
        )
        self.DeclareAbstractOutputPort(
            "X_WT", lambda: AbstractValue.Make(RigidTransform()), self._calc_pose
        )

    @property
    def follow_start_time(self) -> float:
        """Time (s) at which the follow phase (the DMP) begins."""
        return self._t_begin + self._duration

    def _calc_rotation(self, context, value):
        p_start = self._start.Eval(context)
        value.set_value(tool_rotation(self._z_W, self._end.Eval(context) - p_start))

    def _calc_pose(self, context, output):
        t = context.get_time()
        if t <= self._t_begin:
            output.set_value(self._X_WT_initial)
            return
        R_target = self._rotation.Eval(context)
        if t >= self.follow_start_time:
            output.set_value(RigidTransform(R_target, self._path.Eval(context)))
            return
        p = approach_position(
            t,
            self._X_WT_initial.translation(),
            self._start.Eval(context),
            self._n_W,
            self._t_begin,
            self._duration,
            self._standoff,
        )
        u = quintic_blend((t - self._t_begin) / self._duration)
        q0 = self._X_WT_initial.rotation().ToQuaternion()
        q = q0.slerp(u, R_target.ToQuaternion())
        output.set_value(RigidTransform(RotationMatrix(q), p))
