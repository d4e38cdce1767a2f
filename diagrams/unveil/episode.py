"""The closed-loop stem-unveiling diagram: camera image -> policy -> DMP -> plane -> tool arm.

    station "camera.rgb_image" --> ZeroOrderHold (sampled once, at capture_time) --> policy
    policy "weights" (2K, normalised image coordinates)
        --> DmpTrajectorySource (T_f = tau, starting at the approach's end)
        --> x (width, height) --> ImageToPlaneProjection --> ApproachThenFollow "p_W_path"
    policy "weights" --> PathEndpoints --> x (width, height) --> ImageToPlaneProjection (x2)
        --> ApproachThenFollow "p_W_start", "p_W_end"
    station "camera.X_WC" --> ZeroOrderHold (same instant) --> the projections and the
        policy's "X_WC" input where it has one (a view-conditioned network, with the station's
        task plane and the camera's intrinsics on its "task_plane" and "camera_intrinsics"
        inputs)
    ApproachThenFollow "X_WT" --> station "tool_arm.desired_pose" (differential IK, tool arm)

The image and the camera pose are latched once, so the policy (a network) runs once per
episode and the camera renders once before the end; everything downstream is cached on the
latched values. The path is projected onto the task plane pushed `insertion_depth` behind the
leaves' mean plane, so the fingers reach through every leaf layer (the leaves hang within a
few millimetres of the task plane) without touching the stems and bunches behind them.

Exported output ports: ``camera.rgb_image``, ``camera.label_image``, ``camera.X_WC`` and
``tool_arm.X_WT`` (the station's, live), ``camera.rgb_image_captured`` and
``camera.X_WC_captured`` (the latched image and pose), ``policy.weights`` (2 K, the policy's,
executed as they are: the DMP and the endpoints read them).

`RunUnveilEpisode` builds the diagram, simulates until the tool has held the path's end for
`hold_duration`, and measures the success from the camera (`rgb2dmp.diagrams.unveil.success`).
`RunUnveil` runs an episode of an already built diagram (fresh context each time), so a
caller that changes only a policy's parameters (the demonstrator) builds once.

Episode timeline (defaults, s): capture 0, approach 0.3-1.9, DMP 1.9-5.9, hold to 6.4.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.framework import BasicVector, Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ZeroOrderHold

from rgb2dmp.diagrams.episodes.policy_wiring import (
    AddCameraLatches,
    AddPolicy,
    ExportStationOutputs,
    PolicyKernels,
    StartEpisode,
    WriteEpisodeRecording,
    check_scene_scenario,
    checked_options,
    project_pixel_path,
    rgb_array,
)
from rgb2dmp.diagrams.episodes.timing import EpisodeTiming
from rgb2dmp.diagrams.station.scenario import Scenario
from rgb2dmp.diagrams.station.station import InitializeStationContext, MakeStation, Station
from rgb2dmp.diagrams.unveil.success import MeasureStemVisibility, StemVisibility
from rgb2dmp.system.constant_sources import ConstantVector
from rgb2dmp.system.dmp_path import kernel_matrix
from rgb2dmp.system.dmp_source import DmpTrajectorySource
from rgb2dmp.system.projection import ImageToPlaneProjection
from rgb2dmp.system.tool_motion import ApproachThenFollow, PathEndpoints

__all__ = [
    "UnveilDiagram",
    "UnveilOptions",
    "UnveilResult",
    "MakeUnveilDiagram",
    "RunUnveil",
    "RunUnveilEpisode",
]

N_DOFS = 2
"""The path's DoFs: image x and y."""

MIN_CHORD_PX = 1.0
"""A path whose start and end are closer (pixels) is refused: no start -> end direction."""

TOOL_SAMPLE_PERIOD = 0.02
"""Period (s) of the result's tool positions, from the DMP's start to the end."""


