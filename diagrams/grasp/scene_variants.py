"""Scene variants of a grasp demonstration: the paper's manual augmentation (Section V-B).

The paper's demonstrator, after each executed demo, rearranged the objects the demo never
touched (inserting, removing or swapping them away from the swept region) and kept the demo's
path as the label of every rearranged scene. Here the same is done on the clutter table, sparse
or dense (the demo's scene rebuilt from its seed, clutter and shape set):

- the swept region is what the gripper covers while it follows the demo's path: every path point
  on the table with the gripper and wrist behind it along its approach axis, widened by the
  gripper's half width (the demonstrator's corridor, `station.grippers.GRIPPER_LENGTH` and
  `GRIPPER_HALF_WIDTH`) and `CLEARANCE`;
- an object is movable when its footprint circle stays out of that region; the target never is,
  nor a dense scene's pile members (`ClutterScene.piled`: removing a base would leave its
  top in the air, nothing being simulated), which stay where they are;
- only what the camera sees is edited: objects whose footprint centre, on the table top, is in
  the image (an `in_view` test from the camera), so that every edit changes the image;
- a variant applies 1 to 3 edits to the demo's layout: "remove" a movable object (parked off
  the table), "insert" a spare object (`scene.with_spare_objects`: a kind other than the
  target's, of the scene's clutter and shape set) at a free spot out of the swept region,
  "swap" a movable object for a spare placed at its spot (when the spare's footprint fits
  there);
- free spots keep the scene's gap between footprint circles (`scene.OBJECT_GAP`) from every
  object on the table, pile members included, and lie in the placement area of the table
  (`scene.table_area`);
- every object keeps its own height as drawn (a pile's top stands on its base); a spare is put
  on the table at the height of the objects standing there (the target's: 1 mm above the top).

`plan_variant` is numpy only; `RenderVariants` builds one station with the spares parked and
renders each variant by moving free bodies in a context (no simulation: the demo's image is
captured before anything moves).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from rgb2dmp.diagrams.episodes.policy_wiring import project_pixel_path, rgb_array
from rgb2dmp.diagrams.grasp.scene import (
    OBJECT_GAP,
    SPARE_PARKING_W,
    ClutterScene,
    make_clutter_scene,
    table_area,
    with_spare_objects,
)
from rgb2dmp.diagrams.grasp.task import GraspSpec, grasp_scenario
from rgb2dmp.diagrams.station.camera import BodyLabel
from rgb2dmp.diagrams.station.grippers import GRIPPER_HALF_WIDTH, GRIPPER_LENGTH
from rgb2dmp.diagrams.station.station import MakeStation
from rgb2dmp.system.grasp_geometry import image_yaw_to_world
from rgb2dmp.system.pinhole import intrinsics_from_camera_info, project_world_to_pixel

__all__ = [
    "CLEARANCE",
    "N_SPARES",
    "Placement",
    "plan_variant",
    "RenderVariants",
    "swept_points",
]

CLEARANCE = 0.02
"""Extra distance an edited object keeps from the swept region (m)."""
N_SPARES = 6
"""Spare objects parked beside each demo's scene for the variants' insertions and swaps."""
_SPOT_TRIES = 200
_VIEW_MARGIN = 20
"""px: an edited object's centre lies this far inside the image."""


@dataclass(frozen=True)
class Placement:
    """An object on the table in a variant: footprint centre (m, world x, y), yaw (rad) and the
    height of its body frame (its bottom face's centre; m, world z)."""

    x: float
    y: float
    yaw: float
    z: float


def swept_points(path_W: np.ndarray, yaw_W: np.ndarray, step: float = 0.01) -> np.ndarray:
    """Points (M, 2) of the gripper's centre line while it follows a path: each path point and
    the points behind it along its approach axis up to `GRIPPER_LENGTH`, every `step` (m).

    Args:
        path_W: the path on the table, shape (N, 2) or (N, 3) (m, world; z ignored).
        yaw_W: the approach axis's world yaw at each point, shape (N,) (rad).
    """
    p = np.asarray(path_W, dtype=float)[:, :2]
    yaw = np.asarray(yaw_W, dtype=float).reshape(-1)
    if len(p) != len(yaw) or len(p) == 0:
        raise ValueError(
            f"path_W and yaw_W must be non-empty and of one length: {p.shape}, {yaw.shape}"
        )
    back = np.arange(0.0, GRIPPER_LENGTH + 1e-9, step)
    u = np.stack([np.cos(yaw), np.sin(yaw)], axis=1)
    return (p[:, None, :] - back[None, :, None] * u[:, None, :]).reshape(-1, 2)


