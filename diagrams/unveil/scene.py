"""The unveiling scene: a vine with grape bunches, stems and spring-hinged leaves, as one SDF.

Layout (world W, z up, metres; see DEVELOPERS.md "World conventions"):

- ``base`` (root link, welded to the world at identity by the station) carries the backboard,
  a box whose front face is the plane x = 0.03 facing -x, centred at (.., 0, 1.0), 1.2 m wide
  (y) and 1.0 m high (z); the branch, a chain of cylinders at x ~ -0.005 running across the
  board at z ~ 1.06-1.12; and one short leaf stalk per leaf, from the branch to the leaf hinge.
- ``stem_<i>``: a thin cylinder hanging from the branch to the top of bunch i, welded to
  ``base``. ``bunch_<i>``: a cluster of spheres (berries) 15-20 cm long hanging below the stem
  at x ~ 0.0, welded to ``stem_<i>``.
- ``leaf_<k>``: a palmate leaf (three thin ellipsoid lobes, 8-15 cm long) hanging in front of
  the stems at x ~ -0.05 (the task plane), on a revolute joint ``leaf_<k>_hinge`` whose axis is
  world +x (normal to the task plane), so a tool moving in the task plane swings the leaf within
  the plane. The joint carries ``<dynamics>`` with ``spring_stiffness``, ``spring_reference``
  and ``damping``; Drake's SDFormat parser turns them into a ``RevoluteSpring`` and joint
  damping, and the spring reference is chosen so that gravity and spring balance exactly at
  joint position 0, i.e. at the pose written in the SDF. Joint limits keep a leaf within
  +-1.4 rad of rest. One to three leaves hang over the target stem and hide it from the default
  camera.

Every stem, bunch and leaf is its own body, so MultibodyPlant gives its geometry its own render
label (the body index). All vine bodies share the collision filter group ``vine`` that ignores
itself: leaves never touch the stems, bunches, board or each other, only bodies of other models
(the gripper). Leaves have point-contact collision boxes (no hydroelastic properties), 16 mm
thick across the task plane so a finger in the plane catches them.

The default camera of DEVELOPERS.md sits at (-0.68, 0, 1.0) looking along +x (fx ~ 615 px,
640 x 480) and sees about 0.7 m x 0.53 m of the board; every bunch lies inside that view.

Generation is two steps: `draw_vine_layout` draws a `VineLayout` from (seed, config), every
random choice of the scene; `write_vine_sdf` writes its SDF and draws nothing. `make_vine_scene`
composes them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser

from rgb2dmp.diagrams.station import sdf_text
from rgb2dmp.diagrams.unveil.vine_config import (
    GENERATOR_DEFAULTS,
    VINES,
    Leaf,
    Stem,
    VineScene,
    VineSceneConfig,
    bunch_body_name,
    checked_config,
    draw_texture_path,
    stem_body_name,
    stem_record,
)
from rgb2dmp.diagrams.unveil.vine_parts import (
    BARK_RGBA,
    DEFAULT_CAMERA_POSITION_W,
    GRAVITY,
    RGBA,
    BunchLayout,
    Vec3,
    bunch_centre_W,
    bunch_layout,
    bunch_link,
    collision_filter_group,
    cylinder_between,
    draw_bunch_berries,
    nearest_to_image_centre,
    stem_link,
    vec,
    weld,
)

__all__ = [
    "DEFAULT_CAMERA_POSITION_W",
    "BranchLayout",
    "BunchLayout",
    "Leaf",
    "LeafLayout",
    "Stem",
    "VineLayout",
    "VineScene",
    "GENERATOR_DEFAULTS",
    "VINES",
    "VineSceneConfig",
    "AddVineScene",
    "make_vine_scene",
    "draw_vine_layout",
    "write_vine_sdf",
]

BOARD_FRONT_X = 0.03
BOARD_THICKNESS = 0.02
BOARD_SIZE_YZ = (1.2, 1.0)
VIEW_CENTRE_W = np.array([0.0, 0.0, 1.0])
_MODEL_NAME = "vine"
_BOARD_CENTRE_W = (BOARD_FRONT_X + BOARD_THICKNESS / 2, 0.0, VIEW_CENTRE_W[2])
_BOARD_SIZE = (BOARD_THICKNESS, *BOARD_SIZE_YZ)
_WHITE_BOARD_RGBA = (0.95, 0.95, 0.95, 1.0)
_BRANCH_X = -0.005
"""x of the branch's axis (m, world)."""


