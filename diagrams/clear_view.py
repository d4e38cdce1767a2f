"""Clear view: mirror the policy's path when the tool arm holding its end would hide the stem.

The unveil episode ends with the tool arm holding the path's end while the camera measures the
stem. The arm's wrist links lie between the camera and the task plane, beside the tool, so a
path that ends where the wrist then hangs over the stem hides it even when the leaves were swept
off. The policy's path does not see the arm; the robot knows its own geometry. `ClearViewSide`
sits between a policy and the DMP source:

1. for the path W and its mirror image about the vertical image line through the path's start
   (x' = 2 x_start - x, y unchanged, in normalised image coordinates; W phi(0) is the start and
   the kernels sum to 1, so the mirror's weights are 2 x_start - W_x),
2. projects the end onto the task plane (Algorithm 1), puts the tool there as the tool motion
   does (axis along the camera's optical axis, fingers normal to start -> end), solves the tool
   arm's inverse kinematics from its home posture,
3. renders a label image of the tool arm and gripper alone (its own MultibodyPlant and
   SceneGraph, RenderEngineVtk, the camera's intrinsics at the latched pose X_WC) and counts the
   samples of the *stem window* it covers: a strip from the path's start up along world +z
   projected on the plane (STEM_WINDOW_LENGTH_M long, STEM_WINDOW_WIDTH_M wide), where the
   stem is when the path starts at the bunch top as the demonstrations do;
4. outputs the mirror when the path's coverage exceeds MAX_COVERAGE and the mirror's is lower;
   otherwise the path unchanged. Nothing in the scene is read: only the policy's output, the
   camera pose and the robot.

Measured (session 4, the success table's 44 scenes, `rgb2dmp episodes ... --clear-view`): with
the shipped sim Resnet-DMP it mirrors one path (busy scene 6016: visible fraction 0.0 -> 0.91)
and changes nothing else; with the demonstrator none. Most failures are leaves left on the stem,
not the arm (the predicted coverage is 0 for both sides there).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, ValueProducer
from pydrake.systems.sensors import CameraInfo

from rgb2dmp.diagrams.motion import ArmModel, SolveArmIk
from rgb2dmp.diagrams.station import AddArmWithEndEffector
from rgb2dmp.system.dmp import (
    DEFAULT_KERNEL_WIDTH_FACTOR,
    check_weights,
    kernel_matrix,
    mirror_about_start,
)
from rgb2dmp.system.pinhole import (
    intrinsics_from_camera_info,
    project_pixel_to_plane,
    project_world_to_pixel,
)
from rgb2dmp.system.tool_motion import tool_rotation

__all__ = [
    "MAX_COVERAGE",
    "STEM_WINDOW_LENGTH_M",
    "STEM_WINDOW_WIDTH_M",
    "ClearViewSide",
    "MirrorWeights",
]

MAX_COVERAGE = 0.2
"""Largest covered fraction of the stem window that keeps the policy's path: the success
metric fails an episode with more than a fifth of the stem hidden (SUCCESS_VISIBLE_FRACTION)."""

STEM_WINDOW_LENGTH_M = 0.07
"""Length of the stem window above the path's start (m): the scenes' stems are 4-7 cm long
and the demonstrated paths start about 1 cm below a stem's bottom."""

STEM_WINDOW_WIDTH_M = 0.012
"""Width of the stem window (m), about two stem diameters plus the start's imprecision."""

_WINDOW_SAMPLES = (15, 3)
"""Samples of the stem window along and across it."""

_RENDERER = "clear_view"


def MirrorWeights(weights, kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR) -> np.ndarray:
    """The weights of the path mirrored about the vertical image line through its start.

    Args:
        weights: W, shape (2, K), normalised image coordinates (row 0 x, row 1 y).

    Returns:
        W', shape (2, K): x' = 2 x_start - x, y' = y for every phase.
    """
    w = check_weights(np.asarray(weights, dtype=float))
    if w.ndim != 2 or w.shape[0] != 2:
        raise ValueError(f"weights must have shape (2, K); got {w.shape}")
    return mirror_about_start(w, [0], kernel_width_factor)


