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
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser

from rgb2dmp.diagrams.station import sdf_text
from rgb2dmp.diagrams.unveil.backgrounds import BACKGROUNDS, COMMITTED_TEXTURE_SEEDS, TexturePath

__all__ = [
    "DEFAULT_CAMERA_POSITION_W",
    "Leaf",
    "Stem",
    "VineScene",
    "VineSceneConfig",
    "AddVineScene",
    "MakeVineScene",
]

GRAVITY = 9.81
BOARD_FRONT_X = 0.03
BOARD_THICKNESS = 0.02
BOARD_SIZE_YZ = (1.2, 1.0)
VIEW_CENTRE_W = np.array([0.0, 0.0, 1.0])
DEFAULT_CAMERA_POSITION_W = np.array([-0.68, 0.0, 1.0])
_FOCAL_PX = 615.0
_IMAGE_SIZE = (640, 480)


@dataclass
class VineSceneConfig:
    """Parameters of the random vine; every value range is inclusive.

    Attributes:
        background: Backboard look: "white", "busy" (a foliage-like texture) or "shapes" (a
            distractor texture of random shapes); the textures are
            :mod:`rgb2dmp.diagrams.unveil.backgrounds`'.
        texture_cache_dir: For "busy": None draws one of the committed textures
            ``models/textures/busy_<k>.png`` (k from the seed); a folder generates a texture
            for the scene seed into it instead (unlimited variety). "shapes" always draws the
            scene seed's texture, into this folder or the default cache.
        num_bunches: (min, max) number of grape bunches, within [1, 3].
        bunch_length: (min, max) bunch length (m), within [0.10, 0.25].
        bunch_width: (min, max) width of the bunch at its shoulders (m), within [0.05, 0.15].
        berry_radius: (min, max) berry radius (m), within [0.005, 0.013].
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
    num_bunches: tuple[int, int] = (1, 3)
    bunch_length: tuple[float, float] = (0.15, 0.20)
    bunch_width: tuple[float, float] = (0.08, 0.11)
    berry_radius: tuple[float, float] = (0.0075, 0.0095)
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

    def Validate(self) -> None:
        """Raises ValueError naming the first field out of its documented range."""
        if self.background not in BACKGROUNDS:
            raise ValueError(f"background: expected one of {BACKGROUNDS}, got {self.background!r}")
        sdf_text.check_range("num_bunches", self.num_bunches, 1, 3, integer=True)
        sdf_text.check_range("bunch_length", self.bunch_length, 0.10, 0.25)
        sdf_text.check_range("bunch_width", self.bunch_width, 0.05, 0.15)
        sdf_text.check_range("berry_radius", self.berry_radius, 0.005, 0.013)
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

    @property
    def target(self) -> Stem:
        """The target stem, ``stems[target_index]``."""
        return self.stems[self.target_index]

    def OccludingLeaves(self) -> list[Leaf]:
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
        names += [s.bunch_body_name for s in self.stems] + [lf.body_name for lf in self.leaves]
        return {n: int(plant.GetBodyByName(n, model_instance).index()) for n in names}


def _rpy_z_along(direction: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw of a frame whose z axis is ``direction`` (a cylinder's axis)."""
    R = RotationMatrix.MakeFromOneVector(np.asarray(direction, float), 2)
    return RollPitchYaw(R).vector()


def _cylinder_between(name: str, p0, p1, radius: float, rgba) -> str:
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    length = float(np.linalg.norm(d))
    return sdf_text.visual(
        name,
        sdf_text.pose((p0 + p1) / 2, _rpy_z_along(d / length)),
        sdf_text.cylinder(radius, length),
        rgba,
    )


def _branch_z(branch: np.ndarray, y: float) -> float:
    return float(np.interp(y, branch[:, 1], branch[:, 2]))