def _clear(x: float, y: float, r: float, swept: np.ndarray) -> bool:
    """A footprint of radius `r` at (x, y) keeps out of the swept region."""
    d = np.min(np.hypot(swept[:, 0] - x, swept[:, 1] - y))
    return bool(d - r >= GRIPPER_HALF_WIDTH + CLEARANCE)


def plan_variant(
    scene: ClutterScene,
    n_original: int,
    swept: np.ndarray,
    in_view: Callable[[float, float], bool],
    rng: np.random.Generator,
    fixed: frozenset[str] = frozenset(),
) -> tuple[dict[str, Placement | None], list[dict]]:
    """One variant's layout: 1 to 3 edits of the demo's layout (see the module docstring).

    Args:
        scene: the demo's scene with its spares (`with_spare_objects`): objects[:n_original] are
            the demo's, the rest spares.
        n_original: how many of scene.objects are the demo's.
        swept: `swept_points` of the demo's path.
        in_view: (x, y) on the table (m, world) -> whether the camera sees that point.
        rng: the variant's generator.
        fixed: names of the demo's objects never edited (`ClutterScene.piled`).

    Returns:
        (layout, edits): layout maps every object's name to its Placement, or None where it is
        off the table (parked); edits lists {"op", "object", ["spare"], ["x", "y", "yaw"]} in the
        order applied: 1 to 3 of them, fewer (none) only when nothing can be edited.
    """
    radius = {o.name: o.footprint_radius for o in scene.objects}
    table_z = float(scene.target.pose.translation()[2])  # the target stands on the table
    layout: dict[str, Placement | None] = {}
    for k, item in enumerate(scene.objects):
        if k < n_original:
            p = item.pose.translation()
            yaw = math.atan2(
                item.pose.rotation().matrix()[1, 0], item.pose.rotation().matrix()[0, 0]
            )
            layout[item.name] = Placement(float(p[0]), float(p[1]), yaw, float(p[2]))
        else:
            layout[item.name] = None
    x_lim, y_lim = table_area(scene)

    def free(x: float, y: float, r: float, ignore: str | None = None) -> bool:
        if not (x_lim[0] + r <= x <= x_lim[1] - r and y_lim[0] + r <= y <= y_lim[1] - r):
            return False
        if not in_view(x, y):
            return False
        for name, place in layout.items():
            if place is None or name == ignore:
                continue
            if math.hypot(x - place.x, y - place.y) < r + radius[name] + OBJECT_GAP:
                return False
        return _clear(x, y, r, swept)

    def movable() -> list[str]:
        return [
            name
            for name, place in layout.items()
            if place is not None
            and name != scene.target_name
            and name not in fixed
            and in_view(place.x, place.y)
            and _clear(place.x, place.y, radius[name], swept)
        ]

    def parked_spares() -> list[str]:
        return [o.name for o in scene.objects[n_original:] if layout[o.name] is None]

    edits: list[dict] = []
    wanted = int(rng.integers(1, 4))
    for _ in range(4 * wanted):  # an insertion or a swap may find no room; it is redrawn
        if len(edits) == wanted:
            break
        ops = []
        if movable():
            ops += ["remove", "swap"] if parked_spares() else ["remove"]
        if parked_spares():
            ops.append("insert")
        if not ops:
            break
        op = ops[int(rng.integers(len(ops)))]
        if op == "remove":
            names = movable()
            name = names[int(rng.integers(len(names)))]
            layout[name] = None
            edits.append({"op": "remove", "object": name})
        elif op == "insert":
            spares = parked_spares()
            spare = spares[int(rng.integers(len(spares)))]
            r = radius[spare]
            for _ in range(_SPOT_TRIES):
                x, y = float(rng.uniform(*x_lim)), float(rng.uniform(*y_lim))
                if free(x, y, r):
                    yaw = float(rng.uniform(-math.pi, math.pi))
                    layout[spare] = Placement(x, y, yaw, table_z)
                    edits.append({"op": "insert", "object": spare, "x": x, "y": y, "yaw": yaw})
                    break
        else:
            names, spares = movable(), parked_spares()
            name = names[int(rng.integers(len(names)))]
            spare = spares[int(rng.integers(len(spares)))]
            at = layout[name]
            if free(at.x, at.y, radius[spare], ignore=name):
                yaw = float(rng.uniform(-math.pi, math.pi))
                layout[name], layout[spare] = None, Placement(at.x, at.y, yaw, table_z)
                edits.append(
                    {"op": "swap", "object": name, "spare": spare, "x": at.x, "y": at.y, "yaw": yaw}
                )
    return layout, edits


