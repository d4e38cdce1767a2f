"""The camera -> policy front end the unveil and grasp diagrams both build, and their episodes'
shared pieces.

    station "camera.rgb_image" --> ZeroOrderHold "camera.image_hold" --> policy "color_image"
    station "camera.X_WC" --> ZeroOrderHold "camera.pose_hold" (the same instant)
    policy "weights" --> exported "policy.weights"

Both latches sample once, at the capture time (their period is longer than any episode).
`check_scene_scenario`, `checked_options` and `PolicyKernels` check the diagrams' arguments;
`StartEpisode` and `WriteEpisodeRecording` open and close an episode's simulation with its
optional Meshcat recording; `project_pixel_path` puts a pixel path on a plane through the
latched camera pose.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import ZeroOrderHold
from pydrake.systems.sensors import CameraInfo, ImageRgba8U

from rgb2dmp.diagrams.station.scenario import Scenario
from rgb2dmp.diagrams.station.station import Station
from rgb2dmp.system.pinhole import intrinsics_from_camera_info, project_pixel_to_plane

__all__ = [
    "NEVER_AGAIN",
    "AddCameraLatches",
    "AddLatch",
    "AddPolicy",
    "check_scene_scenario",
    "checked_options",
    "ExportStationOutputs",
    "PolicyKernels",
    "project_pixel_path",
    "rgb_array",
    "StartEpisode",
    "WriteEpisodeRecording",
]

NEVER_AGAIN = 1e6
"""The latches' period (s): longer than any episode, so they sample once."""


def check_scene_scenario(scenario: Scenario, task: str) -> None:
    """Raises ValueError unless `scenario` is a Scenario of `task` with a scene."""
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario; got {type(scenario).__name__}")
    if scenario.task != task or not scenario.scene:
        article = "an" if task[0] in "aeiou" else "a"
        raise ValueError(
            f"scenario must be {article} {task!r} task with scene: true; got "
            f"task={scenario.task!r}, scene={scenario.scene!r}"
        )


def checked_options(options, options_type: type):
    """`options` (None: `options_type()`), validated.

    Raises:
        ValueError: not an `options_type`, or its Validate's.
    """
    options = options_type() if options is None else options
    if not isinstance(options, options_type):
        raise ValueError(f"options must be {options_type.__name__}; got {type(options).__name__}")
    options.validate()
    return options


def PolicyKernels(policy: LeafSystem, n_dofs: int, rows: str) -> int:
    """K of a policy's `n_dofs` K "weights" output, after checking its ports and its
    declared ``n_kernels`` (where it has one); `rows` names the weights' rows in the message.

    Raises:
        ValueError: not a LeafSystem, no "color_image" input or "weights" output, a size that
            is not `n_dofs` x K with K >= 2, or one that contradicts ``n_kernels``.
    """
    if not isinstance(policy, LeafSystem):
        raise ValueError(f"policy must be a LeafSystem; got {type(policy).__name__}")
    if not policy.HasInputPort("color_image"):
        raise ValueError(f"policy {policy.get_name()!r} has no input port 'color_image'")
    if not policy.HasOutputPort("weights"):
        raise ValueError(f"policy {policy.get_name()!r} has no output port 'weights'")
    size = policy.GetOutputPort("weights").size()
    declared = getattr(policy, "n_kernels", None)
    if size % n_dofs != 0 or size < 2 * n_dofs:
        raise ValueError(
            f"policy {policy.get_name()!r}: output 'weights' has size {size}; expected "
            f"{n_dofs} x K with K >= 2 ({rows} rows of the DMP weights)"
        )
    k = size // n_dofs
    if declared is not None and int(declared) != k:
        raise ValueError(
            f"policy {policy.get_name()!r}: output 'weights' has size {size} but the policy "
            f"declares n_kernels = {declared} (expected size {n_dofs * int(declared)})"
        )
    return k


def AddLatch(
    builder: DiagramBuilder, name: str, model_value, source: OutputPort, capture_time: float
) -> ZeroOrderHold:
    """Adds the ZeroOrderHold `name` of abstract values like `model_value` that samples
    `source` once, at `capture_time` (s); returns it."""
    hold = builder.AddNamedSystem(
        name, ZeroOrderHold(NEVER_AGAIN, AbstractValue.Make(model_value), capture_time)
    )
    builder.Connect(source, hold.get_input_port())
    return hold