@dataclass(frozen=True)
class BranchLayout:
    """The branch across the board: cylinders between the points, a knot sphere at each inner one.

    Attributes:
        radius: Cylinder radius (m).
        points_W: Polyline vertices (m, world), y from -0.6 to 0.6 in equal steps.
    """

    radius: float
    points_W: tuple[Vec3, ...]

    def z_at(self, y: float) -> float:
        """Height (m) of the polyline at world ``y``, linear between vertices."""
        points = np.asarray(self.points_W)
        return float(np.interp(y, points[:, 1], points[:, 2]))


@dataclass(frozen=True)
class LeafLayout:
    """One leaf and its spring hinge.

    The leaf frame L has its origin at the hinge and is the world frame turned by
    ``rest_tilt`` about +x; the blade hangs along -z of L.

    Attributes:
        hinge_W: Hinge point (m, world), in front of the branch.
        length: Blade length (m).
        width: Blade width (m).
        rest_tilt: In-plane tilt at rest from hanging straight down, about world +x (rad).
        mass: Mass (kg).
        stiffness: Hinge spring stiffness (N m/rad).
        damping: Hinge damping (N m s/rad).
        spring_reference: Spring reference angle (rad) that balances gravity at q = 0.
        rgba: Blade colour.
        friction: Coulomb friction coefficient of the blade's collision box.
        occludes: Index into ``VineLayout.bunches`` of the stem it was hung over, or -1.
    """

    hinge_W: Vec3
    length: float
    width: float
    rest_tilt: float
    mass: float
    stiffness: float
    damping: float
    spring_reference: float
    rgba: RGBA
    friction: float
    occludes: int


@dataclass(frozen=True)
class VineLayout:
    """Everything `draw_vine_layout` draws for one scene; `write_vine_sdf` writes it.

    Attributes:
        texture_path: Absolute path of the backboard texture PNG, or None for a white board.
        branch: The branch.
        bunches: The stems with their bunches.
        leaves: The leaves, their hinges and springs.
        target_index: Index into ``bunches`` of the bunch nearest the image centre from the
            default viewpoint.
    """

    texture_path: str | None
    branch: BranchLayout
    bunches: tuple[BunchLayout, ...]
    leaves: tuple[LeafLayout, ...]
    target_index: int


def _leaf_name(k: int) -> str:
    return f"leaf_{k}"


# --------------------------------------------------------------------------- drawing


def _draw_branch(rng: np.random.Generator) -> BranchLayout:
    """A branch of radius 8-12 mm at x = _BRANCH_X, z 1.06-1.12 m with +-15 mm of wobble."""
    radius = float(rng.uniform(0.008, 0.012))
    z0 = float(rng.uniform(1.06, 1.12))
    ys = np.linspace(-0.6, 0.6, 7)
    points = np.stack([np.full(7, _BRANCH_X), ys, z0 + rng.uniform(-0.015, 0.015, 7)], axis=1)
    return BranchLayout(radius, tuple(vec(p) for p in points))


def _sample_bunch_ys(rng: np.random.Generator, n: int) -> list[float]:
    """First bunch near the view centre, others >= 0.17 m apart within |y| <= 0.25 m."""
    ys = [float(rng.uniform(-0.07, 0.07))]
    while len(ys) < n:
        y = float(rng.uniform(-0.25, 0.25))
        if all(abs(y - other) >= 0.17 for other in ys):
            ys.append(y)
    return ys


def _berry_rgba(rng: np.random.Generator, red: bool) -> RGBA:
    """Dark purple (red grapes) or yellow-green (white grapes), a little varied."""
    if red:
        return (0.25 + 0.1 * rng.random(), 0.08, 0.25 + 0.12 * rng.random(), 1.0)
    return (0.62 + 0.1 * rng.random(), 0.72 + 0.1 * rng.random(), 0.30, 1.0)


