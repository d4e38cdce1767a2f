"""The station's models: the two UR5s with their end effectors, the task's scene, the plant.

`AddStationModels` fills a MultibodyPlant with the robot (`AddRobotModels`), the scene and the
scenario's directives; it serves the simulated plant (with PD gains) and the camera's render
mirror (without), so both hold the same bodies under the same indices.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

from pydrake.geometry import CollisionFilterDeclaration, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex, ModelInstanceIndex, PdControllerGains
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraConfig

from rgb2dmp.diagrams.station.arm_models import ARM_URL, END_EFFECTORS, MakeParser
from rgb2dmp.diagrams.station.grippers import FINGERED_GRIPPER, GRIPPER_OPEN_WIDTH
from rgb2dmp.diagrams.station.layout import StationLayout
from rgb2dmp.diagrams.station.scenario import Scenario
from rgb2dmp.diagrams.tasks import get_task

__all__ = [
    "AddArmWithEndEffector",
    "AddPlant",
    "AddRobotModels",
    "AddStationModels",
    "ExportPlantPorts",
    "FilterArmSelfCollisions",
    "RobotModel",
    "SetStartPositions",
    "StationInstances",
]


def AddPlant(builder: DiagramBuilder, scenario: Scenario) -> tuple[MultibodyPlant, SceneGraph]:
    """Adds the MultibodyPlant "plant" and its SceneGraph "scene_graph" with
    scenario.plant_config; no port exported."""
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    return plant, scene_graph


def _AddArm(plant: MultibodyPlant, name: str, X_WB: RigidTransform) -> ModelInstanceIndex:
    parser = MakeParser(plant)
    parser.SetAutoRenaming(True)
    arm = parser.AddModels(url=ARM_URL)[0]
    plant.RenameModelInstance(arm, name)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", arm), X_WB)
    return arm


def _AddEndEffector(
    plant: MultibodyPlant, name: str, kind: str, arm: ModelInstanceIndex
) -> ModelInstanceIndex:
    url, root, _ = END_EFFECTORS[kind]
    parser = MakeParser(plant)
    parser.SetAutoRenaming(True)
    model = parser.AddModels(url=url)[0]
    plant.RenameModelInstance(model, name)
    plant.WeldFrames(plant.GetFrameByName("tool0", arm), plant.GetFrameByName(root, model))
    return model


def AddArmWithEndEffector(
    plant: MultibodyPlant,
    name: str,
    X_WB: RigidTransform,
    end_effector: str,
    end_effector_name: str,
) -> tuple[ModelInstanceIndex, ModelInstanceIndex]:
    """Adds a UR5 named `name` with its base at X_WB and its end effector (a key of
    END_EFFECTORS, model instance `end_effector_name`) welded to its flange, to an unfinalized
    `plant`.

    Returns:
        (the arm's model instance, the end effector's).
    """
    arm = _AddArm(plant, name, X_WB)
    return arm, _AddEndEffector(plant, end_effector_name, end_effector, arm)


def _SetGains(plant: MultibodyPlant, model: ModelInstanceIndex, kp, kd) -> None:
    # GetJointActuatorIndices(model) is empty before Finalize; search all actuators instead.
    actuators = [
        plant.get_joint_actuator(JointActuatorIndex(i))
        for i in range(plant.num_actuators())
        if plant.get_joint_actuator(JointActuatorIndex(i)).model_instance() == model
    ]
    if len(actuators) != len(kp):
        raise ValueError(f"expected {len(kp)} actuators in {plant.GetModelInstanceName(model)}")
    for actuator, p, d in zip(actuators, kp, kd, strict=True):
        actuator.set_controller_gains(PdControllerGains(p=p, d=d))


@dataclass(frozen=True)
class RobotModel:
    """The robot as its own calibration knows it, without any scene: where the two UR5s' bases
    stand (m, world), the tool arm's end effector (a key of END_EFFECTORS) and the camera
    (`CameraConfig`: its intrinsics and its pose X_PB on the camera mount's frame)."""

    camera_arm_X_WB: RigidTransform
    tool_arm_X_WB: RigidTransform
    gripper: str
    camera: CameraConfig

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> RobotModel:
        """The robot of `scenario`'s station (its task's gripper; the camera config copied)."""
        return cls(
            scenario.camera_arm.X_WB.GetDeterministicValue(),
            scenario.tool_arm.X_WB.GetDeterministicValue(),
            get_task(scenario.task).layout.gripper,
            copy.deepcopy(scenario.camera),
        )


def AddRobotModels(
    plant: MultibodyPlant, robot: RobotModel
) -> tuple[ModelInstanceIndex, ModelInstanceIndex, ModelInstanceIndex, ModelInstanceIndex]:
    """Adds the camera arm with the camera mount and the tool arm with its gripper to an
    unfinalized `plant` (AddArmWithEndEffector); returns the model instances "camera_arm",
    "camera_mount", "tool_arm" and "tool_gripper" in that order."""
    camera_arm, camera_mount = AddArmWithEndEffector(
        plant, "camera_arm", robot.camera_arm_X_WB, "camera_mount", "camera_mount"
    )
    tool_arm, tool_gripper = AddArmWithEndEffector(
        plant, "tool_arm", robot.tool_arm_X_WB, robot.gripper, "tool_gripper"
    )
    return camera_arm, camera_mount, tool_arm, tool_gripper


@dataclass(frozen=True)
class StationInstances:
    """The station plant's model instances (the scene's is None without a scene)."""

    camera_arm: ModelInstanceIndex
    camera_mount: ModelInstanceIndex
    tool_arm: ModelInstanceIndex
    tool_gripper: ModelInstanceIndex
    scene: ModelInstanceIndex | None


def AddStationModels(
    plant: MultibodyPlant, scenario: Scenario, layout: StationLayout, scene, with_gains: bool
) -> StationInstances:
    """Adds the robot (AddRobotModels; `with_gains`: the arms' SAP PD gains config.kp,
    config.kd, the fingers' included), the scene (None: none) and the scenario's directives to
    `plant`, and finalizes it."""
    camera_arm, camera_mount, tool_arm, tool_gripper = AddRobotModels(
        plant, RobotModel.from_scenario(scenario)
    )
    if with_gains:
        _SetGains(plant, camera_arm, scenario.camera_arm.kp, scenario.camera_arm.kd)
        _SetGains(plant, tool_arm, scenario.tool_arm.kp, scenario.tool_arm.kd)
        if layout.gripper == FINGERED_GRIPPER:
            _SetGains(plant, tool_gripper, [scenario.gripper_kp] * 2, [scenario.gripper_kd] * 2)
    scene_instance = None if scene is None else layout.add_scene(plant, scene)
    if scenario.directives:
        ProcessModelDirectives(
            ModelDirectives(directives=scenario.directives), plant, MakeParser(plant)
        )
    plant.Finalize()
    return StationInstances(camera_arm, camera_mount, tool_arm, tool_gripper, scene_instance)


def _ExcludeWithin(plant: MultibodyPlant, scene_graph: SceneGraph, models) -> None:
    bodies = [plant.get_body(b) for m in models for b in plant.GetBodyIndices(m)]
    geometries = plant.CollectRegisteredGeometries(bodies)
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(geometries)
    )


