"""The closed-loop grasp diagram: camera image -> policy -> 3-DoF DMP -> table -> tool arm.

    station "camera.rgb_image" --> ZeroOrderHold (sampled at capture_time; RunGrasp writes a
        new image into it before a second attempt) --> policy
    policy "weights" (3 K: x / width, y / height, image yaw / 2 pi)
        --> DmpTrajectorySource "dmp" (forward) and "dmp.reverse" (s from 1 to 0)
        --> NormalizedToImage --> ImageToPlaneProjection (x, y onto the table top)
                              --> ImageYawToWorld (the yaw through the camera pose)
        --> GraspMotion "p_W_path", "yaw_path" (and "p_W_reverse", "yaw_reverse")
    policy "weights" --> PathEndpoints "start" --> the same --> GraspMotion "p_W_start", ...
    GraspMotion "X_WT" --> station "tool_arm.desired_pose" (differential IK)
    GraspMotion "width_commanded" --> ZeroOrderHold (the differential IK's period)
        --> station "tool_gripper.width_commanded"
    GraspMotion "follow_start_time", "reverse_start_time" --> the two DMP sources

Exported output ports: the station's ``camera.rgb_image``, ``camera.label_image``,
``camera.X_WC``, ``tool_arm.X_WT``, ``tool_gripper.width_measured``,
``tool_gripper.state_estimated``, ``camera_arm.position_measured``,
``tool_arm.position_measured``; ``camera.rgb_image_captured``, ``camera.X_WC_captured`` (the
latched ones) and ``policy.weights``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ZeroOrderHold
from pydrake.systems.sensors import ImageGrey8U, ImageLabel16I

from rgb2dmp.diagrams.episodes.policy_wiring import (
    AddCameraLatches,
    AddLatch,
    AddPolicy,
    ExportStationOutputs,
    PolicyKernels,
    check_scene_scenario,
    checked_options,
)
from rgb2dmp.diagrams.grasp.motion import GraspMotion, ImageYawToWorld, NormalizedToImage
from rgb2dmp.diagrams.grasp.options import GraspOptions
from rgb2dmp.diagrams.station.camera import BodyLabel
from rgb2dmp.diagrams.station.grippers import GRIPPER_OPEN_WIDTH
from rgb2dmp.diagrams.station.scenario import Scenario
from rgb2dmp.diagrams.station.station import InitializeStationContext, MakeStation, Station
from rgb2dmp.system.constant_sources import ConstantValue
from rgb2dmp.system.dmp_source import DmpTrajectorySource
from rgb2dmp.system.projection import ImageToPlaneProjection
from rgb2dmp.system.tool_motion import PathEndpoints

__all__ = ["N_DOFS", "GraspDiagram", "LabelToTargetMask", "MakeGraspDiagram"]

N_DOFS = 3
"""The grasp path's DoFs: image x, image y and the gripper's image yaw."""


class LabelToTargetMask(LeafSystem):
    """The target's pixels of a label image: the oracle mask of a perception's comparison run
    (never part of a shipped policy).

    Input port: label_image (ImageLabel16I). Output port: target_mask (ImageGrey8U of the same
    size, 255 where the label is `label`, else 0).
    """

    def __init__(self, label: int, width: int, height: int):
        super().__init__()
        self._label = int(label)
        self._input = self.DeclareAbstractInputPort(
            "label_image", AbstractValue.Make(ImageLabel16I(width, height))
        )
        self.DeclareAbstractOutputPort(
            "target_mask",
            lambda: AbstractValue.Make(ImageGrey8U(width, height)),
            self._Calc,
            prerequisites_of_calc={self._input.ticket()},
        )

    def _Calc(self, context, output) -> None:
        label = np.asarray(self._input.Eval(context).data[:, :, 0])
        image = output.get_mutable_value()
        image.resize(label.shape[1], label.shape[0])
        image.mutable_data[:, :, 0] = np.where(label == self._label, 255, 0).astype(np.uint8)


@dataclass
class GraspDiagram:
    """A built grasp diagram and handles into it.

    Attributes:
        diagram: the Diagram.
        station: the station inside it.
        policy: the policy system.
        n_kernels: K of the policy's weights.
        options: the GraspOptions used.
        image_hold, pose_hold: the ZeroOrderHolds of the camera image and pose.
        mask_hold: the ZeroOrderHold of the oracle mask, for a policy with a "target_mask"
            input; else None.
        dmp, dmp_reverse: the forward and reversed DmpTrajectorySources (normalised units).
        motion: the GraspMotion system.
        width_hold: the ZeroOrderHold of the finger command (open in a new context).
        meshcat: the Meshcat visualised in, or None.
    """

    diagram: Diagram
    station: Station
    policy: LeafSystem
    n_kernels: int
    options: GraspOptions
    image_hold: ZeroOrderHold
    pose_hold: ZeroOrderHold
    mask_hold: ZeroOrderHold | None
    dmp: DmpTrajectorySource
    dmp_reverse: DmpTrajectorySource
    motion: GraspMotion
    width_hold: ZeroOrderHold
    meshcat: Meshcat | None = None

    @property
    def latches(self) -> list[ZeroOrderHold]:
        """The holds RunGrasp samples anew before a second attempt: the image's and, where
        there is one, the oracle mask's."""
        return [self.image_hold] + ([] if self.mask_hold is None else [self.mask_hold])

    @property
    def image_size_wh(self) -> tuple[int, int]:
        camera = self.station.info.camera_info
        return camera.width(), camera.height()

    def CreateContext(self) -> Context:
        """A default context, with the station's differential IK initialised and the fingers
        commanded open."""
        context = self.diagram.CreateDefaultContext()
        InitializeStationContext(self.station.info, context)
        self.width_hold.GetMyMutableContextFromRoot(context).SetDiscreteState([GRIPPER_OPEN_WIDTH])
        return context


