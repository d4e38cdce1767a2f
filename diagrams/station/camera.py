"""The station's wrist camera and the mirror plant it renders from.

A SceneGraph with a render engine updates every render geometry's pose on every plant step
(costly with the vine's many visuals); the camera renders instead from a mirror of the plant in
its own SceneGraph, posed from the plant's state only when an image is asked for. The camera's
label image holds each body's index (`BodyLabel`).
"""

from __future__ import annotations

from pydrake.geometry import MakeRenderEngineVtk, RenderEngineVtkParams, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Body, Frame
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.rendering import MultibodyPositionToGeometryPose
from pydrake.systems.sensors import CameraConfig, CameraInfo, RgbdSensor

# torch and torchvision (with them triton) before anything renders with VTK: importing them
# after a VTK render segfaults (DEVELOPERS.md, Pitfalls). Every station renders through this
# module, so every process that renders has them first.
import rgb2dmp.learned  # noqa: F401
from rgb2dmp.diagrams.station.layout import StationLayout
from rgb2dmp.diagrams.station.plant import AddStationModels
from rgb2dmp.diagrams.station.scenario import Scenario
from rgb2dmp.system.errors import InputError

__all__ = ["AddCamera", "AddRenderMirror", "BodyLabel", "CameraFrame", "CameraMountPose"]


def BodyLabel(plant: MultibodyPlant, body: Body) -> int:
    """The render label value of `body`'s geometry in the label image (its body index)."""
    return int(body.index())


def AddRenderMirror(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    scenario: Scenario,
    layout: StationLayout,
    scene,
) -> tuple[MultibodyPlant, SceneGraph]:
    """Adds the camera's mirror of `plant`: a continuous "render_plant" (not a system) with the
    same models (AddStationModels) in the SceneGraph "render_scene_graph", posed from
    plant.state by "render_plant.to_geometry_pose"; no port exported."""
    render_plant = MultibodyPlant(0.0)
    render_plant.set_name("render_plant")
    render_scene_graph = builder.AddNamedSystem("render_scene_graph", SceneGraph())
    render_plant.RegisterAsSourceForSceneGraph(render_scene_graph)
    AddStationModels(render_plant, scenario, layout, scene, with_gains=False)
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


def CameraFrame(plant: MultibodyPlant, config: CameraConfig) -> Frame:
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
    frame = CameraFrame(plant, config)
    return frame.body(), frame.GetFixedPoseInBodyFrame() @ config.X_PB.GetDeterministicValue()


def AddCamera(
    builder: DiagramBuilder,
    render_plant: MultibodyPlant,
    render_scene_graph: SceneGraph,
    config: CameraConfig,
    lights: tuple = (),
) -> CameraInfo:
    """Adds the RgbdSensor `config.name` on the camera mount's body of the mirror `render_plant`
    (`CameraMountPose`), rendering from the mirror (config.renderer_name: a RenderEngineVtk
    with the background colour and `lights`, LightParameters; none: the renderer's default
    headlight); exports <name>.rgb_image, <name>.depth_image,
    <name>.label_image and <name>.X_WC.

    Returns:
        The colour camera's intrinsics.
    """
    if not render_scene_graph.HasRenderer(config.renderer_name):
        render_scene_graph.AddRenderer(
            config.renderer_name,
            MakeRenderEngineVtk(
                RenderEngineVtkParams(
                    default_clear_color=config.background.rgba[:3], lights=list(lights)
                )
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
