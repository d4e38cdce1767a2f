"""The station: two UR5s, a wrist RGB-D camera, a gripper and the task's scene, as one Diagram.

`MakeStation(scenario, meshcat=None)` builds the diagram and returns it with a `StationInfo`
(the plant, model instances, arm models, the camera's intrinsics and pose, the scene's metadata).

World conventions (DEVELOPERS.md): the vine plane is x ≈ 0..0.03 facing -x, the view centre is
p_WV = (0, 0, 1.0), robots stand at x < 0. The camera arm holds the camera at the scenario's
viewpoint (InverseKinematics at build time, `rgb2dmp.diagrams.station.viewpoint`); the tool arm
follows the pose on its ``tool_arm.desired_pose`` input (`rgb2dmp.diagrams.station.control`).

The task is the seam: `Scenario.task` names a task of the registry
(`rgb2dmp.diagrams.tasks.get_task`), whose `StationLayout` (`rgb2dmp.diagrams.station.layout`)
gives the scene (its maker and how it enters the plant), the tool arm's gripper and the plane
the camera looks at ("unveil": the vine, seen along +x, the unveiling gripper; "grasp": the
table top, seen from above, the RG2-like gripper). MakeStation assembles the diagram from small
builders (the plant's models: `rgb2dmp.diagrams.station.plant`; the camera and its render
mirror: `rgb2dmp.diagrams.station.camera`; the controllers: `rgb2dmp.diagrams.station.control`),
each adding named systems and exporting the ports its docstring lists.

Exported ports (``<instance>.<signal>``):
    inputs:
        tool_arm.desired_pose            RigidTransform X_WT of the tool frame (abstract).
        tool_gripper.width_commanded     finger opening (m), shape (1,); RG2-like gripper only.
                                         Each finger's PD actuator pushes at most its 40 N
                                         effort limit, so a command narrower than the object
                                         grips it with a bounded force (the RG2's force-limited
                                         closing).
    outputs:
        tool_arm.position_commanded      differential IK output (rad), shape (6,).
        tool_arm.position_measured       (rad), shape (6,).
        tool_arm.velocity_estimated      (rad/s), shape (6,).
        tool_arm.X_WT                    RigidTransform of the tool frame in world (abstract).
        tool_gripper.state_estimated     finger positions and velocities; RG2-like gripper only.
        tool_gripper.width_measured      finger opening (m), shape (1,); RG2-like gripper only.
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
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.geometry import Meshcat, SceneGraph
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import DifferentialInverseKinematicsIntegrator
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from pydrake.systems.sensors import CameraInfo
from pydrake.visualization import ApplyVisualizationConfig

from rgb2dmp.diagrams.station.arm_models import ArmModel, MakeArmModel, SolveArmIk, ik_seeds
from rgb2dmp.diagrams.station.camera import AddCamera, AddRenderMirror, CameraFrame
from rgb2dmp.diagrams.station.control import (
    AddArmFeedback,
    AddCameraArmCommand,
    AddGripperPorts,
    AddToolArmDiffIk,
    AddToolPose,
)
from rgb2dmp.diagrams.station.grippers import FINGERED_GRIPPER
from rgb2dmp.diagrams.station.layout import StationLayout, scene_plane
from rgb2dmp.diagrams.station.plant import (
    AddPlant,
    AddStationModels,
    ExportPlantPorts,
    FilterArmSelfCollisions,
    SetStartPositions,
)
from rgb2dmp.diagrams.station.scenario import Scenario
from rgb2dmp.diagrams.station.viewpoint import SolveScenarioViewpoint, plane_rotation
from rgb2dmp.diagrams.tasks import get_task
from rgb2dmp.system.errors import InputError

__all__ = [
    "InitializeStationContext",
    "MakeStation",
    "Station",
    "StationInfo",
    "tool_pose",
]


@dataclass
class StationInfo:
    """What a station's user needs besides the diagram.

    Attributes:
        scenario: the scenario the station was built from (a copy).
        plant: the station's MultibodyPlant (discrete, SAP).
        scene_graph: its SceneGraph.
        camera_arm, camera_mount, tool_arm, tool_gripper: model instances.
        scene_instance: the scene's model instance, or None without a scene.
        scene: the scene object (the task's, e.g. VineScene / ClutterScene), or None.
        camera_arm_model, tool_arm_model: arm models (control, IK).
        tool_frame: the gripper's ``tool`` frame in `plant` (z: approach axis).
        camera_frame: the camera frame C in `plant` (``camera_optical``).
        p_WV: view centre (m, world): (0, 0, 1.0) on the vine plane x = 0 for "unveil", the
            table top's centre for "grasp" (also without a scene).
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


def tool_pose(info: StationInfo, p_WT) -> RigidTransform:
    """X_WT with the tool at `p_WT` (m, world) in its home orientation (unveil: facing into the
    task plane; grasp: horizontal, approaching along world +x)."""
    return RigidTransform(info.X_WT_home.rotation(), np.asarray(p_WT, dtype=float))


def _layout(scenario: Scenario) -> StationLayout:
    """The station layout of scenario.task (`rgb2dmp.diagrams.tasks.get_task`).

    Raises:
        InputError: an unknown task, or scenario.scene_config not of the layout's type.
    """
    layout = get_task(scenario.task).layout
    if not isinstance(scenario.scene_config, layout.scene_config_type):
        raise InputError(
            f"scenario.scene_config must be a {layout.scene_config_type.__name__} for task "
            f"{scenario.task!r}; got {type(scenario.scene_config).__name__}"
        )
    return layout


def _make_scene(scenario: Scenario, layout: StationLayout):
    """The task's scene from the scenario's seed and scene config; None if `scenario.scene` is
    False."""
    if not scenario.scene:
        return None
    return layout.make_scene(scenario.scene_seed, scenario.scene_config)


def _task_plane(scene, p_WV, n_W) -> tuple[np.ndarray, np.ndarray]:
    """The plane the tool moves in (point, unit normal): the scene's; without a scene, a copy of
    the viewed plane (`p_WV`, `n_W`)."""
    return (p_WV.copy(), n_W.copy()) if scene is None else scene_plane(scene)


def _SolveToolHome(
    scenario: Scenario, model: ArmModel, p_WV, n_W, layout: StationLayout
) -> tuple[np.ndarray, RigidTransform]:
    """(q_tool_home, X_WT_home): the tool in the layout's home orientation at
    scenario.tool_home_offset from `p_WV` (in the untilted camera axes, plane_rotation(n_W)).

    Raises:
        InputError: the tool arm cannot reach it (the message names tool_home_offset).
    """
    offset_W = plane_rotation(n_W) @ np.asarray(scenario.tool_home_offset)
    X_WT_home = RigidTransform(layout.tool_rotation(n_W), p_WV + offset_W)
    what = f"tool home pose (tool_home_offset={scenario.tool_home_offset} m)"
    try:
        q = SolveArmIk(model, X_WT_home, ik_seeds(scenario.tool_arm.q_seeds), what)
    except ValueError as err:
        raise InputError(str(err)) from err
    return q, X_WT_home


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
        InputError: a scene config not of the task's layout, an unreachable viewpoint
            (UnreachableViewpointError) or tool home pose, or a camera frame that does not exist
            (the message names the scenario's field).
    """
    start = time.perf_counter()
    scenario = copy.deepcopy(scenario)
    layout = _layout(scenario)
    builder = DiagramBuilder()
    plant, scene_graph = AddPlant(builder, scenario)
    if scene is None:
        scene = _make_scene(scenario, layout)
    elif not scenario.scene:
        raise ValueError("scene given for a scenario with scene: false")
    instances = AddStationModels(plant, scenario, layout, scene, with_gains=True)
    FilterArmSelfCollisions(plant, scene_graph, instances)
    render_plant, render_scene_graph = AddRenderMirror(builder, plant, scenario, layout, scene)

    p_WV, n_W = layout.view(scenario.scene_config, scene)
    task_plane_point_W, task_plane_normal_W = _task_plane(scene, p_WV, n_W)
    camera_model = MakeArmModel(scenario.camera_arm.X_WB.GetDeterministicValue(), "camera_mount")
    tool_model = MakeArmModel(scenario.tool_arm.X_WB.GetDeterministicValue(), layout.gripper)
    q_camera, X_WC = SolveScenarioViewpoint(scenario, camera_model, p_WV, n_W)
    q_tool_home, X_WT_home = _SolveToolHome(scenario, tool_model, p_WV, n_W, layout)
    SetStartPositions(plant, instances, layout.gripper, q_camera, q_tool_home)

    AddArmFeedback(builder, plant, instances.camera_arm, camera_model, scenario.camera_arm)
    AddArmFeedback(builder, plant, instances.tool_arm, tool_model, scenario.tool_arm)
    camera_source = AddCameraArmCommand(builder, plant, instances.camera_arm, q_camera)
    diff_ik = AddToolArmDiffIk(
        builder, plant, instances.tool_arm, tool_model, scenario.diff_ik, q_tool_home
    )
    tool_frame = AddToolPose(builder, plant, instances.tool_gripper, layout.gripper)
    if layout.gripper == FINGERED_GRIPPER:
        AddGripperPorts(builder, plant, instances.tool_gripper)
    camera_frame = CameraFrame(plant, scenario.camera)
    lights = tuple(getattr(scene, "lights", ()) or ())
    camera_info = AddCamera(builder, render_plant, render_scene_graph, scenario.camera, lights)
    ExportPlantPorts(builder, plant, scene_graph)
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