def _draw_bunch(
    rng: np.random.Generator, branch: BranchLayout, y: float, red: bool, config: VineSceneConfig
) -> BunchLayout:
    """The stem hanging from the branch at world ``y``, leaning up to 0.15 rad, and its bunch."""
    stem_length = float(rng.uniform(*config.stem_length))
    lean = float(rng.uniform(-0.15, 0.15))
    top = np.array([0.0, y, branch.z_at(y) - 0.5 * branch.radius])
    bottom = top + stem_length * np.array([0.0, math.sin(lean), -math.cos(lean)])
    length, width, centres, radii = draw_bunch_berries(rng, config)
    rgba = [_berry_rgba(rng, red) for _ in radii]
    return bunch_layout(top, bottom, stem_length, config.stem_radius, length, centres, radii, rgba)


def _draw_bunches(
    rng: np.random.Generator, branch: BranchLayout, config: VineSceneConfig
) -> tuple[BunchLayout, ...]:
    """The bunches along the branch, all of one grape colour."""
    lo, hi = config.num_bunches
    ys = _sample_bunch_ys(rng, int(rng.integers(lo, hi + 1)))
    red = rng.uniform(0.0, 1.0) < 0.6
    return tuple(_draw_bunch(rng, branch, y, red, config) for y in ys)


def _leaf_plans(
    rng: np.random.Generator, n_bunches: int, target_index: int, config: VineSceneConfig
) -> list[int]:
    """What each leaf hangs over: a bunch index, or -1 for anywhere along the branch.

    The target's occluders come first, then each other bunch's with probability 0.7, then the
    extra leaves.
    """
    lo, hi = config.occluding_leaves
    plans = [target_index] * int(rng.integers(lo, hi + 1))
    plans += [i for i in range(n_bunches) if i != target_index and rng.random() < 0.7]
    lo, hi = config.extra_leaves
    return plans + [-1] * int(rng.integers(lo, hi + 1))


def _blade_offset(length: float) -> float:
    """Distance from the hinge to the blade centre (m): the petiole, then half the blade."""
    return 0.15 * length + length / 2


def _blade_moments(length: float, width: float, mass: float) -> tuple[float, float, float]:
    """Principal moments of inertia (kg m^2) of the blade about its centre, along L's axes.

    The blade is a plate of an effective 3 mm thickness along x (strictly physical inertia).
    """
    thick = 0.003
    ixx = mass * (width**2 + length**2) / 12  # about the blade normal (x)
    iyy = mass * (length**2 + thick**2) / 12
    izz = mass * (width**2 + thick**2) / 12
    return ixx, iyy, izz


