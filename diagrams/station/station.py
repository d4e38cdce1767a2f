"""The station: two UR5s, a wrist RGB-D camera, a gripper and the task's scene, as one Diagram.

`MakeStation(scenario, meshcat=None)` builds the diagram and returns it with a `StationInfo`
(the plant, model instances, arm models, the camera's intrinsics and pose, the scene's metadata).

World conventions (DEVELOPERS.md): the vine plane is x ≈ 0..0.03 facing -x, the view centre is
p_WV = (0, 0, 1.0), robots stand at x < 0. The camera arm holds the camera at the scenario's
viewpoint (InverseKinematics at build time); the tool arm follows the pose on its
``tool_arm.desired_pose`` input through Drake's DifferentialInverseKinematicsIntegrator. Both arms
are position-controlled by SAP PD actuators (MultibodyPlant's PD-controlled joint actuators) with
the arm's gravity torques added as feed-forward actuation.

`Scenario.task` picks the station's TaskLayout in TASK_LAYOUTS, the seam between the station and
its tasks: the scene (its maker and how it enters the plant), the tool arm's gripper and the
plane the camera looks at ("unveil": the vine, seen along +x, the unveiling gripper; "clutter":
the table top, seen from above, the RG2-like gripper). MakeStation assembles the diagram from
small builders (`_AddPlant`, `_AddModels`, `_AddRenderMirror`, `_AddArmFeedback`, ...), each
adding named systems and exporting the ports its docstring lists.

Exported ports (``<instance>.<signal>``):
    inputs:
        tool_arm.desired_pose            RigidTransform X_WT of the tool frame (abstract).
        tool_gripper.width_commanded     finger opening (m), shape (1,); "clutter" task only. Each
                                         finger's PD actuator pushes at most its 40 N effort
                                         limit, so a command narrower than the object grips it
                                         with a bounded force (the RG2's force-limited closing).
    outputs:
        tool_arm.position_commanded      differential IK output (rad), shape (6,).
        tool_arm.position_measured       (rad), shape (6,).
        tool_arm.velocity_estimated      (rad/s), shape (6,).
        tool_arm.X_WT                    RigidTransform of the tool frame in world (abstract).
        tool_gripper.state_estimated     finger positions and velocities; "clutter" task only.
        tool_gripper.width_measured      finger opening (m), shape (1,); "clutter" task only.
        camera_arm.position_commanded    the viewpoint's joint positions (rad), shape (6,).
        camera_arm.position_measured     (rad), shape (6,).
        camera.rgb_image                 ImageRgba8U, 640 x 480.
        camera.depth_image               ImageDepth32F (m).
        camera.label_image               ImageLabel16I (RenderLabel = body index, see BodyLabel).
        camera.X_WC                      RigidTransform of the camera frame C in world (abstract).
        plant.state, plant.body_poses, plant.contact_results, scene_graph.query_object.

Call `InitializeStationContext(info, root_context)` on every fresh context (`Station.CreateContext`
does it when the station is the root diagram): it starts the differential IK integrator at the
tool arm's positions. A station diagram can be added to one enclosing diagram only.

The camera renders on demand (when an image port is evaluated), through a mirror of the plant in
its own SceneGraph; the CameraConfig's fps, capture_offset, output_delay, lcm_bus, show_rgb and
do_compress are not used, and colour, depth and label images are always available. The camera's
`name` (default "camera") prefixes its ports.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    CollisionFilterDeclaration,
    MakeRenderEngineVtk,
    Meshcat,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsParameters,
)
from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import (
    Body,
    Frame,
    JointActuatorIndex,
    ModelInstanceIndex,
    PdControllerGains,
)
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    MatrixGain,
    StateInterpolatorWithDiscreteDerivative,
)
from pydrake.systems.rendering import MultibodyPositionToGeometryPose
from pydrake.systems.sensors import CameraConfig, CameraInfo, RgbdSensor
from pydrake.visualization import ApplyVisualizationConfig

from rgb2dmp.diagrams.grasp.scene import AddClutterScene, MakeClutterScene
from rgb2dmp.diagrams.station.arm_models import (
    ARM_URL,
    END_EFFECTORS,
    ArmModel,
    MakeArmModel,
    MakeParser,
    PlaneRotation,
    SolveArmIk,
    ViewpointPose,
)
from rgb2dmp.diagrams.station.scenario import ArmConfig, DiffIkConfig, Scenario
from rgb2dmp.diagrams.unveil.scene import AddVineScene, MakeVineScene
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.grasp_geometry import planar_tool_rotation

__all__ = [
    "AddArmWithEndEffector",
    "DEFAULT_P_WV",
    "DEFAULT_N_W",
    "GRIPPER_OPEN_WIDTH",
    "AddRobotModels",
    "BodyLabel",
    "CameraMountPose",
    "InitializeStationContext",
    "MakeStation",
    "RobotModel",
    "Station",
    "StationInfo",
    "SetViewpoint",
    "SolveViewpoint",
    "TASK_LAYOUTS",
    "TaskLayout",
    "ToolPose",
    "UnreachableViewpointError",
]

DEFAULT_P_WV = np.array([0.0, 0.0, 1.0])
"""View centre on the task plane when there is no scene (m, world)."""

DEFAULT_N_W = np.array([-1.0, 0.0, 0.0])
"""Task-plane normal (towards the robots) when there is no scene."""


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


@dataclass
class StationInfo:
    """What a station's user needs besides the diagram.

    Attributes:
        scenario: the scenario the station was built from (a copy).
        plant: the station's MultibodyPlant (discrete, SAP).
        scene_graph: its SceneGraph.
        camera_arm, camera_mount, tool_arm, tool_gripper: model instances.
        scene_instance: the scene's model instance, or None without a scene.
        scene: the scene object (VineScene / ClutterScene), or None.
        camera_arm_model, tool_arm_model: arm models (control, IK).
        tool_frame: the gripper's ``tool`` frame in `plant` (z: approach axis).
        camera_frame: the camera frame C in `plant` (``camera_optical``).
        p_WV: view centre (m, world): (0, 0, 1.0) on the vine plane x = 0 for "unveil", the
            table top's centre for "clutter" (also without a scene).
        n_W: the viewed plane's unit normal, pointing towards the robots (-x or +z).
        task_plane_point_W: a point of the plane the tool moves in (the scene's; without a
            scene, p_WV).
        task_plane_normal_W: its unit normal, towards the robots.
        q_camera: the camera arm's viewpoint joint positions (rad), shape (6,).
        X_WC: the camera pose at the viewpoint.
        q_tool_home: the tool arm's start joint positions (rad), shape (6,).
        X_WT_home: the tool's start pose.
        camera_info: CameraInfo (width, height, fx, fy, cx, cy in pixels).
        diff_ik: the tool arm's DifferentialInverseKinematicsIntegrator.
        camera_arm_source: the ConstantVectorSource of the camera arm's desired state.
        render_plant: the camera's mirror of `plant` (same bodies, body indices and frame
            names; continuous, not simulated: its poses come from `plant`'s state).
        render_scene_graph: the SceneGraph the camera renders from (system
            "render_scene_graph"; render labels = body indices of `render_plant`).
        build_time: seconds MakeStation took.
    """

    scenario: Scenario
    plant: MultibodyPlant
    scene_graph: SceneGraph
    camera_arm: ModelInstanceIndex
    camera_mount: ModelInstanceIndex
    tool_arm: ModelInstanceIndex
    tool_gripper: ModelInstanceIndex
    scene_instance: ModelInstanceIndex | None
    scene: Any
    camera_arm_model: ArmModel
    tool_arm_model: ArmModel
    tool_frame: Frame
    camera_frame: Frame
    p_WV: np.ndarray
    n_W: np.ndarray
    task_plane_point_W: np.ndarray
    task_plane_normal_W: np.ndarray
    q_camera: np.ndarray
    X_WC: RigidTransform
    q_tool_home: np.ndarray
    X_WT_home: RigidTransform
    camera_info: CameraInfo
    diff_ik: DifferentialInverseKinematicsIntegrator
    camera_arm_source: ConstantVectorSource
    render_plant: MultibodyPlant | None = None
    render_scene_graph: SceneGraph | None = None
    build_time: float = 0.0
    _keep_alive: list = field(default_factory=list, repr=False)


@dataclass
class Station:
    """A built station: the diagram and its info."""

    diagram: Diagram
    info: StationInfo

    def CreateContext(self) -> Context:
        """A default context of the diagram, initialised by InitializeStationContext."""
        context = self.diagram.CreateDefaultContext()
        InitializeStationContext(self.info, context)
        return context


def BodyLabel(plant: MultibodyPlant, body: Body) -> int:
    """The render label value of `body`'s geometry in the label image (its body index)."""
    return int(body.index())