def AddCameraLatches(
    builder: DiagramBuilder, station: Station, capture_time: float
) -> tuple[ZeroOrderHold, ZeroOrderHold]:
    """Adds "camera.image_hold" and "camera.pose_hold", latching the station's camera image and
    pose at `capture_time` (s); returns them (image, pose)."""
    camera = station.info.camera_info
    ports = station.diagram.GetOutputPort
    image = ImageRgba8U(camera.width(), camera.height())
    image_hold = AddLatch(
        builder, "camera.image_hold", image, ports("camera.rgb_image"), capture_time
    )
    pose_hold = AddLatch(
        builder, "camera.pose_hold", RigidTransform(), ports("camera.X_WC"), capture_time
    )
    return image_hold, pose_hold


def AddPolicy(builder: DiagramBuilder, policy: LeafSystem, image_hold: ZeroOrderHold) -> OutputPort:
    """Adds `policy` (named "policy" when unnamed) reading the latched image, exports its
    "weights" as "policy.weights" and returns that port."""
    if not policy.get_name():
        policy.set_name("policy")
    builder.AddSystem(policy)
    builder.Connect(image_hold.get_output_port(), policy.GetInputPort("color_image"))
    weights = policy.GetOutputPort("weights")
    builder.ExportOutput(weights, "policy.weights")
    return weights


def ExportStationOutputs(
    builder: DiagramBuilder,
    station: Station,
    names: tuple[str, ...],
    image_hold: ZeroOrderHold,
    pose_hold: ZeroOrderHold,
) -> None:
    """Exports the station's output ports `names` under their names, then the latched image and
    pose as "camera.rgb_image_captured" and "camera.X_WC_captured"."""
    for name in names:
        builder.ExportOutput(station.diagram.GetOutputPort(name), name)
    builder.ExportOutput(image_hold.get_output_port(), "camera.rgb_image_captured")
    builder.ExportOutput(pose_hold.get_output_port(), "camera.X_WC_captured")


def rgb_array(image: ImageRgba8U) -> np.ndarray:
    """The image's RGB channels, a uint8 copy of shape (H, W, 3)."""
    return np.array(image.data[:, :, :3], dtype=np.uint8, copy=True)


def project_pixel_path(
    path_px: np.ndarray,
    camera: CameraInfo,
    X_WC: RigidTransform,
    plane_point_W: np.ndarray,
    plane_normal_W: np.ndarray,
) -> np.ndarray:
    """Pixel points (N, 2) -> their rays' hits on the plane (m, world), shape (N, 3)."""
    return project_pixel_to_plane(
        path_px, *intrinsics_from_camera_info(camera), X_WC, plane_point_W, plane_normal_W
    )


class _BuiltDiagram(Protocol):
    diagram: Diagram
    meshcat: Meshcat | None

    def CreateContext(self) -> Context: ...


def StartEpisode(
    built: _BuiltDiagram,
    configure: Callable[[Context], None] | None,
    record_html: str | Path | None,
    maker: str,
) -> tuple[Context, Simulator]:
    """A fresh context (passed to `configure`) and its initialised Simulator, with the
    Meshcat recording started when `record_html` is given.

    Raises:
        ValueError: `record_html` for a diagram built without a Meshcat (by `maker`).
    """
    if record_html is not None and built.meshcat is None:
        raise ValueError(f"record_html needs a diagram built with a meshcat ({maker})")
    context = built.CreateContext()
    if configure is not None:
        configure(context)
    simulator = Simulator(built.diagram, context)
    if built.meshcat is not None and record_html is not None:
        built.meshcat.StartRecording(set_visualizations_while_recording=False)
    simulator.Initialize()
    return context, simulator


def WriteEpisodeRecording(meshcat: Meshcat | None, record_html: str | Path | None) -> str | None:
    """Stops the recording `StartEpisode` started, writes it to `record_html` as static HTML
    (parents created) and deletes it from the Meshcat; returns the path written, or None when
    there is nothing to write."""
    if meshcat is None or record_html is None:
        return None
    meshcat.StopRecording()
    meshcat.PublishRecording()
    path = Path(record_html)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml(), encoding="utf-8")
    meshcat.DeleteRecording()
    return str(path)
