"""The station's arm control: PD set points, gravity feed-forward, the tool arm's differential IK.

Both arms are position-controlled by SAP PD actuators (MultibodyPlant's PD-controlled joint
actuators) with the arm's gravity torques added as feed-forward actuation. The camera arm holds
the viewpoint's joint positions; the tool arm follows the pose on ``tool_arm.desired_pose``
through Drake's DifferentialInverseKinematicsIntegrator. The gripper's fingers follow
``tool_gripper.width_commanded``. `PoseTrajectorySource` feeds a pose trajectory to the tool arm.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsParameters,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Context, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    MatrixGain,
    StateInterpolatorWithDiscreteDerivative,
)
from pydrake.trajectories import PiecewisePose

from rgb2dmp.diagrams.station.arm_models import END_EFFECTORS, ArmModel
from rgb2dmp.diagrams.station.scenario import ArmConfig, DiffIkConfig

__all__ = [
    "AddArmFeedback",
    "AddCameraArmCommand",
    "AddGripperPorts",
    "AddToolArmDiffIk",
    "AddToolPose",
    "FramePose",
    "linear_pose_trajectory",
    "PoseTrajectorySource",
]


class FramePose(LeafSystem):
    """X_WF of one plant frame, from the plant's body poses (abstract RigidTransform)."""

    def __init__(self, frame: Frame):
        super().__init__()
        self._body_index = int(frame.body().index())
        self._X_BF = frame.GetFixedPoseInBodyFrame()
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self.DeclareAbstractOutputPort(
            "X_WF", lambda: AbstractValue.Make(RigidTransform()), self.CalcPose
        )

    def CalcPose(self, context: Context, output) -> None:
        X_WB = self._poses.Eval(context)[self._body_index]
        output.set_value(X_WB @ self._X_BF)


def _ExportArmState(builder: DiagramBuilder, plant: MultibodyPlant, arm: ModelInstanceIndex):
    """Adds "<arm>.state_demux"; exports <arm>.position_measured and <arm>.velocity_estimated."""
    name = plant.GetModelInstanceName(arm)
    state_demux = builder.AddNamedSystem(f"{name}.state_demux", Demultiplexer([6, 6]))
    builder.Connect(plant.get_state_output_port(arm), state_demux.get_input_port())
    builder.ExportOutput(state_demux.get_output_port(0), f"{name}.position_measured")
    builder.ExportOutput(state_demux.get_output_port(1), f"{name}.velocity_estimated")


def _AddGravityCompensation(
    builder: DiagramBuilder, plant: MultibodyPlant, arm: ModelInstanceIndex, model: ArmModel
) -> None:
    """Adds "<arm>.gravity_compensation": -tau_g(q) of the arm model (UR5 + lumped end effector)
    at the measured q into the arm's actuation input; no port exported.

    Drake's InverseDynamics runs in C++: a Python LeafSystem here costs about 50 us per arm and
    step.
    """
    gravity = builder.AddNamedSystem(
        f"{plant.GetModelInstanceName(arm)}.gravity_compensation",
        InverseDynamics(model.plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation),
    )
    builder.Connect(plant.get_state_output_port(arm), gravity.get_input_port())
    builder.Connect(gravity.get_output_port(), plant.get_actuation_input_port(arm))


def AddArmFeedback(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    arm: ModelInstanceIndex,
    model: ArmModel,
    config: ArmConfig,
) -> None:
    """Exports the arm's measured state; adds its gravity feed-forward if config asks for it."""
    _ExportArmState(builder, plant, arm)
    if config.gravity_compensation:
        _AddGravityCompensation(builder, plant, arm, model)


def AddCameraArmCommand(
    builder: DiagramBuilder, plant: MultibodyPlant, camera_arm: ModelInstanceIndex, q_camera
) -> ConstantVectorSource:
    """Adds "camera_arm.desired_state" (the viewpoint at rest) into the arm's PD actuators and
    "camera_arm.command_demux"; exports camera_arm.position_commanded.

    Returns:
        The desired state's source (SetViewpoint changes its value).
    """
    source = builder.AddNamedSystem(
        "camera_arm.desired_state", ConstantVectorSource(np.r_[q_camera, np.zeros(6)])
    )
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(camera_arm))
    command = builder.AddNamedSystem("camera_arm.command_demux", Demultiplexer([6, 6]))
    builder.Connect(source.get_output_port(), command.get_input_port())
    builder.ExportOutput(command.get_output_port(0), "camera_arm.position_commanded")
    return source


def _DiffIkParameters(
    model: ArmModel, config: DiffIkConfig, q_nominal
) -> DifferentialInverseKinematicsParameters:
    """The tool arm's joint and tool speed limits and joint limits, nominal posture `q_nominal`."""
    params = DifferentialInverseKinematicsParameters(6, 6)
    lower = model.plant.GetPositionLowerLimits()
    upper = model.plant.GetPositionUpperLimits()
    params.set_joint_position_limits((lower, upper))
    v_max = np.full(6, config.max_joint_speed)
    params.set_joint_velocity_limits((-v_max, v_max))
    v_tool = np.full(3, config.max_tool_speed)
    params.set_end_effector_translational_velocity_limits(-v_tool, v_tool)
    params.set_end_effector_angular_speed_limit(config.max_tool_angular_speed)
    params.set_nominal_joint_position(q_nominal)
    return params