def InitializeStationContext(info: StationInfo, root_context: Context) -> None:
    """Starts the tool arm's differential IK at the tool arm's positions in `root_context`.

    Drake's DifferentialInverseKinematicsIntegrator starts at q = 0 by default; call this on
    every fresh context (and after changing the tool arm's positions) before simulating.

    Args:
        info: the station's info.
        root_context: the root context of the station diagram or of a diagram containing it
            (modified).
    """
    plant_context = info.plant.GetMyContextFromRoot(root_context)
    q = info.plant.GetPositions(plant_context, info.tool_arm)
    info.diff_ik.SetPositions(info.diff_ik.GetMyMutableContextFromRoot(root_context), q)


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


def ToolPose(info: StationInfo, p_WT) -> RigidTransform:
    """X_WT with the tool at `p_WT` (m, world) in its home orientation (unveil: facing into the
    task plane; clutter: horizontal, approaching along world +x)."""
    return RigidTransform(info.X_WT_home.rotation(), np.asarray(p_WT, dtype=float))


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
        yaw_deg, pitch_deg: tilts (degrees, see `rgb2dmp.diagrams.station.arm_models`).
        p_WV: view centre (m, world).
        n_W: task-plane normal towards the robots.
        q_seeds: IK seeds (rad), each shape (6,).

    Returns:
        (q, X_WC): joint positions (rad), shape (6,), and the camera pose.

    Raises:
        ValueError: distance outside [0.5, 1.0] m.
        UnreachableViewpointError: no IK solution (an InputError, so a ValueError; the message
            names the viewpoint).
    """
    if not 0.5 <= distance <= 1.0:
        raise ValueError(f"distance must be in [0.5, 1.0] m, got {distance!r}")
    X_WC = ViewpointPose(distance, yaw_deg, pitch_deg, p_WV, n_W)
    what = f"viewpoint (distance={distance} m, yaw={yaw_deg} deg, pitch={pitch_deg} deg)"
    try:
        q = SolveArmIk(arm, X_WC, _Seeds(q_seeds), what)
    except ValueError as err:
        raise UnreachableViewpointError(str(err)) from err
    return q, X_WC


def _Seeds(q_seeds) -> list[np.ndarray]:
    """The given seeds, then a fixed set of random ones (seeded, so the result is repeatable)."""
    rng = np.random.default_rng(0)
    return [np.asarray(q, dtype=float) for q in q_seeds] + list(rng.uniform(-np.pi, np.pi, (12, 6)))


# --- the task's scene: the seam between the station and its tasks ---------------------------


def _ScenePlane(scene) -> tuple[np.ndarray, np.ndarray]:
    """The scene's task plane: a point and its unit normal towards the robots (m, world)."""
    return (
        np.asarray(scene.task_plane_point_W, dtype=float),
        np.asarray(scene.task_plane_normal_W, dtype=float),
    )