def _draw_leaf(
    rng: np.random.Generator,
    branch: BranchLayout,
    bunches: tuple[BunchLayout, ...],
    occludes: int,
    x_leaf: float,
    config: VineSceneConfig,
) -> LeafLayout:
    """One leaf at depth ``x_leaf`` (m), hung over ``bunches[occludes]`` or, for -1, anywhere.

    A leaf over a stem is long enough to cover it (stem length + 3 cm, within
    ``leaf_length``). The spring reference makes gravity and spring balance at q = 0.
    """
    if occludes >= 0:
        stem = bunches[occludes]
        need = float(stem.stem_top_W[2] - stem.stem_bottom_W[2]) + 0.03
        l_lo = min(max(config.leaf_length[0], need / 1.15), config.leaf_length[1])
        length = float(rng.uniform(l_lo, config.leaf_length[1]))
        tilt = float(rng.uniform(-0.5, 0.5) * config.leaf_rest_tilt)
        y_hinge = float(
            stem.stem_top_W[1] + rng.uniform(-0.015, 0.015) - 0.6 * length * math.sin(tilt)
        )
    else:
        length = float(rng.uniform(*config.leaf_length))
        tilt = float(rng.uniform(-1.0, 1.0) * config.leaf_rest_tilt)
        y_hinge = float(rng.uniform(-0.40, 0.40))
    width = length * float(rng.uniform(0.85, 1.0))
    z_hinge = float(branch.z_at(y_hinge) + rng.uniform(0.0, 0.015))
    stiffness = float(rng.uniform(*config.leaf_stiffness))
    # Blade ~ 0.7 of its bounding rectangle; the petiole adds a little.
    mass = config.leaf_areal_density * 0.7 * length * width + 0.0003
    d = _blade_offset(length)
    i_hinge = _blade_moments(length, width, mass)[0] + mass * d**2
    # Gravity torque about +x at rest is -m g r_y with r_y = d sin(tilt); the spring
    # torque -k (q - q_ref) at q = 0 must cancel it.
    q_ref = mass * GRAVITY * d * math.sin(tilt) / stiffness
    shade = float(rng.uniform(-0.06, 0.06))
    return LeafLayout(
        hinge_W=(x_leaf, y_hinge, z_hinge),
        length=length,
        width=width,
        rest_tilt=tilt,
        mass=mass,
        stiffness=stiffness,
        damping=2.0 * config.leaf_damping_ratio * math.sqrt(stiffness * i_hinge),
        spring_reference=q_ref,
        rgba=(0.22 + shade, 0.52 + 1.5 * shade, 0.16, 1.0),
        friction=config.leaf_friction,
        occludes=int(occludes),
    )


def _draw_leaves(
    rng: np.random.Generator,
    branch: BranchLayout,
    bunches: tuple[BunchLayout, ...],
    target_index: int,
    config: VineSceneConfig,
) -> tuple[LeafLayout, ...]:
    """The leaves, at distinct depths 3 mm apart centred on the task plane, in random order."""
    plans = _leaf_plans(rng, len(bunches), target_index, config)
    n = len(plans)
    depth_offsets = (np.arange(n) - (n - 1) / 2) * 0.003
    depth_offsets = depth_offsets[rng.permutation(n)]
    return tuple(
        _draw_leaf(rng, branch, bunches, occludes, config.task_plane_x + float(dx), config)
        for occludes, dx in zip(plans, depth_offsets, strict=True)
    )


def draw_vine_layout(seed: int, config: VineSceneConfig | None = None) -> VineLayout:
    """Draws the random vine of ``seed``: every random choice of the scene is made here.

    The draws come from ``numpy.random.default_rng(seed)`` in this order: the committed
    texture (a "busy" board without a cache folder), the branch, the bunches (count, places,
    grape colour, then stem, bunch and berries of each), the leaves (what each hangs over,
    their depth order, then each leaf). A texture the background needs is generated into its
    cache folder if it is not there yet.

    Args:
        seed: A non-negative integer.
        config: Parameters; None uses ``VineSceneConfig()``. Not modified.

    Returns:
        The layout; equal (seed, config) give equal layouts.

    Raises:
        ValueError: If ``seed`` is not a non-negative integer or a config field is out of range
            (the message names the field).
    """
    seed = sdf_text.check_seed(seed)
    config = checked_config(config)
    rng = np.random.default_rng(seed)
    texture_path = draw_texture_path(rng, seed, config)
    branch = _draw_branch(rng)
    bunches = _draw_bunches(rng, branch, config)
    target_index = nearest_to_image_centre([bunch_centre_W(b) for b in bunches])
    leaves = _draw_leaves(rng, branch, bunches, target_index, config)
    return VineLayout(texture_path, branch, bunches, leaves, target_index)


# --------------------------------------------------------------------------- writing


def _board_xml(texture_path: str | None) -> str:
    """The backboard's visual (white, or textured) and collision, in the base frame (world)."""
    rgba = _WHITE_BOARD_RGBA if texture_path is None else (1.0, 1.0, 1.0, 1.0)
    uri = None if texture_path is None else Path(texture_path).as_uri()
    pose, box = sdf_text.pose(_BOARD_CENTRE_W), sdf_text.box(_BOARD_SIZE)
    return sdf_text.visual("board", pose, box, rgba, uri) + sdf_text.collision(
        "board", pose, box, 0.5
    )


