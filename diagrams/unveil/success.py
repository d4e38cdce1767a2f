"""The success metric of stem unveiling, shared by the demonstrator and the evaluation.

visible stem fraction = (pixels of the target stem in the camera's label image after execution)
                        / (pixels of the target stem in a render from the same camera pose with
                           the leaves, the tool arm and its gripper removed).

The reference render is made on a clone of the final context: the perception role of those
bodies' geometry is removed in the clone (`SceneGraph.RemoveRole(context, ...)` on the
SceneGraph the camera renders from: the station's render mirror, matched by frame name), so the
diagram and the episode's context are untouched. Both images come from the same RgbdSensor,
so the ratio is independent of the stem's size in the image (distance, tilt) and of the parts
of the stem hidden by things that stay (the branch, the bunch itself).

The target is the bunch nearest the image centre: the bunch whose pixels in the reference
render have their centroid nearest the principal point. From the default viewpoint that is the
scene's ``target_index`` (the scene computes it geometrically); `StemVisibility` reports both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Role
from pydrake.systems.framework import Context

__all__ = [
    "SUCCESS_VISIBLE_FRACTION",
    "StemVisibility",
    "HiddenBodies",
    "label_image_array",
    "MeasureStemVisibility",
    "target_from_image",
    "visible_fraction",
]

SUCCESS_VISIBLE_FRACTION = 0.8
"""An episode succeeds when at least this fraction of the target stem is visible.