def _VineView(scenario: Scenario, scene) -> tuple[np.ndarray, np.ndarray]:
    """The vine plane's view centre (0, 0, 1.0), seen along +x, with or without a scene."""
    return DEFAULT_P_WV.copy(), DEFAULT_N_W.copy()


def _TableView(scenario: Scenario, scene) -> tuple[np.ndarray, np.ndarray]:
    """The table top's centre seen from above: the scene's task plane, or without a scene where
    the scenario's table top would be."""
    if scene is None:
        table = scenario.clutter_scene
        return np.array([table.table_centre_x, 0.0, table.table_top_z]), np.array([0.0, 0.0, 1.0])
    point_W, normal_W = _ScenePlane(scene)
    return point_W.copy(), normal_W.copy()


@dataclass(frozen=True)
class TaskLayout:
    """What `Scenario.task` selects in the station: the scene, the tool arm's gripper, the view.

    A task on the clutter table with the RG2-like gripper and the camera above it uses the
    "clutter" entry; a task with another scene or gripper adds an entry here and its name to
    `rgb2dmp.diagrams.station.scenario.TASKS`.

    A scene is an object with ``sdf`` (the text of one SDF model with a frame ``base``),
    ``task_plane_point_W`` and ``task_plane_normal_W`` (m, world; the normal towards the robots).

    Attributes:
        gripper: the tool arm's end effector, a key of END_EFFECTORS.
        scene_config: the Scenario field that holds the scene's config (e.g. "vine_scene").
        make_scene: (seed, config) -> the scene.
        add_scene: (plant, scene) -> the scene's model instance, parsed into an unfinalized
            plant with ``base`` welded to the world.
        view: (scenario, scene or None) -> (p_WV, n_W): the view centre the camera and the tool's
            home pose are placed from, and the viewed plane's unit normal towards the robots.
        tool_rotation: n_W -> R_WT, the tool's orientation at home.
    """

    gripper: str
    scene_config: str
    make_scene: Callable[[int, Any], Any]
    add_scene: Callable[[MultibodyPlant, Any], ModelInstanceIndex]
    view: Callable[[Scenario, Any], tuple[np.ndarray, np.ndarray]]
    tool_rotation: Callable[[np.ndarray], RotationMatrix]