class ClearViewSide(LeafSystem):
    """Passes a policy's DMP weights on, mirrored when the tool arm would hide the stem.

    See the module docstring for the rule. Evaluated once per new (weights, X_WC): both are
    latched at capture time in the unveil diagram.

    Input ports:
        weights: W flattened row-major, 2 K (normalised image coordinates).
        X_WC: the camera pose at capture time (RigidTransform, abstract).
    Output ports:
        weights: W or its mirror, 2 K.
        decision: [mirrored (0 or 1), coverage of the path, coverage of the mirror]; a
            coverage is the covered fraction of the stem window in [0, 1], inf when the tool
            arm cannot reach the path's end.

    Args:
        tool_arm_model: the tool arm's ArmModel (its frame E is the tool frame, its
            end_effector the gripper drawn with it); used for IK and the self-model.
        q_seed: IK seed (rad), shape (6,): the tool arm's home posture, from which the
            differential IK starts.
        camera_info: the camera's intrinsics (pixels).
        plane_point_W, plane_normal_W: the plane the tool moves in (m, world).
        n_kernels: K.
        up_W: world direction the stems hang from (their bunches hang below).
    """

    def __init__(
        self,
        tool_arm_model: ArmModel,
        q_seed,
        camera_info: CameraInfo,
        plane_point_W,
        plane_normal_W,
        n_kernels: int,
        up_W=(0.0, 0.0, 1.0),
    ):
        super().__init__()
        self._arm_model = tool_arm_model
        self._q_seed = np.asarray(q_seed, dtype=float)
        if self._q_seed.shape != (6,) or not np.all(np.isfinite(self._q_seed)):
            raise ValueError(f"q_seed must be 6 finite joint positions (rad); got {q_seed!r}")
        self._camera_info = camera_info
        self._intrinsics = intrinsics_from_camera_info(camera_info)
        self._plane_point = np.asarray(plane_point_W, dtype=float)
        n = np.asarray(plane_normal_W, dtype=float)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
            raise ValueError(f"plane_normal_W must be a non-zero 3-vector; got {plane_normal_W!r}")
        self._n = n / np.linalg.norm(n)
        up = np.asarray(up_W, dtype=float)
        up = up - self._n * (up @ self._n)
        if np.linalg.norm(up) < 1e-9:
            raise ValueError(f"up_W {up_W} is normal to the task plane")
        self._up = up / np.linalg.norm(up)
        self._shape = (2, int(n_kernels))
        self._phi_ends = kernel_matrix([0.0, 1.0], int(n_kernels))

        # The robot's self-model: the tool arm and its gripper, nothing else.
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        self._arm, _ = AddArmWithEndEffector(
            plant, "tool_arm", tool_arm_model.X_WB, tool_arm_model.end_effector, "tool_gripper"
        )
        plant.Finalize()
        scene_graph.AddRenderer(_RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))
        # MultibodyPlant labels each body's perception geometry with its body index.
        self._robot_labels = np.arange(1, plant.num_bodies())
        self._self_model = builder.Build()
        self._self_context = self._self_model.CreateDefaultContext()
        self._plant, self._scene_graph = plant, scene_graph
        self._camera = ColorRenderCamera(
            RenderCameraCore(_RENDERER, camera_info, ClippingRange(0.01, 10.0), RigidTransform()),
            False,
        )

        self._weights = self.DeclareVectorInputPort("weights", BasicVector(2 * int(n_kernels)))
        self._X_WC = self.DeclareAbstractInputPort("X_WC", AbstractValue.Make(RigidTransform()))
        inputs = {self._weights.ticket(), self._X_WC.ticket()}
        model = AbstractValue.Make((np.zeros(0), np.zeros(3)))
        self._choice = self.DeclareCacheEntry(
            "choice",
            ValueProducer(allocate=model.Clone, calc=self._CalcChoice),
            prerequisites_of_calc=inputs,
        )
        self.DeclareVectorOutputPort(
            "weights",
            BasicVector(2 * int(n_kernels)),
            lambda c, o: o.SetFromVector(self._choice.Eval(c)[0]),
            prerequisites_of_calc={self._choice.ticket()},
        )
        self.DeclareVectorOutputPort(
            "decision",
            BasicVector(3),
            lambda c, o: o.SetFromVector(self._choice.Eval(c)[1]),
            prerequisites_of_calc={self._choice.ticket()},
        )

    def EndConfiguration(self, weights, X_WC: RigidTransform):
        """The tool arm holding the path's end, and the path's start on the plane.

        Args:
            weights: W, shape (2, K), normalised image coordinates.
            X_WC: the camera pose.

        Returns:
            (q, p_start_W): the tool arm's joint positions (rad, shape (6,)), None when it
            cannot reach the end pose; the path's start on the task plane (m, world).
        """
        w = check_weights(np.asarray(weights, dtype=float).reshape(self._shape))
        width, height = self._camera_info.width(), self._camera_info.height()
        ends_px = (w @ self._phi_ends).T * [width, height]
        p_start, p_end = project_pixel_to_plane(
            ends_px, *self._intrinsics, X_WC, self._plane_point, self._n
        )
        X_WT = RigidTransform(tool_rotation(X_WC.rotation().col(2), p_end - p_start), p_end)
        try:
            q = SolveArmIk(self._arm_model, X_WT, [self._q_seed], "the path's end")
        except ValueError:
            q = None
        return q, p_start

    def Coverage(self, weights, X_WC: RigidTransform) -> float:
        """Covered fraction of the stem window with the tool holding the path's end.

        Args:
            weights: W, shape (2, K), normalised image coordinates.
            X_WC: the camera pose.

        Returns:
            The fraction in [0, 1]; inf when the tool arm cannot reach the end pose.
        """
        q, p_start = self.EndConfiguration(weights, X_WC)
        if q is None:
            return float("inf")
        width, height = self._camera_info.width(), self._camera_info.height()
        label = self.RenderLabel(q, X_WC)
        pixels = np.rint(project_world_to_pixel(self._Window(p_start), *self._intrinsics, X_WC))
        inside = (
            (pixels[:, 0] >= 0)
            & (pixels[:, 0] < width)
            & (pixels[:, 1] >= 0)
            & (pixels[:, 1] < height)
        )
        if not np.any(inside):
            return 0.0
        xy = pixels[inside].astype(int)
        covered = np.isin(label[xy[:, 1], xy[:, 0]], self.robot_labels)
        return float(np.count_nonzero(covered)) / len(pixels)

    def _Window(self, p_start_W) -> np.ndarray:
        """Sample points of the stem window on the plane (m, world), shape (N, 3)."""
        across = np.cross(self._n, self._up)
        along, side = _WINDOW_SAMPLES
        s = np.linspace(0.0, STEM_WINDOW_LENGTH_M, along)
        t = np.linspace(-0.5, 0.5, side) * STEM_WINDOW_WIDTH_M
        S, T = np.meshgrid(s, t, indexing="ij")
        return p_start_W + S.reshape(-1, 1) * self._up + T.reshape(-1, 1) * across

    @property
    def robot_labels(self) -> np.ndarray:
        """The render labels of the self-model's bodies (tool arm and gripper)."""
        return self._robot_labels.copy()

    def RenderLabel(self, q, X_WC: RigidTransform) -> np.ndarray:
        """The self-model's label image (int, shape (H, W)) for tool arm positions q (rad) seen
        from X_WC; robot_labels mark the robot, anything else is empty."""
        plant_context = self._plant.GetMyMutableContextFromRoot(self._self_context)
        self._plant.SetPositions(plant_context, self._arm, q)
        query = self._scene_graph.get_query_output_port().Eval(
            self._scene_graph.GetMyContextFromRoot(self._self_context)
        )
        image = query.RenderLabelImage(self._camera, self._scene_graph.world_frame_id(), X_WC)
        return np.asarray(image.data)[:, :, 0].astype(np.int32)

    def _CalcChoice(self, context, value) -> None:
        w = self._weights.Eval(context).reshape(self._shape)
        X_WC = self._X_WC.Eval(context)
        mirror = MirrorWeights(w)
        coverage, mirror_coverage = self.Coverage(w, X_WC), self.Coverage(mirror, X_WC)
        use_mirror = coverage > MAX_COVERAGE and mirror_coverage < coverage
        chosen = mirror if use_mirror else w
        value.set_value(
            (chosen.reshape(-1).copy(), np.array([float(use_mirror), coverage, mirror_coverage]))
        )