def _sample_bunch_ys(rng: np.random.Generator, n: int) -> list[float]:
    """First bunch near the view centre, others >= 0.17 m apart within |y| <= 0.25 m."""
    ys = [float(rng.uniform(-0.07, 0.07))]
    while len(ys) < n:
        y = float(rng.uniform(-0.25, 0.25))
        if all(abs(y - other) >= 0.17 for other in ys):
            ys.append(y)
    return ys


def _berries(rng, length: float, width: float, r_mean: float, r_spread: float):
    """Berry centres (relative to the bunch top, z down negative) and radii of one bunch.

    The bunch outline is a rounded inverted cone: half-width w(t) at depth fraction t in [0, 1]
    is ``width/2 * (0.55 + 0.45 * sin(pi * min(t / 0.3, 1) / 2)) * (1 - 0.8 t)``.
    """
    max_berries = 90
    centres, radii = np.empty((max_berries, 3)), np.empty(max_berries)
    n = 0
    depth_x = 0.012  # berries stay within x in [-depth_x, depth_x] of the bunch plane
    for _ in range(4000):
        if n >= max_berries:
            break
        r = float(rng.uniform(r_mean - r_spread, r_mean + r_spread))
        t = float(rng.uniform(0.0, 1.0))
        half_w = width / 2 * (0.55 + 0.45 * math.sin(math.pi * min(t / 0.3, 1.0) / 2))
        half_w *= 1.0 - 0.8 * t
        half_w = max(half_w - r, 0.0)
        c = np.array(
            [
                rng.uniform(-depth_x, depth_x),
                rng.uniform(-half_w, half_w),
                -(r + t * (length - 2 * r)),
            ]
        )
        if np.all(np.linalg.norm(centres[:n] - c, axis=1) >= 0.85 * (r + radii[:n])):
            centres[n], radii[n] = c, r
            n += 1
    return centres[:n], radii[:n]