def _PlanarGraspHome(n_W) -> RotationMatrix:
    """The planar grasp's home orientation: approach axis horizontal along world +x, fingers
    closing along world y (`rgb2dmp.system.grasp_geometry.planar_tool_rotation` at yaw 0)."""
    return RotationMatrix(planar_tool_rotation(0.0))


TASK_LAYOUTS = {
    "unveil": TaskLayout(
        "unveil_gripper", "vine_scene", MakeVineScene, AddVineScene, _VineView, PlaneRotation
    ),
    "clutter": TaskLayout(
        "rg2_gripper",
        "clutter_scene",
        MakeClutterScene,
        AddClutterScene,
        _TableView,
        _PlanarGraspHome,
    ),
}
"""Task name (`rgb2dmp.diagrams.station.scenario.TASKS`) -> its TaskLayout."""

_FINGERED_GRIPPER = "rg2_gripper"
"""The end effector with PD-controlled fingers: it starts open and has the tool_gripper ports."""

GRIPPER_OPEN_WIDTH = 0.106
"""The RG2-like gripper's opening at the start (m; each finger at half of it, 2 mm short of its
0.055 m limit): wide enough for the widest target, a 90 mm mug."""


def _MakeScene(scenario: Scenario, layout: TaskLayout):
    """The task's scene from the scenario's seed and scene config; None if `scenario.scene` is
    False."""
    if not scenario.scene:
        return None
    return layout.make_scene(scenario.scene_seed, getattr(scenario, layout.scene_config))