def _AddImageToTable(builder, name, port, width, height, camera, plane, pose_hold, yaw=True):
    """Adds "<name>.to_image", "<name>.projection" and (with `yaw`) "<name>.yaw" for a
    normalised DMP point `port`; returns their (p_W, yaw_W) output ports (yaw_W None without)."""
    to_image = builder.AddNamedSystem(f"{name}.to_image", NormalizedToImage(width, height))
    projection = builder.AddNamedSystem(
        f"{name}.projection", ImageToPlaneProjection.FromCameraInfo(camera, *plane)
    )
    builder.Connect(port, to_image.get_input_port())
    builder.Connect(to_image.GetOutputPort("pixel_xy"), projection.GetInputPort("pixel_xy"))
    builder.Connect(pose_hold.get_output_port(), projection.GetInputPort("X_WC"))
    if not yaw:
        return projection.GetOutputPort("p_W"), None
    to_world = builder.AddNamedSystem(f"{name}.yaw", ImageYawToWorld())
    builder.Connect(to_image.GetOutputPort("image_yaw"), to_world.GetInputPort("image_yaw"))
    builder.Connect(pose_hold.get_output_port(), to_world.GetInputPort("X_WC"))
    return projection.GetOutputPort("p_W"), to_world.GetOutputPort("yaw_W")


def _AddTargetInputs(builder, station, policy, capture_time: float) -> ZeroOrderHold | None:
    """Connects a policy's "target_kind" (the scene's) and "target_mask" (the oracle mask,
    latched at `capture_time`) inputs where it has them; returns the mask's latch or None."""
    info = station.info
    if policy.HasInputPort("target_kind"):
        kind = builder.AddNamedSystem(
            "target_kind", ConstantValue(AbstractValue.Make(info.scene.target_kind))
        )
        builder.Connect(kind.get_output_port(), policy.GetInputPort("target_kind"))
    if not policy.HasInputPort("target_mask"):
        return None
    camera = info.camera_info
    body = info.plant.GetBodyByName(info.scene.target_name, info.scene_instance)
    to_mask = builder.AddNamedSystem(
        "oracle.target_mask",
        LabelToTargetMask(BodyLabel(info.plant, body), camera.width(), camera.height()),
    )
    builder.Connect(station.diagram.GetOutputPort("camera.label_image"), to_mask.get_input_port())
    mask = ImageGrey8U(camera.width(), camera.height())
    hold = AddLatch(
        builder, "oracle.target_mask_hold", mask, to_mask.get_output_port(), capture_time
    )
    builder.Connect(hold.get_output_port(), policy.GetInputPort("target_mask"))
    return hold


