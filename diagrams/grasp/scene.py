"""The clutter scene: a table with everyday objects, one target among them, as one SDF.

Layout (world W, z up, metres):

- ``base`` (root link, welded to the world at identity by the station) is the table: a top
  0.60 m deep (x) x 1.00 m wide (y) x 0.04 m thick whose upper face is the plane
  z = ``table_top_z`` (default 0.72), centred at (``table_centre_x``, 0) (default x = 0.05),
  on four legs. The robots stand on the x < 0 side, beyond the table's near edge
  (x = table_centre_x - 0.30); the camera looks down at the table from above.
- Objects are free bodies (no joints: the parser gives each a floating joint) placed in the
  inner area of the top (4 cm from every edge), standing upright with a random yaw, their
  bottoms 1 mm above the top. Each object's body frame O sits at the centre of its footprint
  on its bottom face, z up. Footprints (circles in the table plane) never overlap, with a
  gap of at least 8 mm.
- One target, of one of four kinds ("mug", "can", "box", "ball"), is placed near the table
  centre and surrounded by 3-5 neighbours within 1-4 cm of it; the rest are scattered. The
  target is the scene's only object of its kind (the others are drawn from the other kinds).

Kinds: DISTRACTOR_KINDS; their sizes, masses and materials are in `primitive_shapes`.

Contact: the objects are compliant hydroelastic (`primitive_shapes`) and the table a rigid
hydroelastic top, so the station's plant should use ``contact_model:
hydroelastic_with_fallback`` (Drake's default); pairs without hydroelastic properties on both
sides (e.g. a gripper finger) fall back to point contact. The table's friction coefficient is
0.5.

Generation is two steps: `draw_clutter_layout` draws a `ClutterLayout` from (seed, config),
every random choice of the scene; `write_clutter_sdf` writes its SDF and draws nothing.
`make_clutter_scene` composes them.

This describes the sparse clutter (``ClutterSceneConfig.clutter`` "sparse"); "dense" draws the
dense one, everyday library shapes around a touched target (`dense_layout`,
`everyday_shapes`), on the same table and written the same way.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser

from rgb2dmp.diagrams.grasp import primitive_shapes
from rgb2dmp.diagrams.grasp.clutter_layout import (
    CLUTTERS,
    DROP,
    OBJECT_GAP,
    TABLE_SIZE_XY,
    ClutterLayout,
    ObjectLayout,
    TableLayout,
    placement_area,
    rounded_pose,
)
from rgb2dmp.diagrams.grasp.dense_layout import draw_dense_layout, draw_spare, pile_pairs
from rgb2dmp.diagrams.grasp.everyday_shapes import SHAPE_SETS, EverydayShape, everyday_link_body
from rgb2dmp.diagrams.grasp.primitive_shapes import DISTRACTOR_KINDS, ObjectShape
from rgb2dmp.diagrams.station import sdf_text
from rgb2dmp.system.target_kinds import TARGET_KINDS

__all__ = [
    "CLUTTERS",
    "DISTRACTOR_KINDS",
    "TARGET_KINDS",
    "ClutterLayout",
    "ClutterObject",
    "ClutterScene",
    "ClutterSceneConfig",
    "ObjectLayout",
    "ObjectShape",
    "TableLayout",
    "AddClutterScene",
    "make_clutter_scene",
    "OBJECT_GAP",
    "SPARE_PARKING_W",
    "table_area",
    "with_spare_objects",
    "draw_clutter_layout",
    "write_clutter_sdf",
]


_DISTRACTOR_WEIGHTS = np.array([2.0, 2.0, 2.0, 1.5, 1.5, 1.5, 0.5]) / 11.0

TABLE_THICKNESS = 0.04
_MODEL_NAME = "clutter"


@dataclass
class ClutterSceneConfig:
    """Parameters of the random clutter; every range is inclusive.

    Attributes:
        num_objects: (min, max) number of objects including the target, within [6, 15].
        target_kinds: Kinds the target is drawn from, a non-empty subset of TARGET_KINDS.
        target_kind: If not None, the target kind (one of TARGET_KINDS), overriding
            ``target_kinds``.
        num_neighbours: (min, max) objects placed right around the target, within [2, 6]
            (fewer if the objects run out).
        neighbour_gap: (min, max) gap between the target's and a neighbour's footprint (m),
            within [0.008, 0.10].
        table_top_z: Height of the table's upper face (m), in [0.40, 1.00].
        table_centre_x: x of the table centre (m), in [-0.30, 0.50].
        clutter: One of CLUTTERS: "sparse", this module's primitives, drawn with the fields
            above; "dense", everyday objects around a touched target and piles
            (`dense_layout`: its own numbers of objects and neighbours and its gaps).
        shapes: One of SHAPE_SETS, the dense clutter's library families: "seen" (the
            training shapes) or "unseen" (the held-out bands, `everyday_shapes`); a sparse
            scene's are "seen".
    """

    num_objects: tuple[int, int] = (6, 15)
    target_kinds: tuple[str, ...] = TARGET_KINDS
    target_kind: str | None = None
    num_neighbours: tuple[int, int] = (3, 5)
    neighbour_gap: tuple[float, float] = (0.01, 0.04)
    table_top_z: float = 0.72
    table_centre_x: float = 0.05
    clutter: str = "sparse"
    shapes: str = "seen"

    def validate(self) -> None:
        """Raises ValueError naming the first field out of its documented range."""
        sdf_text.check_range("num_objects", self.num_objects, 6, 15, integer=True)
        kinds = self.target_kinds
        if (
            not isinstance(kinds, (tuple, list))
            or not kinds
            or any(k not in TARGET_KINDS for k in kinds)
        ):
            raise ValueError(
                f"target_kinds: expected a non-empty subset of {TARGET_KINDS}, got {kinds!r}"
            )
        if self.target_kind is not None and self.target_kind not in TARGET_KINDS:
            raise ValueError(
                f"target_kind: expected None or one of {TARGET_KINDS}, got {self.target_kind!r}"
            )
        sdf_text.check_range("num_neighbours", self.num_neighbours, 2, 6, integer=True)
        sdf_text.check_range("neighbour_gap", self.neighbour_gap, 0.008, 0.10)
        sdf_text.check_value("table_top_z", self.table_top_z, 0.40, 1.00)
        sdf_text.check_value("table_centre_x", self.table_centre_x, -0.30, 0.50)
        if self.clutter not in CLUTTERS:
            raise ValueError(f"clutter: expected one of {CLUTTERS}, got {self.clutter!r}")
        if self.shapes not in SHAPE_SETS or (self.shapes != "seen" and self.clutter != "dense"):
            raise ValueError(
                f'shapes: expected one of {SHAPE_SETS} ("unseen" with the dense clutter), '
                f"got {self.shapes!r} with clutter {self.clutter!r}"
            )


@dataclass
class ClutterObject:
    """One object on the table.

    Attributes:
        name: Body name in the scene's model instance (also the SDF link name).
        kind: One of DISTRACTOR_KINDS.
        pose: X_WO, pose in world of the body frame O (bottom-face centre, z up) as placed.
        footprint_radius: Radius of the circle in the table plane that contains the object (m).
        height: Height (m).
        mass: Mass (kg).
        dims: Kind-specific sizes (m): radius/height, box size, ...
        link_body: The SDF of its link's inertial, visuals and collisions (no pose).
    """

    name: str
    kind: str
    pose: RigidTransform
    footprint_radius: float
    height: float
    mass: float
    dims: dict
    link_body: str = field(default="", repr=False)


@dataclass
class ClutterScene:
    """A generated clutter scene.

    Attributes:
        seed: The seed it was made from.
        config: The (validated, copied) config used.
        sdf: SDFormat 1.9 text of ONE model; root link ``base`` (the table), world coordinates.
        model_name: Name of the model in ``sdf``.
        table_top_z: Height of the table top (m).
        table_centre_W: Centre of the table's upper face, shape (3,), world (m).
        table_size_xy: (depth along x, width along y) of the top (m).
        objects: All objects, the target included.
        target_name: Body name of the target.
        target_kind: Kind of the target, one of TARGET_KINDS.
        task_plane_point_W: A point of the task plane (the table top), shape (3,).
        task_plane_normal_W: Its unit normal, +z (towards the robots' tools above it).
        piled: Names of the objects in a pile, bases and tops (`dense_layout.pile_pairs`);
            empty in a sparse scene.
    """

    seed: int
    config: ClutterSceneConfig
    sdf: str
    model_name: str
    table_top_z: float
    table_centre_W: np.ndarray
    table_size_xy: tuple[float, float]
    objects: list[ClutterObject]
    target_name: str
    target_kind: str
    task_plane_point_W: np.ndarray
    task_plane_normal_W: np.ndarray
    piled: frozenset[str] = frozenset()

    @property
    def target(self) -> ClutterObject:
        """The target object."""
        return next(o for o in self.objects if o.name == self.target_name)


FLOOR_SIZE = 10.0
"""Side of the square floor under the table, centred below it (m)."""
FLOOR_THICKNESS = 0.1
"""The floor slab's thickness (m); its top face is z = 0, where the table's legs end."""


def _table_xml(centre_x: float, top_z: float) -> str:
    """The table's inertial, top, legs and floor, rigid hydroelastic, in the base frame (world)."""
    depth, width = TABLE_SIZE_XY
    wood = (0.62, 0.45, 0.28, 1.0)
    top_c = (centre_x, 0.0, top_z - TABLE_THICKNESS / 2)
    xml = sdf_text.inertial(20.0, top_c, 1.4, 0.6, 2.0)
    xml += primitive_shapes.solid(
        "top", top_c, sdf_text.box((depth, width, TABLE_THICKNESS)), wood, 0.5, None
    )
    leg_h = top_z - TABLE_THICKNESS
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        p = (centre_x + sx * (depth / 2 - 0.04), sy * (width / 2 - 0.04), leg_h / 2)
        xml += primitive_shapes.solid(
            f"leg_{i}", p, sdf_text.box((0.04, 0.04, leg_h)), wood, 0.5, None
        )
    # The floor the legs stand on, collision only (no camera sees it): an object knocked off
    # the table comes to rest there instead of falling without end (a bottle falls 590 m in
    # 12 s, and then its pose goes non-finite and ends the episode's process).
    floor = (FLOOR_SIZE, FLOOR_SIZE, FLOOR_THICKNESS)
    floor_c = (centre_x, 0.0, -FLOOR_THICKNESS / 2)
    xml += primitive_shapes.collision(
        "floor", sdf_text.pose(floor_c), sdf_text.box(floor), 0.5, None
    )
    return xml


def _place(rng, radii, n_near, neighbour_gap, cx, x_lim, y_lim) -> dict | None:
    """Footprint centres {index: (x, y)} for circles of ``radii`` (index 0 the target), or
    None if some circle found no free spot. Neighbours 1..n_near ring the target."""
    placed: list[tuple[float, float, float]] = []  # (x, y, footprint radius)

    def fits(x: float, y: float, r: float) -> bool:
        if not (x_lim[0] + r <= x <= x_lim[1] - r and y_lim[0] + r <= y <= y_lim[1] - r):
            return False
        return all(math.hypot(x - px, y - py) >= r + pr + OBJECT_GAP for px, py, pr in placed)

    r_t = radii[0]
    x_t = cx + float(rng.uniform(-0.05, 0.05))
    y_t = float(rng.uniform(-0.08, 0.08))
    placed.append((x_t, y_t, r_t))
    start = float(rng.uniform(0, 2 * math.pi))
    # Neighbours first (in drawing order), then the others largest first.
    order = list(range(1, n_near + 1))
    order += sorted(range(n_near + 1, len(radii)), key=lambda k: -radii[k])
    placed_at = {0: (x_t, y_t)}
    for k in order:
        r = radii[k]
        for attempt in range(1000):
            if k <= n_near and attempt < 200:
                angle = start + 2 * math.pi * (k - 1) / n_near + rng.uniform(-0.5, 0.5)
                dist = r_t + r + float(rng.uniform(*neighbour_gap))
                x, y = x_t + dist * math.cos(angle), y_t + dist * math.sin(angle)
            else:
                x, y = float(rng.uniform(*x_lim)), float(rng.uniform(*y_lim))
            if fits(x, y, r):
                placed.append((x, y, r))
                placed_at[k] = (x, y)
                break
        else:
            return None
    return placed_at


def _checked_config(config: ClutterSceneConfig | None) -> ClutterSceneConfig:
    """A validated copy of ``config`` (None: the defaults); raises ValueError naming a field."""
    if config is not None and not isinstance(config, ClutterSceneConfig):
        raise ValueError(f"config: expected a ClutterSceneConfig, got {type(config).__name__}")
    config = dataclasses.replace(config) if config is not None else ClutterSceneConfig()
    config.validate()
    return config


def _other_kinds(target_kind: str) -> tuple[list[str], np.ndarray]:
    """The distractor kinds other than ``target_kind`` and their probabilities."""
    others = [k for k in DISTRACTOR_KINDS if k != target_kind]
    weights = np.array(
        [w for k, w in zip(DISTRACTOR_KINDS, _DISTRACTOR_WEIGHTS, strict=True) if k != target_kind]
    )
    return others, weights / weights.sum()


def draw_clutter_layout(seed: int, config: ClutterSceneConfig | None = None) -> ClutterLayout:
    """Draws the random table of ``seed``: every random choice of the scene is made here.

    The draws come from ``numpy.random.default_rng(seed)`` in this order: the number of
    objects, the target's kind (unless the config names it), the other objects' kinds, each
    object's shape (`ObjectShape`), the number of neighbours, the footprint placement (whole
    placements redrawn until one fits, at most 40), each object's yaw.

    Args:
        seed: A non-negative integer.
        config: Parameters; None uses ``ClutterSceneConfig()``. Not modified.

    Returns:
        The layout; equal (seed, config) give equal layouts.

    Raises:
        ValueError: If ``seed`` is not a non-negative integer, a config field is out of range
            (the message names it), or the objects cannot be placed without overlap.
    """
    seed = sdf_text.check_seed(seed)
    config = _checked_config(config)
    if config.clutter == "dense":
        return draw_dense_layout(seed, config)
    rng = np.random.default_rng(seed)
    top_z, cx = float(config.table_top_z), float(config.table_centre_x)

    n = int(rng.integers(config.num_objects[0], config.num_objects[1] + 1))
    if config.target_kind is not None:
        target_kind = config.target_kind
    else:
        target_kind = config.target_kinds[int(rng.integers(len(config.target_kinds)))]
    # The user names the target by its kind: no other object is of that kind.
    others, p = _other_kinds(target_kind)
    kinds = [target_kind] + [others[int(i)] for i in rng.choice(len(others), size=n - 1, p=p)]
    shapes = [primitive_shapes.draw_shape(rng, kind) for kind in kinds]

    radii = [primitive_shapes.footprint_radius(shape) for shape in shapes]
    n_near = min(int(rng.integers(config.num_neighbours[0], config.num_neighbours[1] + 1)), n - 1)
    x_lim, y_lim = placement_area(cx)
    for _ in range(40):
        placed_at = _place(rng, radii, n_near, config.neighbour_gap, cx, x_lim, y_lim)
        if placed_at is not None:
            break
    else:
        raise ValueError(
            f"config: could not place {n} objects without overlap on the table (seed {seed}); "
            "lower num_objects"
        )

    objects = []
    for k, shape in enumerate(shapes):
        x, y = placed_at[k]
        yaw = float(rng.uniform(-math.pi, math.pi))
        pose = rounded_pose(x, y, top_z + DROP, yaw)
        objects.append(ObjectLayout(f"object_{k}", shape, pose))  # the target is object_0
    return ClutterLayout(TableLayout(cx, top_z), tuple(objects))


def _clutter_object(item: ObjectLayout) -> ClutterObject:
    """The scene's object of a drawn one, its link body written."""
    x, y, z, yaw = item.pose
    shape = item.shape
    if isinstance(shape, EverydayShape):
        sizes = (shape.footprint_radius, shape.height, shape.mass, shape.dims)
        body = everyday_link_body(shape)
    else:
        sizes = (
            primitive_shapes.footprint_radius(shape),
            primitive_shapes.height(shape),
            shape.mass,
            primitive_shapes.dims(shape),
        )
        body = primitive_shapes.link_body(shape)
    pose = RigidTransform(RollPitchYaw(0.0, 0.0, yaw), [x, y, z])
    return ClutterObject(item.name, shape.kind, pose, *sizes, body)


def _scene_sdf(model_name: str, cx: float, top_z: float, objects: list[ClutterObject]) -> str:
    """The SDF of the table and ``objects`` at their (upright) poses."""
    links = []
    for item in objects:
        p, yaw = item.pose.translation(), RollPitchYaw(item.pose.rotation()).yaw_angle()
        links.append(
            f'<link name="{item.name}">{sdf_text.pose(p, (0.0, 0.0, yaw))}{item.link_body}</link>'
        )
    return (
        '<?xml version="1.0"?>\n<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n'
        f'<model name="{model_name}">\n<link name="base">{_table_xml(cx, top_z)}</link>\n'
        + "\n".join(links)
        + "\n</model>\n</sdf>\n"
    )


def write_clutter_sdf(layout: ClutterLayout) -> str:
    """The SDFormat 1.9 text of ``layout``: one model ``clutter``, coordinates in world.

    The root link ``base`` is the table (and the floor); each object is a free link at its
    pose. Draws nothing: equal layouts give equal text.
    """
    objects = [_clutter_object(item) for item in layout.objects]
    return _scene_sdf(_MODEL_NAME, layout.table.centre_x, layout.table.top_z, objects)


def make_clutter_scene(seed: int, config: ClutterSceneConfig | None = None) -> ClutterScene:
    """Generates a random cluttered table: `draw_clutter_layout`, then `write_clutter_sdf`.

    Args:
        seed: Seed of ``numpy.random.default_rng``; equal (seed, config) give identical SDF.
        config: Parameters; None uses ``ClutterSceneConfig()``. Not modified.

    Returns:
        The scene: its SDF, the objects with their poses, and the target.

    Raises:
        ValueError: If ``seed`` is not a non-negative integer, a config field is out of range
            (the message names it), or the objects cannot be placed without overlap.
    """
    seed = sdf_text.check_seed(seed)
    config = _checked_config(config)
    layout = draw_clutter_layout(seed, config)
    cx, top_z = layout.table.centre_x, layout.table.top_z
    return ClutterScene(
        seed=seed,
        config=config,
        sdf=write_clutter_sdf(layout),
        model_name=_MODEL_NAME,
        table_top_z=top_z,
        table_centre_W=np.array([cx, 0.0, top_z]),
        table_size_xy=TABLE_SIZE_XY,
        objects=[_clutter_object(item) for item in layout.objects],
        target_name=layout.objects[0].name,
        target_kind=layout.target_kind,
        task_plane_point_W=np.array([cx, 0.0, top_z]),
        task_plane_normal_W=np.array([0.0, 0.0, 1.0]),
        piled=_piled(layout, config),
    )


def _piled(layout: ClutterLayout, config: ClutterSceneConfig) -> frozenset[str]:
    """Names of the layout's pile members (`ClutterScene.piled`)."""
    if config.clutter != "dense":
        return frozenset()
    return frozenset(layout.objects[k].name for pair in pile_pairs(layout) for k in pair)


SPARE_PARKING_W = np.array([3.0, 3.0, 0.0])
"""Where `with_spare_objects` parks its spares (m, world): far outside any camera's view."""


def with_spare_objects(scene: ClutterScene, seed: int, n: int) -> ClutterScene:
    """The scene with `n` more objects ("spares") of the distractor kinds other than the
    target's (a dense scene's: of its shape set, `dense_layout.draw_spare`), drawn from
    `seed`, parked in a row from SPARE_PARKING_W (0.3 m apart along x),
    to be moved onto the table by setting their free bodies' poses (scene variants).

    Args:
        scene: a scene of `make_clutter_scene` (not modified).
        seed: the spares' seed (sizes, colours, kinds).
        n: how many, >= 0.

    Returns:
        A new ClutterScene whose objects are the scene's followed by the spares
        ``object_<len(scene.objects) + k>``, with its SDF.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ValueError(f"n: expected an integer >= 0, got {n!r}")
    rng = np.random.default_rng(sdf_text.check_seed(seed))
    others, p = _other_kinds(scene.target_kind)
    objects = list(scene.objects)
    for k in range(n):
        if scene.config.clutter == "dense":
            shape = draw_spare(rng, scene.target_kind, scene.config.shapes)
        else:
            shape = primitive_shapes.draw_shape(rng, others[int(rng.choice(len(others), p=p))])
        name = f"object_{len(scene.objects) + k}"
        parked = rounded_pose(*(SPARE_PARKING_W + [0.3 * k, 0.0, 0.0]), 0.0)
        objects.append(_clutter_object(ObjectLayout(name, shape, parked)))
    cx, top_z = float(scene.table_centre_W[0]), float(scene.table_top_z)
    return dataclasses.replace(
        scene, objects=objects, sdf=_scene_sdf(scene.model_name, cx, top_z, objects)
    )


def table_area(scene: ClutterScene) -> tuple[tuple[float, float], tuple[float, float]]:
    """The area objects are placed in: (x range, y range) of the table top less its 4 cm edge
    margin (m, world)."""
    return placement_area(float(scene.table_centre_W[0]))


def AddClutterScene(plant, scene: ClutterScene):
    """Parses ``scene.sdf`` into ``plant`` (not finalized) and welds the table to the world.

    The objects stay free bodies whose default poses are ``ClutterObject.pose``.

    Args:
        plant: A MultibodyPlant registered with a SceneGraph, before Finalize().
        scene: The scene.

    Returns:
        The scene's ModelInstanceIndex.
    """
    (instance,) = Parser(plant).AddModelsFromString(scene.sdf, "sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance), RigidTransform())
    return instance
