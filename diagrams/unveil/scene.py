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

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser

from rgb2dmp.diagrams.station import sdf_text
from rgb2dmp.diagrams.unveil.backgrounds import (
    BACKGROUNDS,
    COMMITTED_TEXTURE_SEEDS,
    PHOTO_BACKGROUND,
    photo_texture_path,
    pick_photo,
    texture_path,
)
from rgb2dmp.diagrams.unveil.vine_parts import (
    BARK_RGBA,
    DEFAULT_CAMERA_POSITION_W,
    GRAVITY,
    RGBA,
    BunchLayout,
    Vec3,
    berries,
    bunch_centre_W,
    bunch_link,
    collision_filter_group,
    cylinder_between,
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

VINES = ("sparse", "mockup")
"""The vine generators `VineSceneConfig.vine` names: "sparse", this module's few bunches and
leaves on a plain branch; "mockup", the paper's mock-up vine."""

GENERATOR_DEFAULTS = {
    "sparse": {
        "num_bunches": (1, 3),
        "bunch_length": (0.15, 0.20),
        "bunch_width": (0.08, 0.11),
        "berry_radius": (0.0075, 0.0095),
    },
    "mockup": {
        "num_bunches": (1, 4),
        "bunch_length": (0.15, 0.22),
        "bunch_width": (0.09, 0.13),
        "berry_radius": (0.010, 0.013),
    },
}
"""Each vine's own bunch ranges, for the `VineSceneConfig` fields left None (the mock-up's
from the real set: pale bunches about 0.19 m long and 0.1 m wide, berries 2-2.5 cm across)."""
_BUNCH_RANGES = (("bunch_length", 0.10, 0.25), ("bunch_width", 0.05, 0.15))
_BUNCH_RANGES += (("berry_radius", 0.005, 0.013),)


@dataclass
class VineSceneConfig:
    """Parameters of the random vine; every value range is inclusive.

    Attributes:
        background: Backboard look: "white", "busy" (a foliage-like texture), "shapes" (a
            distractor texture of random shapes) or "photo" (one of the photographs in
            ``background_images``, picked by the seed); the textures are
            :mod:`rgb2dmp.diagrams.unveil.backgrounds`'.
        texture_cache_dir: For "busy": None draws one of the committed textures
            ``models/textures/busy_<k>.png`` (k from the seed); a folder generates a texture
            for the scene seed into it instead (unlimited variety). "shapes" always draws the
            scene seed's texture, into this folder or the default cache; "photo" writes the
            photograph's texture there.
        vine: The vine generator, one of VINES.
        background_images: For "photo" (and only for it): a folder of photographs
            (`backgrounds.photo_files`).
        num_bunches: (min, max) number of grape bunches, within [1, 3] (sparse) or [1, 4]
            (mockup); None: the vine's own (GENERATOR_DEFAULTS).
        bunch_length: (min, max) bunch length (m), within [0.10, 0.25]; None: the vine's own.
        bunch_width: (min, max) width of the bunch at its shoulders (m), within [0.05, 0.15];
            None: the vine's own.
        berry_radius: (min, max) berry radius (m), within [0.005, 0.013]; None: the vine's own.
        stem_length: (min, max) visible stem length, branch to bunch top (m), within
            [0.03, 0.10].
        stem_radius: Stem radius (m), in [0.002, 0.008].
        occluding_leaves: (min, max) leaves hung over the target stem, within [1, 3].
        extra_leaves: (min, max) further leaves along the branch, within [0, 6].
        leaf_length: (min, max) leaf blade length (m), within [0.08, 0.15].
        leaf_areal_density: Leaf mass per blade area (kg/m^2), in [0.05, 2.0].
        leaf_stiffness: (min, max) hinge spring stiffness (N m/rad), within [0.005, 1.0].
        leaf_damping_ratio: Hinge damping as a fraction of critical damping, in [0.05, 2.0].
        leaf_rest_tilt: Largest in-plane tilt of a leaf at rest from hanging straight down
            (rad), in [0, 0.6].
        leaf_friction: Coulomb friction coefficient of leaves, in [0.1, 1.5].
        task_plane_x: x (m) of the task plane, the mean plane of the leaves, in [-0.10, -0.03].
    """

    background: str = "white"
    texture_cache_dir: str | None = None
    vine: str = "sparse"
    background_images: str | None = None
    num_bunches: tuple[int, int] | None = None
    bunch_length: tuple[float, float] | None = None
    bunch_width: tuple[float, float] | None = None
    berry_radius: tuple[float, float] | None = None
    stem_length: tuple[float, float] = (0.04, 0.07)
    stem_radius: float = 0.0035
    occluding_leaves: tuple[int, int] = (1, 2)
    extra_leaves: tuple[int, int] = (1, 3)
    leaf_length: tuple[float, float] = (0.09, 0.14)
    leaf_areal_density: float = 0.35
    leaf_stiffness: tuple[float, float] = (0.02, 0.04)
    leaf_damping_ratio: float = 0.5
    leaf_rest_tilt: float = 0.25
    leaf_friction: float = 0.6
    task_plane_x: float = -0.05

    def validate(self) -> None:
        """Raises ValueError naming the first field out of its documented range."""
        if self.background not in BACKGROUNDS:
            raise ValueError(f"background: expected one of {BACKGROUNDS}, got {self.background!r}")
        if (self.background == PHOTO_BACKGROUND) != (self.background_images is not None):
            raise ValueError(
                f"background_images: expected a folder with background {PHOTO_BACKGROUND!r} and "
                f"None with any other; got {self.background_images!r} with {self.background!r}"
            )
        if self.vine not in VINES:
            raise ValueError(f"vine: expected one of {VINES}, got {self.vine!r}")
        most_bunches = 4 if self.vine == "mockup" else 3
        if self.num_bunches is not None:
            sdf_text.check_range("num_bunches", self.num_bunches, 1, most_bunches, integer=True)
        for name, lo, hi in _BUNCH_RANGES:
            if getattr(self, name) is not None:
                sdf_text.check_range(name, getattr(self, name), lo, hi)
        sdf_text.check_range("stem_length", self.stem_length, 0.03, 0.10)
        sdf_text.check_value("stem_radius", self.stem_radius, 0.002, 0.008)
        sdf_text.check_range("occluding_leaves", self.occluding_leaves, 1, 3, integer=True)
        sdf_text.check_range("extra_leaves", self.extra_leaves, 0, 6, integer=True)
        sdf_text.check_range("leaf_length", self.leaf_length, 0.08, 0.15)
        sdf_text.check_value("leaf_areal_density", self.leaf_areal_density, 0.05, 2.0)
        sdf_text.check_range("leaf_stiffness", self.leaf_stiffness, 0.005, 1.0)
        sdf_text.check_value("leaf_damping_ratio", self.leaf_damping_ratio, 0.05, 2.0)
        sdf_text.check_value("leaf_rest_tilt", self.leaf_rest_tilt, 0.0, 0.6)
        sdf_text.check_value("leaf_friction", self.leaf_friction, 0.1, 1.5)
        sdf_text.check_value("task_plane_x", self.task_plane_x, -0.10, -0.03)


@dataclass
class Stem:
    """One stem and the bunch hanging from it.

    Attributes:
        body_name: Name of the stem body (a thin cylinder), in the scene's model instance.
        bunch_body_name: Name of the bunch body.
        top_W: Stem top (on the branch), shape (3,), world (m).
        bottom_W: Stem bottom (bunch top), shape (3,), world (m).
        radius: Stem radius (m).
        bunch_length: Bunch length (m), from ``bottom_W`` down.
        bunch_centre_W: Centre of the bunch's bounding box, shape (3,), world (m).
        num_berries: Number of berry spheres in the bunch.
    """

    body_name: str
    bunch_body_name: str
    top_W: np.ndarray
    bottom_W: np.ndarray
    radius: float
    bunch_length: float
    bunch_centre_W: np.ndarray
    num_berries: int


@dataclass
class Leaf:
    """One leaf on its spring hinge.

    Attributes:
        body_name: Name of the leaf body.
        joint_name: Name of its revolute joint (axis world +x, position 0 at rest).
        hinge_W: Hinge point, shape (3,), world (m).
        length: Blade length (m).
        width: Blade width (m).
        rest_tilt: In-plane rotation of the resting leaf about +x from hanging straight down
            (rad).
        mass: Mass (kg).
        stiffness: Spring stiffness (N m/rad).
        damping: Joint damping (N m s/rad).
        spring_reference: Spring reference angle (rad) that balances gravity at q = 0.
        blade_centre_W: Blade centre at rest, shape (3,), world (m).
        occludes: Index into ``VineScene.stems`` of the stem this leaf was hung over, or -1.
        body_names: Every body of the leaf, the blade last (a petiole chain's); empty for a
            single body, ``body_name``.
        joint_names: Every joint of the leaf from the support out; empty for the one hinge,
            ``joint_name``.
    """

    body_name: str
    joint_name: str
    hinge_W: np.ndarray
    length: float
    width: float
    rest_tilt: float
    mass: float
    stiffness: float
    damping: float
    spring_reference: float
    blade_centre_W: np.ndarray
    occludes: int
    body_names: tuple[str, ...] = ()
    joint_names: tuple[str, ...] = ()

    def all_body_names(self) -> tuple[str, ...]:
        """The names of every body of the leaf."""
        return self.body_names or (self.body_name,)


@dataclass
class VineScene:
    """A generated vine scene.

    Attributes:
        seed: The seed it was made from.
        config: The (validated, copied) config used.
        sdf: SDFormat 1.9 text of ONE model; root link ``base``, coordinates in world.
        model_name: Name of the model in ``sdf``.
        task_plane_point_W: A point of the task plane, shape (3,), world (m).
        task_plane_normal_W: Unit normal of the task plane pointing to the robots (-x).
        stems: Stems with their bunches.
        leaves: Leaves on spring hinges.
        target_index: Index into ``stems`` of the bunch nearest the image centre from the
            default viewpoint.
        background: "white", "busy" or "shapes".
        texture_path: Absolute path of the backboard texture PNG, or None for white.
        branch_points_W: Branch polyline, shape (n, 3), world (m).
        lights: LightParameters of the camera's renderer; empty for its default headlight.
    """

    seed: int
    config: VineSceneConfig
    sdf: str
    model_name: str
    task_plane_point_W: np.ndarray
    task_plane_normal_W: np.ndarray
    stems: list[Stem]
    leaves: list[Leaf]
    target_index: int
    background: str
    texture_path: str | None
    branch_points_W: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    lights: tuple = ()

    @property
    def target(self) -> Stem:
        """The target stem, ``stems[target_index]``."""
        return self.stems[self.target_index]

    def occluding_leaves(self) -> list[Leaf]:
        """The leaves hung over the target stem (``occludes == target_index``)."""
        return [leaf for leaf in self.leaves if leaf.occludes == self.target_index]

    def BodyLabels(self, plant, model_instance) -> dict[str, int]:
        """Render label values of every stem, bunch and leaf (and ``base``) in ``plant``.

        MultibodyPlant labels each registered geometry with its body's index (the default
        when the SDF gives no ``(label, id)``), so the values depend on what else is in the
        plant; look them up here rather than assuming them.

        Args:
            plant: The MultibodyPlant the scene's SDF was added to.
            model_instance: The scene's model instance.

        Returns:
            {body name: label value as it appears in RgbdSensor's label image}.
        """
        names = ["base"] + [s.body_name for s in self.stems]
        names += [s.bunch_body_name for s in self.stems]
        names += [name for leaf in self.leaves for name in leaf.all_body_names()]
        return {n: int(plant.GetBodyByName(n, model_instance).index()) for n in names}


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


def _stem_name(i: int) -> str:
    return f"stem_{i}"


def _bunch_name(i: int) -> str:
    return f"bunch_{i}"


def _leaf_name(k: int) -> str:
    return f"leaf_{k}"


# --------------------------------------------------------------------------- drawing


def checked_config(config: VineSceneConfig | None) -> VineSceneConfig:
    """A validated copy of ``config`` (None: the defaults) with the vine's own bunch ranges
    where it leaves them None; raises ValueError naming a field."""
    if config is not None and not isinstance(config, VineSceneConfig):
        raise ValueError(f"config: expected a VineSceneConfig, got {type(config).__name__}")
    config = dataclasses.replace(config) if config is not None else VineSceneConfig()
    config.validate()
    for name, value in GENERATOR_DEFAULTS[config.vine].items():
        if getattr(config, name) is None:
            setattr(config, name, value)
    return config


def draw_texture_path(rng: np.random.Generator, seed: int, config: VineSceneConfig) -> str | None:
    """The backboard texture's absolute path, or None for "white".

    "busy" without a cache folder draws one of the committed textures; "photo" takes the
    photograph of ``seed`` (`pick_photo`, on its own stream: ``rng`` draws nothing, so the
    vine is the white board's); otherwise the texture of ``seed`` is generated into the cache
    folder if it is not there yet.
    """
    if config.background == "white":
        return None
    if config.background == PHOTO_BACKGROUND:
        photo = pick_photo(config.background_images, seed)
        return str(photo_texture_path(photo, config.texture_cache_dir))
    if config.background == "busy" and config.texture_cache_dir is None:
        k = int(rng.integers(len(COMMITTED_TEXTURE_SEEDS)))
        return str(texture_path(COMMITTED_TEXTURE_SEEDS[k]))
    return str(texture_path(seed, config.texture_cache_dir, kind=config.background))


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
    length = float(rng.uniform(*config.bunch_length))
    width = float(rng.uniform(*config.bunch_width))
    r_lo, r_hi = config.berry_radius
    centres, radii = berries(rng, length, width, (r_lo + r_hi) / 2, (r_hi - r_lo) / 2)
    return BunchLayout(
        stem_top_W=vec(top),
        stem_bottom_W=vec(bottom),
        stem_length=stem_length,
        stem_radius=config.stem_radius,
        length=length,
        berry_centres_B=tuple(vec(c) for c in centres),
        berry_radii=vec(radii),
        berry_rgba=tuple(_berry_rgba(rng, red) for _ in radii),
    )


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
        stem_name, bunch_name = _stem_name(i), _bunch_name(i)
        links += [stem_link(stem_name, bunch), weld("base", stem_name)]
        links += [bunch_link(bunch_name, bunch), weld(stem_name, bunch_name)]
    for k, leaf in enumerate(layout.leaves):
        name = _leaf_name(k)
        links += [_leaf_link(name, leaf), _leaf_hinge(name, leaf)]
        base += _stalk_xml(name, leaf, layout.branch)
    base_inertial = sdf_text.inertial(5.0, _BOARD_CENTRE_W, 0.5, 0.5, 0.5)
    n = len(layout.bunches)
    names = ["base"] + [_stem_name(i) for i in range(n)] + [_bunch_name(i) for i in range(n)]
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


def stem_record(i: int, bunch: BunchLayout) -> Stem:
    """The `Stem` of bunch ``i`` (bodies ``stem_<i>`` and ``bunch_<i>``)."""
    return Stem(
        _stem_name(i),
        _bunch_name(i),
        np.array(bunch.stem_top_W),
        np.array(bunch.stem_bottom_W),
        bunch.stem_radius,
        bunch.length,
        bunch_centre_W(bunch),
        len(bunch.berry_radii),
    )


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