def _TaskPlane(scene, p_WV, n_W) -> tuple[np.ndarray, np.ndarray]:
    """The plane the tool moves in (point, unit normal): the scene's; without a scene, a copy of
    the viewed plane (`p_WV`, `n_W`)."""
    return (p_WV.copy(), n_W.copy()) if scene is None else _ScenePlane(scene)


# --- the plant's models -----------------------------------------------------------------------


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
    def FromScenario(cls, scenario: Scenario) -> RobotModel:
        """The robot of `scenario`'s station (its task's gripper; the camera config copied)."""
        return cls(
            scenario.camera_arm.X_WB.GetDeterministicValue(),
            scenario.tool_arm.X_WB.GetDeterministicValue(),
            TASK_LAYOUTS[scenario.task].gripper,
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
class _Instances:
    """The station plant's model instances (the scene's is None without a scene)."""

    camera_arm: ModelInstanceIndex
    camera_mount: ModelInstanceIndex
    tool_arm: ModelInstanceIndex
    tool_gripper: ModelInstanceIndex
    scene: ModelInstanceIndex | None


def _AddModels(
    plant: MultibodyPlant, scenario: Scenario, layout: TaskLayout, scene, with_gains: bool
) -> _Instances:
    """Adds the robot (AddRobotModels; `with_gains`: the arms' SAP PD gains config.kp,
    config.kd, the fingers' included), the scene and the scenario's directives to `plant`, and
    finalizes it."""
    camera_arm, camera_mount, tool_arm, tool_gripper = AddRobotModels(
        plant, RobotModel.FromScenario(scenario)
    )
    if with_gains:
        _SetGains(plant, camera_arm, scenario.camera_arm.kp, scenario.camera_arm.kd)
        _SetGains(plant, tool_arm, scenario.tool_arm.kp, scenario.tool_arm.kd)
        if layout.gripper == _FINGERED_GRIPPER:
            _SetGains(plant, tool_gripper, [scenario.gripper_kp] * 2, [scenario.gripper_kd] * 2)
    scene_instance = None if scene is None else layout.add_scene(plant, scene)
    if scenario.directives:
        ProcessModelDirectives(
            ModelDirectives(directives=scenario.directives), plant, MakeParser(plant)
        )
    plant.Finalize()
    return _Instances(camera_arm, camera_mount, tool_arm, tool_gripper, scene_instance)


def _ExcludeWithin(plant: MultibodyPlant, scene_graph: SceneGraph, models) -> None:
    bodies = [plant.get_body(b) for m in models for b in plant.GetBodyIndices(m)]
    geometries = plant.CollectRegisteredGeometries(bodies)
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(geometries)
    )


def _FilterArmSelfCollisions(
    plant: MultibodyPlant, scene_graph: SceneGraph, instances: _Instances
) -> None:
    """Excludes the collisions within each arm and its end effector."""
    _ExcludeWithin(plant, scene_graph, [instances.camera_arm, instances.camera_mount])
    _ExcludeWithin(plant, scene_graph, [instances.tool_arm, instances.tool_gripper])


def _SetStartPositions(
    plant: MultibodyPlant, instances: _Instances, gripper: str, q_camera, q_tool_home
) -> None:
    """Sets the arms' default positions to the viewpoint and the tool's home; fingers open."""
    plant.SetDefaultPositions(instances.camera_arm, q_camera)
    plant.SetDefaultPositions(instances.tool_arm, q_tool_home)
    if gripper == _FINGERED_GRIPPER:
        plant.SetDefaultPositions(instances.tool_gripper, [GRIPPER_OPEN_WIDTH / 2] * 2)


# --- the diagram's systems --------------------------------------------------------------------


def _AddPlant(builder: DiagramBuilder, scenario: Scenario) -> tuple[MultibodyPlant, SceneGraph]:
    """Adds the MultibodyPlant "plant" and its SceneGraph "scene_graph" with
    scenario.plant_config; no port exported."""
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    return plant, scene_graph