def _branch_xml(branch: BranchLayout) -> str:
    """The branch's cylinders and knots, in the base frame (world)."""
    xml = ""
    points, r = branch.points_W, branch.radius
    for i in range(len(points) - 1):
        xml += cylinder_between(f"branch_{i}", points[i], points[i + 1], r, BARK_RGBA)
        xml += sdf_text.visual(
            f"branch_knot_{i}", sdf_text.pose(points[i + 1]), sdf_text.sphere(r), BARK_RGBA
        )
    return xml


def _leaf_visuals(name: str, length: float, width: float, rgba) -> str:
    """Three thin ellipsoid lobes in the leaf frame (hinge at origin, blade hanging along -z)."""
    petiole = 0.15 * length
    thick = 0.0012
    centre_z = -(petiole + length / 2)
    out = cylinder_between(
        f"{name}_petiole", (0, 0, 0), (0, 0, -petiole - 0.01), 0.0022, (0.35, 0.45, 0.15, 1.0)
    )
    out += sdf_text.visual(
        f"{name}_lobe_mid",
        sdf_text.pose((0, 0, centre_z)),
        sdf_text.ellipsoid(thick, 0.26 * width, length / 2),
        rgba,
    )
    for side, sign in (("left", 1.0), ("right", -1.0)):
        ang = sign * 0.75
        p = (0.0005 * sign, sign * 0.24 * width, centre_z + 0.12 * length)
        out += sdf_text.visual(
            f"{name}_lobe_{side}",
            sdf_text.pose(p, (ang, 0, 0)),
            sdf_text.ellipsoid(thick, 0.2 * width, 0.34 * length),
            rgba,
        )
    return out


def _leaf_link(name: str, leaf: LeafLayout) -> str:
    """The leaf's link in frame L: inertia, lobes and a 16 mm thick collision box."""
    d = _blade_offset(leaf.length)
    body = sdf_text.inertial(
        leaf.mass, (0, 0, -d), *_blade_moments(leaf.length, leaf.width, leaf.mass)
    )
    body += _leaf_visuals(name, leaf.length, leaf.width, leaf.rgba)
    body += sdf_text.collision(
        "blade",
        sdf_text.pose((0, 0, -d)),
        sdf_text.box((0.016, 0.75 * leaf.width, 0.85 * leaf.length)),
        leaf.friction,
    )
    pose = sdf_text.pose(leaf.hinge_W, (leaf.rest_tilt, 0.0, 0.0))
    return f'<link name="{name}">{pose}{body}</link>'


def _leaf_hinge(name: str, leaf: LeafLayout) -> str:
    """The revolute joint about world +x with its limits, spring and damping."""
    return (
        f'<joint name="{name}_hinge" type="revolute"><parent>base</parent>'
        f'<child>{name}</child><axis><xyz expressed_in="__model__">1 0 0</xyz>'
        f"<limit><lower>-1.4</lower><upper>1.4</upper></limit>"
        f"<dynamics><damping>{leaf.damping:.9e}</damping><friction>0</friction>"
        f"<spring_reference>{leaf.spring_reference:.9e}</spring_reference>"
        f"<spring_stiffness>{leaf.stiffness:.9e}</spring_stiffness></dynamics></axis></joint>"
    )


def _stalk_xml(name: str, leaf: LeafLayout, branch: BranchLayout) -> str:
    """The leaf's stalk from the branch to its hinge, in the base frame (world)."""
    y = leaf.hinge_W[1]
    start = np.array([_BRANCH_X, y, branch.z_at(y)])
    return cylinder_between(f"{name}_stalk", start, leaf.hinge_W, 0.002, BARK_RGBA)