@dataclass
class UnveilOptions:
    """Timing and geometry of an unveil episode.

    Attributes:
        capture_time: when the camera image (and the camera pose) is latched (s).
        approach_start: when the tool leaves its home pose (s), > capture_time.
        approach_duration: length of the quintic approach to the path's start (s).
        standoff: distance in front of the task plane the approach passes through (m).
        tau: duration T_f of the DMP (s).
        hold_duration: time the tool holds the path's end before the success is measured (s).
        insertion_depth: how far behind the task plane (along -normal) the tool's finger tips
            move (m); see the module docstring.
        n_path_samples: phases at which the result's path is sampled.
    """

    capture_time: float = 0.0
    approach_start: float = 0.3
    approach_duration: float = 1.6
    standoff: float = 0.06
    tau: float = 4.0
    hold_duration: float = 0.5
    insertion_depth: float = 0.012
    n_path_samples: int = 100

    def validate(self) -> None:
        """Raises ValueError naming the first bad field."""
        for name in ("approach_duration", "tau"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be > 0 s; got {value!r}")
        for name in ("capture_time", "hold_duration", "standoff", "insertion_depth"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be >= 0; got {value!r}")
        if not self.approach_start > self.capture_time:
            raise ValueError(
                f"approach_start ({self.approach_start} s) must be after capture_time "
                f"({self.capture_time} s)"
            )
        if self.n_path_samples < 2:
            raise ValueError(f"n_path_samples must be >= 2; got {self.n_path_samples!r}")

    @property
    def follow_start_time(self) -> float:
        """When the DMP starts (s)."""
        return self.approach_start + self.approach_duration

    @property
    def end_time(self) -> float:
        """When the episode ends and the success is measured (s)."""
        return self.follow_start_time + self.tau + self.hold_duration


@dataclass
class UnveilDiagram:
    """A built unveil diagram and handles into it.

    Attributes:
        diagram: the Diagram (station + latch + policy + DMP + projections + tool motion).
        station: the station inside it (its diagram and StationInfo).
        policy: the policy system.
        n_kernels: K of the policy's weights.
        options: the UnveilOptions used.
        image_hold: ZeroOrderHold of the camera image.
        pose_hold: ZeroOrderHold of the camera pose X_WC.
        dmp: the DmpTrajectorySource (normalised image coordinates).
        path_projection: ImageToPlaneProjection of the path point.
        motion: the ApproachThenFollow system.
        plane_point_W, plane_normal_W: the plane the tool moves in (m, world).
        meshcat: the Meshcat visualised in, or None.
    """

    diagram: Diagram
    station: Station
    policy: LeafSystem
    n_kernels: int
    options: UnveilOptions
    image_hold: ZeroOrderHold
    pose_hold: ZeroOrderHold
    dmp: DmpTrajectorySource
    path_projection: ImageToPlaneProjection
    motion: ApproachThenFollow
    plane_point_W: np.ndarray
    plane_normal_W: np.ndarray
    meshcat: Meshcat | None = None

    @property
    def image_size_wh(self) -> tuple[int, int]:
        camera = self.station.info.camera_info
        return camera.width(), camera.height()

    def CreateContext(self) -> Context:
        """A default context, with the station's differential IK initialised."""
        context = self.diagram.CreateDefaultContext()
        InitializeStationContext(self.station.info, context)
        return context


@dataclass
class UnveilResult:
    """The outcome of one unveil episode.

    Attributes:
        visible_stem_fraction: the success metric (see `rgb2dmp.diagrams.unveil.success`).
        success: visible_stem_fraction >= SUCCESS_VISIBLE_FRACTION.
        visibility: the metric's details.
        image_before: the RGB image the policy saw, uint8, shape (H, W, 3).
        image_after: the RGB image at the end, uint8, shape (H, W, 3).
        weights: the policy's weights W (executed as they are), shape (2, K), normalised
            image coordinates.
        path_px: the path W phi(s) in pixels at n_path_samples phases, shape (N, 2).
        path_W: the same path on the tool's plane, world (m), shape (N, 3).
        tool_path_W: the tool frame's position every TOOL_SAMPLE_PERIOD from the DMP's start
            to the end, world (m), shape (M, 3), with its times in tool_path_t (s), (M,).
        X_WC: the camera pose at capture time (4 x 4).
        timing: wall-clock times.
        record_html: the Meshcat recording written, or None.
    """

    visible_stem_fraction: float
    success: bool
    visibility: StemVisibility
    image_before: np.ndarray
    image_after: np.ndarray
    weights: np.ndarray
    path_px: np.ndarray
    path_W: np.ndarray
    tool_path_W: np.ndarray
    tool_path_t: np.ndarray
    X_WC: np.ndarray
    timing: EpisodeTiming = field(default_factory=EpisodeTiming)
    record_html: str | None = None


class NormalizedToPixels(LeafSystem):
    """Normalised image coordinates (x / width, y / height) -> pixels.

    Input port: normalized_xy (2). Output port: pixel_xy (2), computed from the input only
    (a MatrixGain's output also depends on time, which would re-run everything downstream of a
    constant path endpoint at every step).
    """

    def __init__(self, width: float, height: float):
        super().__init__()
        self._scale = np.array([float(width), float(height)])
        self._input = self.DeclareVectorInputPort("normalized_xy", BasicVector(2))
        self.DeclareVectorOutputPort(
            "pixel_xy",
            BasicVector(2),
            lambda context, output: output.SetFromVector(self._input.Eval(context) * self._scale),
            prerequisites_of_calc={self._input.ticket()},
        )


def MakeUnveilDiagram(
    scenario: Scenario,
    policy: LeafSystem,
    meshcat: Meshcat | None = None,
    *,
    options: UnveilOptions | None = None,
) -> UnveilDiagram:
    """Builds the unveil diagram around the station (see the module docstring).

    Args:
        scenario: an "unveil" scenario with a scene (copied by the station, never modified).
        policy: a LeafSystem with input "color_image" (ImageRgba8U) and output "weights"
            (2 K, normalised image coordinates); not yet part of any diagram.
        meshcat: a Meshcat to visualise in, or None.
        options: timing and geometry; None for UnveilOptions().

    Returns:
        The UnveilDiagram.

    Raises:
        ValueError: a scenario that is not an unveil task with a scene, a policy without the
            ports or with a weights size that is not 2 x K, bad options.
    """
    check_scene_scenario(scenario, "unveil")
    n_kernels = PolicyKernels(policy, N_DOFS, "x and y")
    options = checked_options(options, UnveilOptions)

    station = MakeStation(scenario, meshcat)
    info = station.info
    camera = info.camera_info
    width, height = camera.width(), camera.height()
    n_W = np.asarray(info.scene.task_plane_normal_W, dtype=float)
    n_W = n_W / np.linalg.norm(n_W)
    plane_point_W = (
        np.asarray(info.scene.task_plane_point_W, dtype=float) - options.insertion_depth * n_W
    )
    intrinsics = (camera.focal_x(), camera.focal_y(), camera.center_x(), camera.center_y())

    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station.diagram)
    image_hold, pose_hold = AddCameraLatches(builder, station, options.capture_time)
    weights = AddPolicy(builder, policy, image_hold)
    if policy.HasInputPort("X_WC"):
        builder.Connect(pose_hold.get_output_port(), policy.GetInputPort("X_WC"))
    constants = {
        "task_plane": np.r_[info.task_plane_point_W, info.task_plane_normal_W],
        "camera_intrinsics": np.array(intrinsics, dtype=float),
    }
    for name, value in constants.items():
        if policy.HasInputPort(name):
            source = builder.AddNamedSystem(name, ConstantVector(value))
            builder.Connect(source.get_output_port(), policy.GetInputPort(name))

    dmp = builder.AddNamedSystem("dmp", DmpTrajectorySource(N_DOFS, n_kernels, options.tau))
    builder.Connect(weights, dmp.GetInputPort("weights"))
    start_time = builder.AddNamedSystem(
        "dmp.start_time", ConstantVector([options.follow_start_time])
    )
    builder.Connect(start_time.get_output_port(), dmp.GetInputPort("start_time"))
    endpoints = builder.AddNamedSystem("dmp.endpoints", PathEndpoints(N_DOFS, n_kernels))
    builder.Connect(weights, endpoints.GetInputPort("weights"))

    projections = {}
    for name, port in (
        ("path", dmp.GetOutputPort("position")),
        ("start", endpoints.GetOutputPort("start")),
        ("end", endpoints.GetOutputPort("end")),
    ):
        gain = builder.AddNamedSystem(f"{name}.to_pixels", NormalizedToPixels(width, height))
        projection = builder.AddNamedSystem(
            f"{name}.projection", ImageToPlaneProjection(*intrinsics, plane_point_W, n_W)
        )
        builder.Connect(port, gain.get_input_port())
        builder.Connect(gain.get_output_port(), projection.GetInputPort("pixel_xy"))
        builder.Connect(pose_hold.get_output_port(), projection.GetInputPort("X_WC"))
        projections[name] = projection

    motion = builder.AddNamedSystem(
        "tool_motion",
        ApproachThenFollow(
            info.X_WT_home,
            info.X_WC.rotation().col(2),
            n_W,
            t_begin=options.approach_start,
            approach_duration=options.approach_duration,
            standoff=options.standoff,
        ),
    )
    builder.Connect(projections["path"].GetOutputPort("p_W"), motion.GetInputPort("p_W_path"))
    builder.Connect(projections["start"].GetOutputPort("p_W"), motion.GetInputPort("p_W_start"))
    builder.Connect(projections["end"].GetOutputPort("p_W"), motion.GetInputPort("p_W_end"))
    builder.Connect(
        motion.GetOutputPort("X_WT"), station.diagram.GetInputPort("tool_arm.desired_pose")
    )
    ExportStationOutputs(
        builder,
        station,
        ("camera.rgb_image", "camera.label_image", "tool_arm.X_WT", "camera.X_WC"),
        image_hold,
        pose_hold,
    )
    diagram = builder.Build()
    diagram.set_name("unveil")
    return UnveilDiagram(
        diagram=diagram,
        station=station,
        policy=policy,
        n_kernels=n_kernels,
        options=options,
        image_hold=image_hold,
        pose_hold=pose_hold,
        dmp=dmp,
        path_projection=projections["path"],
        motion=motion,
        plane_point_W=plane_point_W,
        plane_normal_W=n_W,
        meshcat=meshcat,
    )


def RunUnveil(
    unveil: UnveilDiagram,
    *,
    configure: Callable[[Context], None] | None = None,
    record_html: str | Path | None = None,
) -> UnveilResult:
    """Simulates one episode of a built unveil diagram in a fresh context.

    Args:
        unveil: the diagram (reusable: every call starts from its default context).
        configure: called with the fresh root context before the simulation starts (e.g. to
            set a policy's parameters).
        record_html: write the Meshcat recording of the episode to this HTML file; needs the
            diagram built with a Meshcat.

    Returns:
        The UnveilResult.

    Raises:
        ValueError: `record_html` without a Meshcat; a policy whose weights are non-finite or
            whose path's start and end are under MIN_CHORD_PX apart (checked before the tool
            moves).
    """
    options = unveil.options
    diagram, info = unveil.diagram, unveil.station.info
    timing = EpisodeTiming()
    start = time.perf_counter()
    context, simulator = StartEpisode(unveil, configure, record_html, "MakeUnveilDiagram")

    # The capture: the latch samples at capture_time, at the start of the next step.
    t0 = time.perf_counter()
    capture_end = options.capture_time + info.plant.time_step()
    simulator.AdvanceTo(capture_end)
    timing.capture = time.perf_counter() - t0
    t0 = time.perf_counter()
    weights = np.array(diagram.GetOutputPort("policy.weights").Eval(context), dtype=float)
    timing.perception = time.perf_counter() - t0
    weights = weights.reshape(N_DOFS, unveil.n_kernels)
    if not np.all(np.isfinite(weights)):
        raise ValueError(f"policy {unveil.policy.get_name()!r} output non-finite weights")
    width, height = unveil.image_size_wh
    ends_px = (weights @ kernel_matrix([0.0, 1.0], unveil.n_kernels)).T * [width, height]
    if np.linalg.norm(ends_px[1] - ends_px[0]) < MIN_CHORD_PX:
        raise ValueError(
            f"policy {unveil.policy.get_name()!r}: the path's start {ends_px[0].round(1)} and end "
            f"{ends_px[1].round(1)} px are under {MIN_CHORD_PX} px apart; the tool's "
            "orientation (fingers set by the start -> end direction) is undefined"
        )
    X_WC = diagram.GetOutputPort("camera.X_WC_captured").Eval(context)
    image_before = rgb_array(diagram.GetOutputPort("camera.rgb_image_captured").Eval(context))

    # The rest, with the tool's position sampled every TOOL_SAMPLE_PERIOD from the DMP's start.
    t0 = time.perf_counter()
    simulator.AdvanceTo(options.follow_start_time)
    tool_port = diagram.GetOutputPort("tool_arm.X_WT")
    n_samples = int(np.floor((options.end_time - options.follow_start_time) / TOOL_SAMPLE_PERIOD))
    sample_times = options.follow_start_time + TOOL_SAMPLE_PERIOD * np.arange(n_samples + 1)
    if options.end_time - sample_times[-1] > 1e-9:
        sample_times = np.append(sample_times, options.end_time)
    tool_t, tool_p = [], []
    for t in sample_times:
        simulator.AdvanceTo(float(t))
        tool_t.append(context.get_time())
        tool_p.append(tool_port.Eval(context).translation().copy())
    timing.simulation = time.perf_counter() - t0

    t0 = time.perf_counter()
    image_after = rgb_array(diagram.GetOutputPort("camera.rgb_image").Eval(context))
    visibility = MeasureStemVisibility(unveil.station.diagram, info, context, in_place=True)
    timing.rendering = time.perf_counter() - t0

    written = WriteEpisodeRecording(unveil.meshcat, record_html)

    s = np.linspace(0.0, 1.0, options.n_path_samples)
    path_px = (weights @ kernel_matrix(s, unveil.n_kernels)).T * np.array([width, height])
    path_W = project_pixel_path(
        path_px, info.camera_info, X_WC, unveil.plane_point_W, unveil.plane_normal_W
    )
    timing.total = time.perf_counter() - start
    timing.simulated = options.end_time
    return UnveilResult(
        visible_stem_fraction=visibility.visible_stem_fraction,
        success=visibility.success,
        visibility=visibility,
        image_before=image_before,
        image_after=image_after,
        weights=weights,
        path_px=path_px,
        path_W=path_W,
        tool_path_W=np.array(tool_p).reshape(-1, 3),
        tool_path_t=np.array(tool_t),
        X_WC=X_WC.GetAsMatrix4(),
        timing=timing,
        record_html=written,
    )


def RunUnveilEpisode(
    scenario: Scenario,
    policy: LeafSystem,
    *,
    meshcat: Meshcat | None = None,
    record_html: str | Path | None = None,
    options: UnveilOptions | None = None,
) -> UnveilResult:
    """Builds the unveil diagram for `scenario` and `policy` and runs one episode.

    Args:
        scenario: an "unveil" scenario (its scene_seed picks the scene).
        policy: the policy system (see `MakeUnveilDiagram`).
        meshcat: a Meshcat to visualise in; None makes a headless one when `record_html` is
            given and visualises nothing otherwise.
        record_html: write the episode's Meshcat recording to this HTML file.
        options: UnveilOptions; None for the defaults.

    Returns:
        The UnveilResult (timing.build included).
    """
    start = time.perf_counter()
    if meshcat is None and record_html is not None:
        meshcat = Meshcat()
    unveil = MakeUnveilDiagram(scenario, policy, meshcat, options=options)
    build = time.perf_counter() - start
    result = RunUnveil(unveil, record_html=record_html)
    result.timing.build = build
    result.timing.total += build
    return result