def _AddRenderMirror(
    builder: DiagramBuilder, plant: MultibodyPlant, scenario: Scenario, layout: TaskLayout, scene
) -> tuple[MultibodyPlant, SceneGraph]:
    """Adds the camera's mirror of `plant`: a continuous "render_plant" (not a system) with the
    same models in the SceneGraph "render_scene_graph", posed from plant.state by
    "render_plant.to_geometry_pose"; no port exported.

    A SceneGraph with a render engine updates every render geometry's pose on every plant step
    (costly with the vine's many visuals), the mirror only when an image is asked for.
    """
    render_plant = MultibodyPlant(0.0)
    render_plant.set_name("render_plant")
    render_scene_graph = builder.AddNamedSystem("render_scene_graph", SceneGraph())
    render_plant.RegisterAsSourceForSceneGraph(render_scene_graph)
    _AddModels(render_plant, scenario, layout, scene, with_gains=False)
    if render_plant.num_positions() != plant.num_positions():
        raise RuntimeError("the render plant does not mirror the station plant")
    to_pose = builder.AddNamedSystem(
        "render_plant.to_geometry_pose",
        MultibodyPositionToGeometryPose(render_plant, input_multibody_state=True),
    )
    builder.Connect(plant.get_state_output_port(), to_pose.get_input_port())
    builder.Connect(
        to_pose.get_output_port(),
        render_scene_graph.get_source_pose_port(render_plant.get_source_id()),
    )
    return render_plant, render_scene_graph


def _SolveCameraViewpoint(
    scenario: Scenario, model: ArmModel, p_WV, n_W
) -> tuple[np.ndarray, RigidTransform]:
    """(q_camera, X_WC) of scenario.viewpoint looking at `p_WV` (see SolveViewpoint)."""
    viewpoint = scenario.viewpoint
    return SolveViewpoint(
        model,
        viewpoint.distance,
        viewpoint.yaw_deg,
        viewpoint.pitch_deg,
        p_WV,
        n_W,
        scenario.camera_arm.q_seeds,
    )


def _SolveToolHome(
    scenario: Scenario, model: ArmModel, p_WV, n_W, layout: TaskLayout
) -> tuple[np.ndarray, RigidTransform]:
    """(q_tool_home, X_WT_home): the tool in the layout's home orientation at
    scenario.tool_home_offset from `p_WV` (in the untilted camera axes, PlaneRotation(n_W)).

    Raises:
        InputError: the tool arm cannot reach it (the message names tool_home_offset).
    """
    offset_W = PlaneRotation(n_W) @ np.asarray(scenario.tool_home_offset)
    X_WT_home = RigidTransform(layout.tool_rotation(n_W), p_WV + offset_W)
    what = f"tool home pose (tool_home_offset={scenario.tool_home_offset} m)"
    try:
        q = SolveArmIk(model, X_WT_home, _Seeds(scenario.tool_arm.q_seeds), what)
    except ValueError as err:
        raise InputError(str(err)) from err
    return q, X_WT_home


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