def AddToolArmDiffIk(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    tool_arm: ModelInstanceIndex,
    model: ArmModel,
    config: DiffIkConfig,
    q_nominal,
) -> DifferentialInverseKinematicsIntegrator:
    """Adds "tool_arm.diff_ik" and "tool_arm.desired_state" (its positions and their discrete
    derivative) into the tool arm's PD actuators; exports the input tool_arm.desired_pose and
    the output tool_arm.position_commanded."""
    diff_ik = builder.AddNamedSystem(
        "tool_arm.diff_ik",
        DifferentialInverseKinematicsIntegrator(
            model.plant,
            model.plant.world_frame(),
            model.frame_E,
            config.time_step,
            _DiffIkParameters(model, config, q_nominal),
        ),
    )
    builder.ExportInput(diff_ik.GetInputPort("X_AE_desired"), "tool_arm.desired_pose")
    interpolator = builder.AddNamedSystem(
        "tool_arm.desired_state", StateInterpolatorWithDiscreteDerivative(6, config.time_step, True)
    )
    builder.Connect(diff_ik.GetOutputPort("joint_positions"), interpolator.get_input_port())
    builder.Connect(interpolator.get_output_port(), plant.get_desired_state_input_port(tool_arm))
    builder.ExportOutput(diff_ik.GetOutputPort("joint_positions"), "tool_arm.position_commanded")
    return diff_ik


def AddToolPose(
    builder: DiagramBuilder, plant: MultibodyPlant, tool_gripper: ModelInstanceIndex, gripper: str
) -> Frame:
    """Adds "tool_arm.tool_pose"; exports tool_arm.X_WT.

    Returns:
        The gripper's tool frame.
    """
    tool_frame = plant.GetFrameByName(END_EFFECTORS[gripper][2], tool_gripper)
    tool_pose = builder.AddNamedSystem("tool_arm.tool_pose", FramePose(tool_frame))
    builder.Connect(plant.get_body_poses_output_port(), tool_pose.get_input_port())
    builder.ExportOutput(tool_pose.get_output_port(), "tool_arm.X_WT")
    return tool_frame


def AddGripperPorts(
    builder: DiagramBuilder, plant: MultibodyPlant, tool_gripper: ModelInstanceIndex
) -> None:
    """Adds "tool_gripper.width_to_state" (each finger at half the width, at rest) into the
    fingers' PD actuators and "tool_gripper.width_sensor" (the sum of the finger positions);
    exports tool_gripper.width_commanded, tool_gripper.state_estimated and
    tool_gripper.width_measured."""
    width_to_state = builder.AddNamedSystem(
        "tool_gripper.width_to_state", MatrixGain(np.array([[0.5], [0.5], [0.0], [0.0]]))
    )
    builder.ExportInput(width_to_state.get_input_port(), "tool_gripper.width_commanded")
    builder.Connect(
        width_to_state.get_output_port(), plant.get_desired_state_input_port(tool_gripper)
    )
    builder.ExportOutput(plant.get_state_output_port(tool_gripper), "tool_gripper.state_estimated")
    width_sensor = builder.AddNamedSystem(
        "tool_gripper.width_sensor", MatrixGain(np.array([[1.0, 1.0, 0.0, 0.0]]))
    )
    builder.Connect(plant.get_state_output_port(tool_gripper), width_sensor.get_input_port())
    builder.ExportOutput(width_sensor.get_output_port(), "tool_gripper.width_measured")


class PoseTrajectorySource(LeafSystem):
    """Outputs X_WT(t) (abstract RigidTransform) from a PiecewisePose, held at its ends.

    Connect its output to the station's ``tool_arm.desired_pose`` input.
    """

    def __init__(self, trajectory: PiecewisePose):
        super().__init__()
        self._trajectory = trajectory
        self.DeclareAbstractOutputPort(
            "X_WT_desired", lambda: AbstractValue.Make(RigidTransform()), self.CalcPose
        )

    def CalcPose(self, context: Context, output) -> None:
        t = np.clip(context.get_time(), self._trajectory.start_time(), self._trajectory.end_time())
        output.set_value(self._trajectory.GetPose(t))


def linear_pose_trajectory(
    X_WT_start: RigidTransform,
    waypoints_W: Sequence[Sequence[float]],
    durations: Sequence[float],
    start_time: float = 0.0,
) -> PiecewisePose:
    """A piecewise-linear tool path through positions, at the start pose's orientation.

    Args:
        X_WT_start: the first pose (its rotation is kept throughout).
        waypoints_W: further positions (m, world), each shape (3,).
        durations: seconds for each segment, one per waypoint, all positive.
        start_time: time of the first pose (s).

    Raises:
        ValueError: a length mismatch or a non-positive duration.
    """
    if len(waypoints_W) != len(durations) or not waypoints_W:
        raise ValueError("waypoints_W and durations must be non-empty and of equal length")
    if min(durations) <= 0:
        raise ValueError(f"durations must be positive, got {list(durations)!r}")
    times = start_time + np.concatenate([[0.0], np.cumsum(durations)])
    R = X_WT_start.rotation()
    poses = [X_WT_start] + [RigidTransform(R, np.asarray(p, dtype=float)) for p in waypoints_W]
    return PiecewisePose.MakeLinear(times, poses)