def _leaf_visuals(name: str, length: float, width: float, rgba) -> str:
    """Three thin ellipsoid lobes in the leaf frame (hinge at origin, blade hanging along -z)."""
    petiole = 0.15 * length
    thick = 0.0012
    centre_z = -(petiole + length / 2)
    out = _cylinder_between(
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


def MakeVineScene(seed: int, config: VineSceneConfig | None = None) -> VineScene:
    """Generates a random vine scene.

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
    config = dataclasses.replace(config) if config is not None else VineSceneConfig()
    if not isinstance(config, VineSceneConfig):
        raise ValueError(f"config: expected a VineSceneConfig, got {type(config).__name__}")
    config.Validate()
    rng = np.random.default_rng(int(seed))
    model_name = "vine"
    links = []

    # --- Backboard and branch (on base). ---
    texture_path = None
    texture_uri = None
    board_rgba = (0.95, 0.95, 0.95, 1.0)
    if config.background != "white":
        if config.background == "busy" and config.texture_cache_dir is None:
            k = int(rng.integers(len(COMMITTED_TEXTURE_SEEDS)))
            path = TexturePath(COMMITTED_TEXTURE_SEEDS[k])
        else:
            path = TexturePath(int(seed), config.texture_cache_dir, kind=config.background)
        texture_path = str(path)
        texture_uri = path.as_uri()
        board_rgba = (1.0, 1.0, 1.0, 1.0)
    board_centre = (BOARD_FRONT_X + BOARD_THICKNESS / 2, 0.0, VIEW_CENTRE_W[2])
    board_size = (BOARD_THICKNESS, *BOARD_SIZE_YZ)
    base = sdf_text.visual(
        "board", sdf_text.pose(board_centre), sdf_text.box(board_size), board_rgba, texture_uri
    )
    base += sdf_text.collision("board", sdf_text.pose(board_centre), sdf_text.box(board_size), 0.5)

    branch_x = -0.005
    branch_r = float(rng.uniform(0.008, 0.012))
    z0 = float(rng.uniform(1.06, 1.12))
    ys = np.linspace(-0.6, 0.6, 7)
    branch = np.stack([np.full(7, branch_x), ys, z0 + rng.uniform(-0.015, 0.015, 7)], axis=1)
    bark = (0.40, 0.28, 0.16, 1.0)
    for i in range(len(branch) - 1):
        base += _cylinder_between(f"branch_{i}", branch[i], branch[i + 1], branch_r, bark)
        base += sdf_text.visual(
            f"branch_knot_{i}", sdf_text.pose(branch[i + 1]), sdf_text.sphere(branch_r), bark
        )

    # --- Bunches and stems. ---
    lo, hi = config.num_bunches
    n_bunches = int(rng.integers(lo, hi + 1))
    bunch_ys = _sample_bunch_ys(rng, n_bunches)
    stems: list[Stem] = []
    grape_hue = rng.uniform(0.0, 1.0)
    for i, y in enumerate(bunch_ys):
        stem_len = float(rng.uniform(*config.stem_length))
        lean = float(rng.uniform(-0.15, 0.15))
        top = np.array([0.0, y, _branch_z(branch, y) - 0.5 * branch_r])
        bottom = top + stem_len * np.array([0.0, math.sin(lean), -math.cos(lean)])
        length = float(rng.uniform(*config.bunch_length))
        width = float(rng.uniform(*config.bunch_width))
        r_lo, r_hi = config.berry_radius
        centres, radii = _berries(rng, length, width, (r_lo + r_hi) / 2, (r_hi - r_lo) / 2)
        stem_name, bunch_name = f"stem_{i}", f"bunch_{i}"
        stem_rgba = (0.45, 0.50, 0.20, 1.0)
        mid = (top + bottom) / 2
        stem_link = _cylinder_between(
            "stem", top - mid, bottom - mid, config.stem_radius, stem_rgba
        )
        stem_link += sdf_text.collision(
            "stem",
            sdf_text.pose((0, 0, 0), _rpy_z_along(bottom - top)),
            sdf_text.cylinder(config.stem_radius, stem_len),
            0.5,
        )
        stem_mass = 1000.0 * math.pi * config.stem_radius**2 * stem_len
        ic = stem_mass * stem_len**2 / 12
        links.append(
            f'<link name="{stem_name}">{sdf_text.pose(mid)}'
            f"{sdf_text.inertial(stem_mass, (0, 0, 0), ic, ic, ic)}{stem_link}</link>"
        )
        links.append(
            f'<joint name="{stem_name}_weld" type="fixed"><parent>base</parent>'
            f"<child>{stem_name}</child></joint>"
        )
        # Berries: dark purple (red grapes) or yellow-green (white grapes), one kind per scene.
        bunch = ""
        for j, (c, r) in enumerate(zip(centres, radii, strict=True)):
            if grape_hue < 0.6:
                rgba = (0.25 + 0.1 * rng.random(), 0.08, 0.25 + 0.12 * rng.random(), 1.0)
            else:
                rgba = (0.62 + 0.1 * rng.random(), 0.72 + 0.1 * rng.random(), 0.30, 1.0)
            bunch += sdf_text.visual(f"berry_{j}", sdf_text.pose(c), sdf_text.sphere(r), rgba)
        rachis_end = np.array([0.0, 0.0, -0.8 * length])
        bunch += _cylinder_between("rachis", (0, 0, 0.002), rachis_end, 0.0025, stem_rgba)
        box_lo = (centres - radii[:, None]).min(axis=0)
        box_hi = (centres + radii[:, None]).max(axis=0)
        centre_local = (box_lo + box_hi) / 2
        half = (box_hi - box_lo) / 2
        bunch += sdf_text.collision(
            "bunch", sdf_text.pose(centre_local), sdf_text.ellipsoid(*half), 0.5
        )
        bunch_mass = float(np.sum(1050.0 * 4 / 3 * math.pi * radii**3))
        a2, b2, c2 = half**2
        links.append(
            f'<link name="{bunch_name}">{sdf_text.pose(bottom)}'
            + sdf_text.inertial(
                bunch_mass,
                centre_local,
                bunch_mass * (b2 + c2) / 5,
                bunch_mass * (a2 + c2) / 5,
                bunch_mass * (a2 + b2) / 5,
            )
            + f"{bunch}</link>"
        )
        links.append(
            f'<joint name="{bunch_name}_weld" type="fixed"><parent>{stem_name}</parent>'
            f"<child>{bunch_name}</child></joint>"
        )
        stems.append(
            Stem(
                stem_name,
                bunch_name,
                top,
                bottom,
                config.stem_radius,
                length,
                bottom + centre_local,
                len(radii),
            )
        )

    target_index = _nearest_to_image_centre([s.bunch_centre_W for s in stems])

    # --- Leaves. ---
    # (y of the stem to hide or None, stem index): occluders of the target first.
    plans = []
    lo, hi = config.occluding_leaves
    for _ in range(int(rng.integers(lo, hi + 1))):
        plans.append(target_index)
    for i in range(len(stems)):
        if i != target_index and rng.random() < 0.7:
            plans.append(i)
    lo, hi = config.extra_leaves
    for _ in range(int(rng.integers(lo, hi + 1))):
        plans.append(-1)
    n_leaves = len(plans)
    # Distinct depths, 3 mm apart, centred on the task plane, in random order.
    depth_offsets = (np.arange(n_leaves) - (n_leaves - 1) / 2) * 0.003
    depth_offsets = depth_offsets[rng.permutation(n_leaves)]
    leaves: list[Leaf] = []
    k_lo, k_hi = config.leaf_stiffness
    for k, target in enumerate(plans):
        if target >= 0:
            stem = stems[target]
            need = float(stem.top_W[2] - stem.bottom_W[2]) + 0.03
            l_lo = min(max(config.leaf_length[0], need / 1.15), config.leaf_length[1])
            length = float(rng.uniform(l_lo, config.leaf_length[1]))
            tilt = float(rng.uniform(-0.5, 0.5) * config.leaf_rest_tilt)
            y_hinge = float(
                stem.top_W[1] + rng.uniform(-0.015, 0.015) - 0.6 * length * math.sin(tilt)
            )
        else:
            length = float(rng.uniform(*config.leaf_length))
            tilt = float(rng.uniform(-1.0, 1.0) * config.leaf_rest_tilt)
            y_hinge = float(rng.uniform(-0.40, 0.40))
        width = length * float(rng.uniform(0.85, 1.0))
        x_leaf = config.task_plane_x + float(depth_offsets[k])
        hinge = np.array([x_leaf, y_hinge, _branch_z(branch, y_hinge) + rng.uniform(0.0, 0.015)])
        stiffness = float(rng.uniform(k_lo, k_hi))
        # Blade ~ 0.7 of its bounding rectangle; the petiole adds a little.
        mass = config.leaf_areal_density * 0.7 * length * width + 0.0003
        d = 0.15 * length + length / 2  # hinge to blade centre (m)
        ixx_c = mass * (width**2 + length**2) / 12  # about the blade normal (x)
        thick = 0.003  # an effective thickness keeps the inertia strictly physical
        iyy_c = mass * (length**2 + thick**2) / 12
        izz_c = mass * (width**2 + thick**2) / 12
        i_hinge = ixx_c + mass * d**2
        damping = 2.0 * config.leaf_damping_ratio * math.sqrt(stiffness * i_hinge)
        # Gravity torque about +x at rest is -m g r_y with r_y = d sin(tilt); the spring
        # torque -k (q - q_ref) at q = 0 must cancel it.
        q_ref = mass * GRAVITY * d * math.sin(tilt) / stiffness
        shade = rng.uniform(-0.06, 0.06)
        rgba = (0.22 + shade, 0.52 + 1.5 * shade, 0.16, 1.0)
        name = f"leaf_{k}"
        rpy = (tilt, 0.0, 0.0)
        body = sdf_text.inertial(mass, (0, 0, -d), ixx_c, iyy_c, izz_c)
        body += _leaf_visuals(name, length, width, rgba)
        body += sdf_text.collision(
            "blade",
            sdf_text.pose((0, 0, -d)),
            sdf_text.box((0.016, 0.75 * width, 0.85 * length)),
            config.leaf_friction,
        )
        links.append(f'<link name="{name}">{sdf_text.pose(hinge, rpy)}{body}</link>')
        links.append(
            f'<joint name="{name}_hinge" type="revolute"><parent>base</parent>'
            f'<child>{name}</child><axis><xyz expressed_in="__model__">1 0 0</xyz>'
            f"<limit><lower>-1.4</lower><upper>1.4</upper></limit>"
            f"<dynamics><damping>{damping:.9e}</damping><friction>0</friction>"
            f"<spring_reference>{q_ref:.9e}</spring_reference>"
            f"<spring_stiffness>{stiffness:.9e}</spring_stiffness></dynamics></axis></joint>"
        )
        stalk_from = np.array([branch_x, y_hinge, _branch_z(branch, y_hinge)])
        base += _cylinder_between(f"{name}_stalk", stalk_from, hinge, 0.002, bark)
        blade_centre = hinge + RotationMatrix(RollPitchYaw(rpy)).multiply(np.array([0, 0, -d]))
        leaves.append(
            Leaf(
                name,
                f"{name}_hinge",
                hinge,
                length,
                width,
                tilt,
                mass,
                stiffness,
                damping,
                q_ref,
                blade_centre,
                int(target),
            )
        )

    base_link = (
        f'<link name="base">{sdf_text.inertial(5.0, board_centre, 0.5, 0.5, 0.5)}{base}</link>'
    )
    names = ["base"] + [s.body_name for s in stems] + [s.bunch_body_name for s in stems]
    names += [leaf.body_name for leaf in leaves]
    members = "".join(f"<drake:member>{n}</drake:member>" for n in names)
    group = (
        f'<drake:collision_filter_group name="vine">{members}'
        "<drake:ignored_collision_filter_group>vine</drake:ignored_collision_filter_group>"
        "</drake:collision_filter_group>"
    )
    sdf = (
        '<?xml version="1.0"?>\n<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n'
        f'<model name="{model_name}">\n'
        + base_link
        + "\n"
        + "\n".join(links)
        + "\n"
        + group
        + "\n</model>\n</sdf>\n"
    )
    return VineScene(
        seed=int(seed),
        config=config,
        sdf=sdf,
        model_name=model_name,
        task_plane_point_W=np.array([config.task_plane_x, 0.0, VIEW_CENTRE_W[2]]),
        task_plane_normal_W=np.array([-1.0, 0.0, 0.0]),
        stems=stems,
        leaves=leaves,
        target_index=target_index,
        background=config.background,
        texture_path=texture_path,
        branch_points_W=branch,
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


def _nearest_to_image_centre(points_W: list[np.ndarray]) -> int:
    """Index of the point whose pinhole projection from the default camera is nearest the
    image centre (camera at DEFAULT_CAMERA_POSITION_W looking +x, image x = world -y)."""
    best, best_d = 0, math.inf
    for i, p in enumerate(points_W):
        depth = p[0] - DEFAULT_CAMERA_POSITION_W[0]
        u = _FOCAL_PX * -(p[1] - DEFAULT_CAMERA_POSITION_W[1]) / depth
        v = _FOCAL_PX * -(p[2] - DEFAULT_CAMERA_POSITION_W[2]) / depth
        d = math.hypot(u, v)
        if d < best_d:
            best, best_d = i, d
    return best