def RenderVariants(
    scene_seed: int,
    target_kind: str,
    path_px: np.ndarray,
    n: int,
    seed: int,
    clutter: str = "sparse",
    shapes: str = "seen",
):
    """Renders `n` variants of the grasp demo on clutter scene `scene_seed`.

    The demo's image must be of the scene as drawn from its seed (a first attempt's: a second
    attempt's scene is the one the first left).

    Args:
        scene_seed: the demo's scene seed.
        target_kind: its target's kind.
        path_px: the demo's path in pixels with its image yaw, shape (N, 3).
        n: how many variants, >= 0; variant 0 of n = 0 is not rendered.
        seed: the seed of the spares and of every variant's edits.
        clutter: the scene's clutter, one of `scene.CLUTTERS`.
        shapes: its shape set, one of `everyday_shapes.SHAPE_SETS` ("unseen" with the dense
            clutter only).

    Returns:
        (reference, variants): the unedited scene's (rgb, target mask) as rendered here (equal
        to the demo's captured image), and per variant a dict {"rgb" uint8 (H, W, 3),
        "target_mask" bool (H, W), "edits"}.
    """
    scenario = grasp_scenario(
        GraspSpec(int(scene_seed), target_kind, clutter=clutter, shapes=shapes)
    )
    base = make_clutter_scene(scenario.scene_seed, scenario.scene_config)
    # The spares and the edits of each demo's scene are its own: drawn from (seed, scene seed).
    spare_seed = int(np.random.default_rng([int(seed), int(scene_seed), 0]).integers(2**31))
    scene = with_spare_objects(base, spare_seed, N_SPARES)
    station = MakeStation(scenario, scene=scene)
    info = station.info
    plant = info.plant
    context = station.CreateContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    rgb_port = station.diagram.GetOutputPort("camera.rgb_image")
    label_port = station.diagram.GetOutputPort("camera.label_image")
    target_label = BodyLabel(plant, plant.GetBodyByName(scene.target_name, info.scene_instance))
    bodies = {o.name: plant.GetBodyByName(o.name, info.scene_instance) for o in scene.objects}
    # Off the table: a spare stays where with_spare_objects parked it, a removed object of the
    # demo's goes to a row of its own beside them.
    parked = {o.name: o.pose for o in scene.objects[len(base.objects) :]}
    for k, item in enumerate(base.objects):
        parked[item.name] = RigidTransform(SPARE_PARKING_W + [0.3 * k, -0.6, 0.0])
    fixed = base.piled

    def render():
        rgb = rgb_array(rgb_port.Eval(context))
        mask = np.asarray(label_port.Eval(context).data[:, :, 0]) == target_label
        return rgb, mask

    reference = render()
    path = np.asarray(path_px, dtype=float)
    path_W = project_pixel_path(
        path[:, :2],
        info.camera_info,
        info.X_WC,
        scene.task_plane_point_W,
        scene.task_plane_normal_W,
    )
    yaw_W = image_yaw_to_world(path[:, 2], info.X_WC.rotation().matrix())
    swept = swept_points(path_W, yaw_W)
    fx, fy, cx, cy = intrinsics_from_camera_info(info.camera_info)
    width, height = info.camera_info.width(), info.camera_info.height()

    def in_view(x: float, y: float) -> bool:
        u, v = project_world_to_pixel([x, y, scene.table_top_z], fx, fy, cx, cy, info.X_WC)
        return bool(
            _VIEW_MARGIN <= u < width - _VIEW_MARGIN and _VIEW_MARGIN <= v < height - _VIEW_MARGIN
        )

    rng = np.random.default_rng([int(seed), int(scene_seed), 1])
    variants = []
    for _ in range(int(n)):
        layout, edits = plan_variant(scene, len(base.objects), swept, in_view, rng, fixed)
        for name, place in layout.items():
            X = parked[name]
            if place is not None:
                X = RigidTransform(RollPitchYaw(0.0, 0.0, place.yaw), [place.x, place.y, place.z])
            plant.SetFreeBodyPose(plant_context, bodies[name], X)
        rgb, mask = render()
        variants.append({"rgb": rgb, "target_mask": mask, "edits": edits})
    return reference, variants
