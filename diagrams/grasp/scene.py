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

Kinds (sizes in m, masses in kg, within realistic ranges):

- ``mug``: cylinder r 0.040-0.045, h 0.090-0.100, plus a C-shaped handle of three boxes;
  0.30-0.36 kg.
- ``can``: cylinder r 0.033, h 0.115-0.123; 0.33-0.37 kg (a full soda can).
- ``box``: box 0.06-0.10 x 0.04-0.07 x 0.10-0.16; 0.15-0.45 kg (juice, tea, crackers).
- ``ball``: sphere r 0.033-0.045; 0.055-0.15 kg.
- ``bottle``: cylinder r 0.032-0.038, h 0.16-0.20, with a neck; 0.35-0.55 kg.
- ``block``: cube 0.04-0.06; 0.05-0.15 kg.
- ``book``: box 0.12-0.15 x 0.16-0.20 x 0.02-0.035 lying flat; 0.25-0.45 kg.

Contact: objects carry compliant hydroelastic properties (modulus 5e5-2e6 Pa, Hunt-Crossley
dissipation 5 s/m) and the table a rigid hydroelastic top, so the station's plant should use
``contact_model: hydroelastic_with_fallback`` (Drake's default); pairs without hydroelastic
properties on both sides (e.g. a gripper finger) fall back to point contact. Friction
coefficients: objects 0.4-0.8, table 0.5.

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
from rgb2dmp.diagrams.grasp.dense_layout import draw_dense_layout, draw_spare
from rgb2dmp.diagrams.grasp.everyday_shapes import SHAPE_SETS, EverydayShape, everyday_link_body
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


DISTRACTOR_KINDS = ("mug", "can", "box", "ball", "bottle", "block", "book")
"""Kinds the other objects are drawn from (all but the target's)."""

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

    @property
    def target(self) -> ClutterObject:
        """The target object."""
        return next(o for o in self.objects if o.name == self.target_name)


@dataclass(frozen=True)
class ObjectShape:
    """An object's drawn shape and material, in its body frame O (bottom-face centre, z up).

    Attributes:
        kind: One of DISTRACTOR_KINDS.
        size: Kind-specific sizes (m): (radius, height) for "mug", "can" and "bottle" (the
            bottle's height includes its neck); (x, y, z) extents for "box", "block" and
            "book"; (radius,) for "ball".
        mass: Mass (kg).
        rgba: Colour.
        friction: Coulomb friction coefficient (static and dynamic).
        modulus: Hydroelastic modulus (Pa).
    """

    kind: str
    size: tuple[float, ...]
    mass: float
    rgba: tuple[float, float, float, float]
    friction: float
    modulus: float


_CYLINDER_KINDS = ("mug", "can", "bottle")
_BOX_KINDS = ("box", "block", "book")
_HANDLE_REACH = 0.028
"""How far the mug's handle reaches out from its cylinder (m), 4 mm of it inside the wall."""
_HANDLE_THICKNESS = 0.008


def _collision(
    name: str,
    pose_xml: str,
    geometry: str,
    mu: float,
    modulus: float | None,
    resolution: float | None = None,
) -> str:
    """A collision; ``modulus`` None makes it rigid hydroelastic, else compliant (Pa)."""
    if modulus is None:
        props = "<drake:rigid_hydroelastic/>"
    else:
        props = (
            "<drake:compliant_hydroelastic/>"
            f"<drake:hydroelastic_modulus>{modulus:.6e}</drake:hydroelastic_modulus>"
            "<drake:hunt_crossley_dissipation>5.0</drake:hunt_crossley_dissipation>"
        )
    if resolution is not None:
        props += (
            f"<drake:mesh_resolution_hint>{sdf_text.fmt(resolution)}</drake:mesh_resolution_hint>"
        )
    return sdf_text.collision(name, pose_xml, geometry, mu, props)


def _solid(
    name: str,
    p,
    geometry: str,
    rgba,
    mu: float,
    modulus: float | None,
    resolution: float | None = None,
) -> str:
    """A visual and a collision of one geometry at position ``p`` (m, link frame)."""
    pose_xml = sdf_text.pose(p)
    return sdf_text.visual(name, pose_xml, geometry, rgba) + _collision(
        name, pose_xml, geometry, mu, modulus, resolution
    )


def _cylinder_inertia(m: float, r: float, h: float):
    i = m * (3 * r * r + h * h) / 12
    return i, i, m * r * r / 2


def _box_inertia(m: float, size):
    a, b, c = size
    return m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12


_COLOURS = [
    (0.80, 0.15, 0.12, 1.0),
    (0.12, 0.35, 0.75, 1.0),
    (0.95, 0.75, 0.10, 1.0),
    (0.15, 0.60, 0.30, 1.0),
    (0.90, 0.90, 0.88, 1.0),
    (0.55, 0.25, 0.60, 1.0),
    (0.95, 0.50, 0.10, 1.0),
    (0.20, 0.20, 0.22, 1.0),
    (0.40, 0.75, 0.85, 1.0),
]


def _draw_shape(rng: np.random.Generator, kind: str) -> ObjectShape:
    """Draws the colour, friction, modulus, sizes and mass of an object of ``kind``."""
    rgba = _COLOURS[int(rng.integers(len(_COLOURS)))]
    mu = float(rng.uniform(0.4, 0.8))
    modulus = float(rng.uniform(5e5, 2e6))
    if kind == "mug":
        size, m = (rng.uniform(0.040, 0.045), rng.uniform(0.090, 0.100)), rng.uniform(0.30, 0.36)
    elif kind == "can":
        size, m = (0.033, rng.uniform(0.115, 0.123)), rng.uniform(0.33, 0.37)
    elif kind == "bottle":
        size, m = (rng.uniform(0.032, 0.038), rng.uniform(0.16, 0.20)), rng.uniform(0.35, 0.55)
    elif kind == "box":
        size = (rng.uniform(0.06, 0.10), rng.uniform(0.04, 0.07), rng.uniform(0.10, 0.16))
        m = rng.uniform(0.15, 0.45)
    elif kind == "block":
        s = rng.uniform(0.04, 0.06)
        size, m = (s, s, s), rng.uniform(0.05, 0.15)
    elif kind == "book":
        size = (rng.uniform(0.12, 0.15), rng.uniform(0.16, 0.20), rng.uniform(0.02, 0.035))
        m = rng.uniform(0.25, 0.45)
    elif kind == "ball":
        size, m = (rng.uniform(0.033, 0.045),), rng.uniform(0.055, 0.15)
    else:
        raise ValueError(f"kind: expected one of {DISTRACTOR_KINDS}, got {kind!r}")
    return ObjectShape(kind, tuple(float(s) for s in size), float(m), rgba, mu, modulus)


def _footprint_radius(shape: ObjectShape) -> float:
    """Radius of the circle in the table plane, centred at O, that contains the object (m)."""
    if shape.kind in _BOX_KINDS:
        return math.hypot(shape.size[0], shape.size[1]) / 2
    if shape.kind == "mug":
        return shape.size[0] + _HANDLE_REACH - 0.004
    return shape.size[0]


def _height(shape: ObjectShape) -> float:
    """Height of the object above its bottom face (m)."""
    if shape.kind in _BOX_KINDS:
        return shape.size[2]
    if shape.kind == "ball":
        return 2 * shape.size[0]
    return shape.size[1]


def _dims(shape: ObjectShape) -> dict:
    """`ClutterObject.dims` of the shape."""
    if shape.kind in _BOX_KINDS:
        return {"size": shape.size}
    if shape.kind == "ball":
        return {"radius": shape.size[0]}
    dims = {"radius": shape.size[0], "height": shape.size[1]}
    if shape.kind == "mug":
        dims["handle_reach"] = _HANDLE_REACH
    return dims


def _cylinder_kind_xml(shape: ObjectShape) -> str:
    """Visuals and collisions of a mug, can or bottle in frame O."""
    (r, h), rgba, mu, modulus = shape.size, shape.rgba, shape.friction, shape.modulus
    body_h = h if shape.kind != "bottle" else 0.78 * h
    xml = _solid(
        "body", (0.0, 0.0, body_h / 2), sdf_text.cylinder(r, body_h), rgba, mu, modulus, 0.03
    )
    if shape.kind == "mug":
        # A C-shaped handle on the +x side: two arms and an upright.
        t, reach = _HANDLE_THICKNESS, _HANDLE_REACH
        arm = sdf_text.box((reach, 0.012, t))
        for z, tag in ((0.78 * h, "top"), (0.25 * h, "bottom")):
            p = (r + reach / 2 - 0.004, 0.0, z)
            xml += _solid(f"handle_{tag}", p, arm, rgba, mu, modulus)
        upright = sdf_text.box((t, 0.012, 0.53 * h + t))
        p = (r + reach - 0.004 - t / 2, 0.0, 0.515 * h)
        xml += _solid("handle_upright", p, upright, rgba, mu, modulus)
        xml += sdf_text.visual(
            "coffee",
            sdf_text.pose((0, 0, h + 0.0005)),
            sdf_text.cylinder(0.85 * r, 0.001),
            (0.25, 0.15, 0.08, 1.0),
        )
    elif shape.kind == "can":
        xml += sdf_text.visual(
            "lid",
            sdf_text.pose((0, 0, h + 0.0005)),
            sdf_text.cylinder(0.9 * r, 0.001),
            (0.75, 0.75, 0.78, 1.0),
        )
    else:
        neck_r, neck_h = 0.4 * r, 0.22 * h
        p = (0.0, 0.0, body_h + neck_h / 2)
        xml += _solid("neck", p, sdf_text.cylinder(neck_r, neck_h), rgba, mu, modulus, 0.03)
    return xml


def _link_body(shape: ObjectShape) -> str:
    """The SDF of the object's link in frame O: its inertial, visuals and collisions."""
    rgba, mu, modulus, m = shape.rgba, shape.friction, shape.modulus, shape.mass
    if shape.kind in _CYLINDER_KINDS:
        r, h = shape.size
        xml = _cylinder_kind_xml(shape)
        inertia = _cylinder_inertia(m, r, h)
        com = (0.0, 0.0, h / 2)
    elif shape.kind in _BOX_KINDS:
        com = (0.0, 0.0, shape.size[2] / 2)
        xml = _solid("body", com, sdf_text.box(shape.size), rgba, mu, modulus)
        inertia = _box_inertia(m, shape.size)
    else:
        (r,) = shape.size
        com = (0.0, 0.0, r)
        xml = _solid("body", com, sdf_text.sphere(r), rgba, mu, modulus, 0.03)
        i = 2 * m * r * r / 3  # a hollow ball (tennis, toy)
        inertia = (i, i, i)
    return sdf_text.inertial(m, com, *inertia) + xml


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
    xml += _solid("top", top_c, sdf_text.box((depth, width, TABLE_THICKNESS)), wood, 0.5, None)
    leg_h = top_z - TABLE_THICKNESS
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        p = (centre_x + sx * (depth / 2 - 0.04), sy * (width / 2 - 0.04), leg_h / 2)
        xml += _solid(f"leg_{i}", p, sdf_text.box((0.04, 0.04, leg_h)), wood, 0.5, None)
    # The floor the legs stand on, collision only (no camera sees it): an object knocked off
    # the table comes to rest there instead of falling without end (a bottle falls 590 m in
    # 12 s, and then its pose goes non-finite and ends the episode's process).
    floor = (FLOOR_SIZE, FLOOR_SIZE, FLOOR_THICKNESS)
    floor_c = (centre_x, 0.0, -FLOOR_THICKNESS / 2)
    xml += _collision("floor", sdf_text.pose(floor_c), sdf_text.box(floor), 0.5, None)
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
    shapes = [_draw_shape(rng, kind) for kind in kinds]

    radii = [_footprint_radius(shape) for shape in shapes]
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
        sizes = (_footprint_radius(shape), _height(shape), shape.mass, _dims(shape))
        body = _link_body(shape)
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
    )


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
            shape = _draw_shape(rng, others[int(rng.choice(len(others), p=p))])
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