def FilterArmSelfCollisions(
    plant: MultibodyPlant, scene_graph: SceneGraph, instances: StationInstances
) -> None:
    """Excludes the collisions within each arm and its end effector."""
    _ExcludeWithin(plant, scene_graph, [instances.camera_arm, instances.camera_mount])
    _ExcludeWithin(plant, scene_graph, [instances.tool_arm, instances.tool_gripper])


def SetStartPositions(
    plant: MultibodyPlant, instances: StationInstances, gripper: str, q_camera, q_tool_home
) -> None:
    """Sets the arms' default positions to the viewpoint and the tool's home (rad); fingers
    open (GRIPPER_OPEN_WIDTH)."""
    plant.SetDefaultPositions(instances.camera_arm, q_camera)
    plant.SetDefaultPositions(instances.tool_arm, q_tool_home)
    if gripper == FINGERED_GRIPPER:
        plant.SetDefaultPositions(instances.tool_gripper, [GRIPPER_OPEN_WIDTH / 2] * 2)


def ExportPlantPorts(
    builder: DiagramBuilder, plant: MultibodyPlant, scene_graph: SceneGraph
) -> None:
    """Exports plant.state, plant.body_poses, plant.contact_results, scene_graph.query_object."""
    builder.ExportOutput(plant.get_state_output_port(), "plant.state")
    builder.ExportOutput(plant.get_body_poses_output_port(), "plant.body_poses")
    builder.ExportOutput(plant.get_contact_results_output_port(), "plant.contact_results")
    builder.ExportOutput(scene_graph.get_query_output_port(), "scene_graph.query_object")