def _AddArmFeedback(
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


def _AddCameraArmCommand(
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


def _AddToolArmDiffIk(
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


def _AddToolPose(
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


def _AddGripperPorts(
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


def _CameraFrame(plant: MultibodyPlant, config: CameraConfig) -> Frame:
    """The plant frame config.X_PB.base_frame ("instance::frame") the camera is attached to.

    Raises:
        InputError: no such frame (the message names camera.X_PB.base_frame).
    """
    frame_name = config.X_PB.base_frame or "camera_mount::camera_optical"
    instance_name, _, short_name = frame_name.rpartition("::")
    if not plant.HasModelInstanceNamed(instance_name) or not plant.HasFrameNamed(
        short_name, plant.GetModelInstanceByName(instance_name)
    ):
        raise InputError(f"camera.X_PB.base_frame: no frame named {frame_name!r} in the station")
    return plant.GetFrameByName(short_name, plant.GetModelInstanceByName(instance_name))


def CameraMountPose(plant: MultibodyPlant, config: CameraConfig) -> tuple[Body, RigidTransform]:
    """The body of `plant` the camera of `config` is fixed to (that of config.X_PB.base_frame)
    and the camera's pose X_BC in it.

    Raises:
        InputError: no such frame (the message names camera.X_PB.base_frame).
    """
    frame = _CameraFrame(plant, config)
    return frame.body(), frame.GetFixedPoseInBodyFrame() @ config.X_PB.GetDeterministicValue()


def _AddCamera(
    builder: DiagramBuilder,
    render_plant: MultibodyPlant,
    render_scene_graph: SceneGraph,
    config: CameraConfig,
) -> CameraInfo:
    """Adds the RgbdSensor `config.name` on the camera mount's body of the mirror `render_plant`
    (`CameraMountPose`), rendering from the mirror (config.renderer_name: a RenderEngineVtk
    with the background colour); exports <name>.rgb_image, <name>.depth_image,
    <name>.label_image and <name>.X_WC.

    Returns:
        The colour camera's intrinsics.
    """
    if not render_scene_graph.HasRenderer(config.renderer_name):
        render_scene_graph.AddRenderer(
            config.renderer_name,
            MakeRenderEngineVtk(
                RenderEngineVtkParams(default_clear_color=config.background.rgba[:3])
            ),
        )
    color_camera, depth_camera = config.MakeCameras()
    render_body, X_BC = CameraMountPose(render_plant, config)
    sensor = builder.AddNamedSystem(
        config.name,
        RgbdSensor(
            render_plant.GetBodyFrameIdOrThrow(render_body.index()),
            X_BC,
            color_camera,
            depth_camera,
        ),
    )
    builder.Connect(render_scene_graph.get_query_output_port(), sensor.query_object_input_port())
    builder.ExportOutput(sensor.color_image_output_port(), f"{config.name}.rgb_image")
    builder.ExportOutput(sensor.depth_image_32F_output_port(), f"{config.name}.depth_image")
    builder.ExportOutput(sensor.label_image_output_port(), f"{config.name}.label_image")
    builder.ExportOutput(sensor.body_pose_in_world_output_port(), f"{config.name}.X_WC")
    return color_camera.core().intrinsics()


def _ExportPlantPorts(
    builder: DiagramBuilder, plant: MultibodyPlant, scene_graph: SceneGraph
) -> None:
    """Exports plant.state, plant.body_poses, plant.contact_results, scene_graph.query_object."""
    builder.ExportOutput(plant.get_state_output_port(), "plant.state")
    builder.ExportOutput(plant.get_body_poses_output_port(), "plant.body_poses")
    builder.ExportOutput(plant.get_contact_results_output_port(), "plant.contact_results")
    builder.ExportOutput(scene_graph.get_query_output_port(), "scene_graph.query_object")


def _AddVisualization(
    builder: DiagramBuilder,
    scenario: Scenario,
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    meshcat: Meshcat | None,
) -> list:
    """Adds scenario.visualization's visualizers into `meshcat` (none without one); no port
    exported.

    Returns:
        What the diagram's life needs kept alive (the in-memory LCM), empty without a Meshcat.
    """
    if meshcat is None:
        return []
    lcm = DrakeLcm("memq://rgb2dmp_station")
    ApplyVisualizationConfig(
        scenario.visualization,
        builder,
        plant=plant,
        scene_graph=scene_graph,
        meshcat=meshcat,
        lcm=lcm,
    )
    return [lcm]


def MakeStation(scenario: Scenario, meshcat: Meshcat | None = None, *, scene=None) -> Station:
    """Builds the station diagram (see the module docstring for its ports).

    Args:
        scenario: the scenario; it is copied, never modified.
        meshcat: a (headless) Meshcat to visualise in, or None for no visualisation.
        scene: a scene of the scenario's task (e.g. a ClutterScene with objects added or
            moved) in place of the one made from the scenario's seed; None makes that one.

    Returns:
        Station(diagram, info).

    Raises:
        InputError: an unreachable viewpoint (UnreachableViewpointError) or tool home pose, or a
            camera frame that does not exist (the message names the scenario's field).
    """
    start = time.perf_counter()
    scenario = copy.deepcopy(scenario)
    layout = TASK_LAYOUTS[scenario.task]
    builder = DiagramBuilder()
    plant, scene_graph = _AddPlant(builder, scenario)
    if scene is None:
        scene = _MakeScene(scenario, layout)
    elif not scenario.scene:
        raise ValueError("scene given for a scenario with scene: false")
    instances = _AddModels(plant, scenario, layout, scene, with_gains=True)
    _FilterArmSelfCollisions(plant, scene_graph, instances)
    render_plant, render_scene_graph = _AddRenderMirror(builder, plant, scenario, layout, scene)

    p_WV, n_W = layout.view(scenario, scene)
    task_plane_point_W, task_plane_normal_W = _TaskPlane(scene, p_WV, n_W)
    camera_model = MakeArmModel(scenario.camera_arm.X_WB.GetDeterministicValue(), "camera_mount")
    tool_model = MakeArmModel(scenario.tool_arm.X_WB.GetDeterministicValue(), layout.gripper)
    q_camera, X_WC = _SolveCameraViewpoint(scenario, camera_model, p_WV, n_W)
    q_tool_home, X_WT_home = _SolveToolHome(scenario, tool_model, p_WV, n_W, layout)
    _SetStartPositions(plant, instances, layout.gripper, q_camera, q_tool_home)

    _AddArmFeedback(builder, plant, instances.camera_arm, camera_model, scenario.camera_arm)
    _AddArmFeedback(builder, plant, instances.tool_arm, tool_model, scenario.tool_arm)
    camera_source = _AddCameraArmCommand(builder, plant, instances.camera_arm, q_camera)
    diff_ik = _AddToolArmDiffIk(
        builder, plant, instances.tool_arm, tool_model, scenario.diff_ik, q_tool_home
    )
    tool_frame = _AddToolPose(builder, plant, instances.tool_gripper, layout.gripper)
    if layout.gripper == _FINGERED_GRIPPER:
        _AddGripperPorts(builder, plant, instances.tool_gripper)
    camera_frame = _CameraFrame(plant, scenario.camera)
    camera_info = _AddCamera(builder, render_plant, render_scene_graph, scenario.camera)
    _ExportPlantPorts(builder, plant, scene_graph)
    keep_alive = [render_plant, *_AddVisualization(builder, scenario, plant, scene_graph, meshcat)]

    diagram = builder.Build()
    diagram.set_name("station")
    info = StationInfo(
        scenario=scenario,
        plant=plant,
        scene_graph=scene_graph,
        camera_arm=instances.camera_arm,
        camera_mount=instances.camera_mount,
        tool_arm=instances.tool_arm,
        tool_gripper=instances.tool_gripper,
        scene_instance=instances.scene,
        scene=scene,
        camera_arm_model=camera_model,
        tool_arm_model=tool_model,
        tool_frame=tool_frame,
        camera_frame=camera_frame,
        p_WV=p_WV,
        n_W=n_W,
        task_plane_point_W=task_plane_point_W,
        task_plane_normal_W=task_plane_normal_W,
        q_camera=q_camera,
        X_WC=X_WC,
        q_tool_home=q_tool_home,
        X_WT_home=X_WT_home,
        camera_info=camera_info,
        diff_ik=diff_ik,
        camera_arm_source=camera_source,
        render_plant=render_plant,
        render_scene_graph=render_scene_graph,
        _keep_alive=keep_alive,
    )
    info.build_time = time.perf_counter() - start
    return Station(diagram=diagram, info=info)