def MakeGraspDiagram(
    scenario: Scenario,
    policy: LeafSystem,
    meshcat: Meshcat | None = None,
    *,
    options: GraspOptions | None = None,
) -> GraspDiagram:
    """Builds the grasp diagram around the clutter station (see the module docstring).

    Args:
        scenario: a "grasp" scenario with a scene (copied by the station, never modified).
        policy: a LeafSystem with input "color_image" (ImageRgba8U) and output "weights"
            (3 K: x / width, y / height, image yaw / 2 pi); not yet part of any diagram. An
            input "target_kind" (abstract str) is given the scene's target kind; an input
            "target_mask" (ImageGrey8U) the target's pixels from the label image, latched with
            the colour image (the oracle masks of `GraspPerception`); an output "target_found"
            (1: 1.0 found) is read before each attempt (`RunGrasp`).
        meshcat: a Meshcat to visualise in, or None.
        options: GraspOptions; None for the defaults.

    Raises:
        ValueError: a scenario that is not a clutter task with a scene, a policy without the
            ports or with a weights size that is not 3 x K, bad options.
    """
    check_scene_scenario(scenario, "grasp")
    n_kernels = PolicyKernels(policy, N_DOFS, "x, y and yaw")
    options = checked_options(options, GraspOptions)

    station = MakeStation(scenario, meshcat)
    info = station.info
    camera = info.camera_info
    width, height = camera.width(), camera.height()
    plane = (info.scene.task_plane_point_W, info.scene.task_plane_normal_W)

    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station.diagram)
    # Sampled once by the simulation; RunGrasp writes the second image.
    image_hold, pose_hold = AddCameraLatches(builder, station, options.capture_time)
    weights = AddPolicy(builder, policy, image_hold)
    mask_hold = _AddTargetInputs(builder, station, policy, options.capture_time)

    motion = builder.AddNamedSystem(
        "grasp_motion", GraspMotion(info.X_WT_home, info.scene.table_top_z, options)
    )
    dmp = builder.AddNamedSystem("dmp", DmpTrajectorySource(N_DOFS, n_kernels, options.tau))
    dmp_reverse = builder.AddNamedSystem(
        "dmp.reverse", DmpTrajectorySource(N_DOFS, n_kernels, options.tau, reverse=True)
    )
    endpoints = builder.AddNamedSystem("dmp.endpoints", PathEndpoints(N_DOFS, n_kernels))
    for system in (dmp, dmp_reverse, endpoints):
        builder.Connect(weights, system.GetInputPort("weights"))
    builder.Connect(motion.GetOutputPort("follow_start_time"), dmp.GetInputPort("start_time"))
    builder.Connect(
        motion.GetOutputPort("reverse_start_time"), dmp_reverse.GetInputPort("start_time")
    )
    for name, port in (
        ("path", dmp.GetOutputPort("position")),
        ("reverse", dmp_reverse.GetOutputPort("position")),
        ("start", endpoints.GetOutputPort("start")),
    ):
        p_W, yaw_W = _AddImageToTable(builder, name, port, width, height, camera, plane, pose_hold)
        builder.Connect(p_W, motion.GetInputPort(f"p_W_{name}"))
        builder.Connect(yaw_W, motion.GetInputPort(f"yaw_{name}"))
    p_W_end, _ = _AddImageToTable(
        builder,
        "end",
        endpoints.GetOutputPort("end"),
        width,
        height,
        camera,
        plane,
        pose_hold,
        yaw=False,
    )
    builder.Connect(p_W_end, motion.GetInputPort("p_W_end"))
    builder.Connect(
        motion.GetOutputPort("X_WT"), station.diagram.GetInputPort("tool_arm.desired_pose")
    )
    # The finger command at the differential IK's rate, not at every plant step.
    width_hold = builder.AddNamedSystem(
        "tool_gripper.command_hold", ZeroOrderHold(scenario.diff_ik.time_step, 1)
    )
    builder.Connect(motion.GetOutputPort("width_commanded"), width_hold.get_input_port())
    builder.Connect(
        width_hold.get_output_port(), station.diagram.GetInputPort("tool_gripper.width_commanded")
    )
    ExportStationOutputs(
        builder,
        station,
        (
            "camera.rgb_image",
            "camera.label_image",
            "camera.X_WC",
            "tool_arm.X_WT",
            "tool_gripper.width_measured",
            "tool_gripper.state_estimated",
            "camera_arm.position_measured",
            "tool_arm.position_measured",
        ),
        image_hold,
        pose_hold,
    )
    diagram = builder.Build()
    diagram.set_name("grasp")
    return GraspDiagram(
        diagram=diagram,
        station=station,
        policy=policy,
        n_kernels=n_kernels,
        options=options,
        image_hold=image_hold,
        pose_hold=pose_hold,
        mask_hold=mask_hold,
        dmp=dmp,
        dmp_reverse=dmp_reverse,
        motion=motion,
        width_hold=width_hold,
        meshcat=meshcat,
    )