Why 0.8: the paper counts a trial as a success when the stem is unveiled, i.e. a person (or a
cutting tool's perception) can see it well enough to reach it; the real demonstrations were
kept only when the stem was "fully unveiled". A strict 1.0 would fail on a few edge pixels and
on a leaf's rim still touching the stem's silhouette, which do not hide the stem. 0.8 leaves at
most a fifth of the stem covered (for the scenes' 4-7 cm stems, at most about 1.4 cm).
Measured (default viewpoint, white background): stems behind their resting leaves, 40 scenes:
median 0.0, max 0.31; the demonstrator's executed sweeps, 92 episodes: 82 at >= 0.92 (most
at 1.0), 7 at 0.0-0.31, then 0.43, 0.69 and 0.74; the 143 accepted demos are all >= 0.885. The
threshold sits in that sparse gap: any value in [0.75, 0.88] gives the same outcomes.
"""


@dataclass(frozen=True)
class StemVisibility:
    """The outcome of the metric.

    Attributes:
        visible_stem_fraction: visible_pixels / unoccluded_pixels, in [0, 1]; 0 when the stem
            is not in view at all.
        visible_pixels: target-stem pixels in the camera's label image.
        unoccluded_pixels: target-stem pixels with the leaves and the tool arm removed.
        stem_index: index into ``scene.stems`` of the target (nearest the image centre).
        scene_target_index: the scene's own ``target_index``.
        success: visible_stem_fraction >= SUCCESS_VISIBLE_FRACTION.
    """

    visible_stem_fraction: float
    visible_pixels: int
    unoccluded_pixels: int
    stem_index: int
    scene_target_index: int
    success: bool


def label_image_array(image) -> np.ndarray:
    """The label values of a Drake ImageLabel16I as an int array, shape (height, width)."""
    data = np.asarray(image.data)
    if data.ndim != 3 or data.shape[2] != 1:
        raise ValueError(f"image must be a one-channel label image; got data shape {data.shape}")
    return data[:, :, 0].astype(np.int32)


def visible_fraction(label, reference_label, stem_label: int) -> tuple[int, int, float]:
    """(visible, unoccluded, fraction) pixel counts of `stem_label` in two label images.

    Args:
        label: label image after execution, int array, shape (H, W).
        reference_label: the same view with the occluders removed, shape (H, W).
        stem_label: the stem's render label value.

    Returns:
        (visible pixels, unoccluded pixels, visible / unoccluded clipped to [0, 1]; 0 when the
        stem has no unoccluded pixels).
    """
    label = np.asarray(label)
    reference_label = np.asarray(reference_label)
    if label.shape != reference_label.shape or label.ndim != 2:
        raise ValueError(
            f"label and reference_label must be 2-D of one shape; got {label.shape} and "
            f"{reference_label.shape}"
        )
    visible = int(np.count_nonzero(label == stem_label))
    unoccluded = int(np.count_nonzero(reference_label == stem_label))
    fraction = 0.0 if unoccluded == 0 else min(1.0, visible / unoccluded)
    return visible, unoccluded, fraction


def target_from_image(reference_label, bunch_labels, principal_point_xy) -> int | None:
    """Index of the bunch whose pixels' centroid is nearest the principal point.

    Args:
        reference_label: label image without occluders, int array, shape (H, W).
        bunch_labels: render label of each bunch, in the scene's stem order.
        principal_point_xy: (cx, cy) in pixels.

    Returns:
        The index into `bunch_labels`, or None if no bunch is in view.
    """
    best, best_d = None, np.inf
    cx, cy = principal_point_xy
    for i, value in enumerate(bunch_labels):
        ys, xs = np.nonzero(reference_label == value)
        if len(xs) == 0:
            continue
        d = float(np.hypot(xs.mean() - cx, ys.mean() - cy))
        if d < best_d:
            best, best_d = i, d
    return best


def _CameraSceneGraph(station_diagram, info):
    """The SceneGraph the station's camera renders from: its render mirror when it has one
    (a SceneGraph named "render_scene_graph" fed by a copy of the plant), else the plant's."""
    render_graph = getattr(info, "render_scene_graph", None)
    if render_graph is not None:
        return render_graph
    if station_diagram.HasSubsystemNamed("render_scene_graph"):
        return station_diagram.GetSubsystemByName("render_scene_graph")
    return info.scene_graph


def HiddenBodies(info) -> list:
    """The bodies removed for the reference render: every leaf body (a chain's petiole too), the
    tool arm and its gripper.

    Args:
        info: a `rgb2dmp.diagrams.station.station.StationInfo` of an unveil station.
    """
    plant, scene = info.plant, info.scene
    bodies = [
        plant.GetBodyByName(name, info.scene_instance)
        for leaf in scene.leaves
        for name in leaf.all_body_names()
    ]
    for instance in (info.tool_arm, info.tool_gripper):
        bodies += [plant.get_body(index) for index in plant.GetBodyIndices(instance)]
    return bodies


def MeasureStemVisibility(
    station_diagram,
    info,
    root_context: Context,
    threshold: float = SUCCESS_VISIBLE_FRACTION,
    *,
    in_place: bool = False,
) -> StemVisibility:
    """The visible fraction of the target stem in the camera's view of `root_context`.

    Args:
        station_diagram: the station Diagram (`Station.diagram`), itself or inside a larger
            diagram whose root context is `root_context`.
        info: the station's `StationInfo` (an unveil station, with its scene).
        root_context: the root context at the end of the episode; not modified unless
            `in_place`.
        threshold: the success threshold (SUCCESS_VISIBLE_FRACTION unless studying it).
        in_place: remove the roles in `root_context` itself instead of a clone (saves the
            clone and the cloned renderer's first frame, about 0.2-0.4 s; for a context that is
            not used again).

    Returns:
        The StemVisibility.

    Raises:
        ValueError: a station without a vine scene.
    """
    scene = info.scene
    if scene is None or not hasattr(scene, "stems") or info.scene_instance is None:
        raise ValueError("info must be the StationInfo of an unveil station with a vine scene")
    plant = info.plant
    label_port = station_diagram.GetOutputPort("camera.label_image")
    label = label_image_array(label_port.Eval(station_diagram.GetMyContextFromRoot(root_context)))

    reference_context = root_context if in_place else root_context.Clone()
    render_graph = _CameraSceneGraph(station_diagram, info)
    sg_context = render_graph.GetMyMutableContextFromRoot(reference_context)
    inspector = render_graph.model_inspector()
    frames = {inspector.GetName(f): f for f in inspector.GetAllFrameIds()}
    for body in HiddenBodies(info):
        name = f"{plant.GetModelInstanceName(body.model_instance())}::{body.name()}"
        frame_id = frames.get(name)
        if (
            frame_id is None
            or inspector.NumGeometriesForFrameWithRole(frame_id, Role.kPerception) == 0
        ):
            continue
        source_id = next(
            sid for sid in inspector.GetAllSourceIds() if inspector.BelongsToSource(frame_id, sid)
        )
        render_graph.RemoveRole(sg_context, source_id, frame_id, Role.kPerception)
    reference = label_image_array(
        label_port.Eval(station_diagram.GetMyContextFromRoot(reference_context))
    )

    def body_label(name: str) -> int:
        return int(plant.GetBodyByName(name, info.scene_instance).index())

    stem_labels = [body_label(stem.body_name) for stem in scene.stems]
    bunch_labels = [body_label(stem.bunch_body_name) for stem in scene.stems]
    camera = info.camera_info
    target = target_from_image(reference, bunch_labels, (camera.center_x(), camera.center_y()))
    if target is None:
        target = int(scene.target_index)
    visible, unoccluded, fraction = visible_fraction(label, reference, stem_labels[target])
    return StemVisibility(
        visible_stem_fraction=fraction,
        visible_pixels=visible,
        unoccluded_pixels=unoccluded,
        stem_index=int(target),
        scene_target_index=int(scene.target_index),
        success=bool(fraction >= threshold),
    )