def write_vine_sdf(layout: VineLayout) -> str:
    """The SDFormat 1.9 text of ``layout``: one model ``vine``, coordinates in world.

    Links: ``base`` (board, branch, stalks), then ``stem_<i>`` and ``bunch_<i>`` with their
    welds for each bunch, then ``leaf_<k>`` with its hinge for each leaf; all of them in the
    collision filter group ``vine``. Draws nothing: equal layouts give equal text.
    """
    base = _board_xml(layout.texture_path) + _branch_xml(layout.branch)
    links = []
    for i, bunch in enumerate(layout.bunches):
        stem_name, bunch_name = stem_body_name(i), bunch_body_name(i)
        links += [stem_link(stem_name, bunch), weld("base", stem_name)]
        links += [bunch_link(bunch_name, bunch), weld(stem_name, bunch_name)]
    for k, leaf in enumerate(layout.leaves):
        name = _leaf_name(k)
        links += [_leaf_link(name, leaf), _leaf_hinge(name, leaf)]
        base += _stalk_xml(name, leaf, layout.branch)
    base_inertial = sdf_text.inertial(5.0, _BOARD_CENTRE_W, 0.5, 0.5, 0.5)
    n = len(layout.bunches)
    names = (
        ["base"] + [stem_body_name(i) for i in range(n)] + [bunch_body_name(i) for i in range(n)]
    )
    names += [_leaf_name(k) for k in range(len(layout.leaves))]
    return (
        '<?xml version="1.0"?>\n<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n'
        f'<model name="{_MODEL_NAME}">\n'
        f'<link name="base">{base_inertial}{base}</link>\n'
        + "\n".join(links)
        + "\n"
        + collision_filter_group(names)
        + "\n</model>\n</sdf>\n"
    )


# --------------------------------------------------------------------------- the scene


def _leaf(k: int, leaf: LeafLayout) -> Leaf:
    name = _leaf_name(k)
    hinge = np.array(leaf.hinge_W)
    R_WL = RotationMatrix(RollPitchYaw((leaf.rest_tilt, 0.0, 0.0)))
    blade_centre = hinge + R_WL.multiply(np.array([0, 0, -_blade_offset(leaf.length)]))
    return Leaf(
        name,
        f"{name}_hinge",
        hinge,
        leaf.length,
        leaf.width,
        leaf.rest_tilt,
        leaf.mass,
        leaf.stiffness,
        leaf.damping,
        leaf.spring_reference,
        blade_centre,
        leaf.occludes,
    )


def make_vine_scene(seed: int, config: VineSceneConfig | None = None) -> VineScene:
    """Generates a random vine scene: `draw_vine_layout`, then `write_vine_sdf`.

    Args:
        seed: Seed of ``numpy.random.default_rng``; equal (seed, config) give identical SDF.
        config: Parameters; None uses ``VineSceneConfig()``. Not modified.

    Returns:
        The scene, with its SDF text and the bodies, joints and task plane the station needs.

    Raises:
        ValueError: If ``seed`` is not a non-negative integer or a config field is out of range
            (the message names the field).
    """
    seed = sdf_text.check_seed(seed)
    config = checked_config(config)
    if config.vine != "sparse":
        raise ValueError(f"make_vine_scene draws the sparse vine; got vine={config.vine!r}")
    layout = draw_vine_layout(seed, config)
    return VineScene(
        seed=seed,
        config=config,
        sdf=write_vine_sdf(layout),
        model_name=_MODEL_NAME,
        task_plane_point_W=np.array([config.task_plane_x, 0.0, VIEW_CENTRE_W[2]]),
        task_plane_normal_W=np.array([-1.0, 0.0, 0.0]),
        stems=[stem_record(i, bunch) for i, bunch in enumerate(layout.bunches)],
        leaves=[_leaf(k, leaf) for k, leaf in enumerate(layout.leaves)],
        target_index=layout.target_index,
        background=config.background,
        texture_path=layout.texture_path,
        branch_points_W=np.array(layout.branch.points_W),
    )


def AddVineScene(plant, scene: VineScene):
    """Parses ``scene.sdf`` into ``plant`` (not finalized) and welds ``base`` to the world.

    Args:
        plant: A MultibodyPlant registered with a SceneGraph, before Finalize().
        scene: The scene.

    Returns:
        The scene's ModelInstanceIndex.
    """
    (instance,) = Parser(plant).AddModelsFromString(scene.sdf, "sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance), RigidTransform())
    return instance
