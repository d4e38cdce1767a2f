"""The mock-up vine: dense artificial ivy over grape bunches, canes and wires, a folded sheet.

Modelled on the paper's mock-up (the real set's images): dozens of ivy leaves of several sizes
and shades over the whole view, 1-4 bunches hanging from a cane, woody canes and wires across
the frame, aluminium frame posts at the sides and a white sheet with folds behind. World W, z
up, metres; the default camera at (-0.68, 0, 1.0) looks along +x (image x = world -y).

Depths (x, towards the sheet): the tool's task plane at ``task_plane_x`` (-0.05); the leaves the
tool can reach hang there, 1 mm apart (the target's occluders nearest it); the cane the
bunches hang from at x = -0.005, the stems and bunches at x = 0; further canes and wires behind
the stems (x 0.012-0.04); the posts at x = 0.045; the sheet's mean plane at x = 0.085.

Leaves come in two kinds:

- ``leaf_<k>``: a leaf in the tool's reach (its blade within REACH_RADIUS of the target stem,
  at the task plane): a blade on a springy petiole, two bodies: ``leaf_<k>_petiole`` on the
  revolute joint ``leaf_<k>_bend`` (axis world +x at the attachment, bending in the task
  plane) and the blade ``leaf_<k>`` on ``leaf_<k>_twist`` (axis along the petiole, turning the
  blade out of the plane). Both joints carry springs whose references balance gravity at the
  pose written (q = 0), damping and limits; the blade has a 24 mm collision box across the
  plane. A chain of rigid bodies rather than a deformable leaf: on these cores one coarse FEM
  leaf alone runs at about real time, where a dozen such chains beside the arms cost a few
  per cent of a step (../VINE.md figures; `benchmarks/episode.py` measures the scene).
- every other leaf is visual geometry of ``base`` (no joint, no collision): out of reach it
  never moves, and it costs only its triangles to render. Such leaves stay out of the reach
  disc in front of the stems, so nothing the tool cannot move hides the target stem.

Every vine body is in the collision filter group ``vine`` that ignores itself. A scene's
lights (a camera headlight and a world key light, drawn from the seed) go to the camera's
renderer through ``VineScene.lights``.

Generation is two steps as for the sparse vine: `draw_mockup_layout` makes every random choice
into a frozen `MockupLayout`; `write_mockup_sdf` writes it. `make_mockup_scene` composes them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import LightParameter, Rgba
from pydrake.math import RollPitchYaw, RotationMatrix

from rgb2dmp.diagrams.station import sdf_text
from rgb2dmp.diagrams.unveil.ivy_meshes import (
    IVY_SHAPES,
    SHEET_VARIANTS,
    ivy_leaf_area,
    ivy_leaf_centroid,
    ivy_leaf_meshes,
    ivy_leaf_outline,
    ivy_leaf_width,
    sheet_mesh,
)
from rgb2dmp.diagrams.unveil.scene import (
    Leaf,
    VineScene,
    VineSceneConfig,
    checked_config,
    draw_texture_path,
    stem_record,
)
from rgb2dmp.diagrams.unveil.vine_parts import (
    BARK_RGBA,
    GRAVITY,
    RGBA,
    BunchLayout,
    Vec3,
    berries,
    bunch_box,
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
    "REACH_RADIUS",
    "CaneLayout",
    "IvyLeafLayout",
    "LightLayout",
    "MockupLayout",
    "draw_mockup_layout",
    "make_mockup_scene",
    "write_mockup_sdf",
]

MODEL_NAME = "vine"
CANE_X = -0.005
"""x of the cane the bunches hang from (m, world)."""
BACK_X = (0.012, 0.04)
"""Depth range of the canes, wires and leaves behind the stems (m, world)."""
POST_X = 0.045
SHEET_X = 0.085
SHEET_CENTRE_Z = 1.0
BOARD_SIZE_YZ = (1.3, 1.1)
REACH_RADIUS = 0.17
"""Radius (m) of the disc in the task plane, about the target stem's bottom raised 6 cm, whose
leaves are on petiole chains; no leaf the tool cannot move hangs in front of it."""
_REACH_LIFT = 0.06
MAX_CHAIN_LEAVES = 12
"""At most this many leaves on petiole chains (the rest of the reach disc's leaves go behind)."""
CHAIN_SPACING = 0.001
"""Depth step (m) between the chain leaves' planes (they do not collide with each other)."""
STATIC_LEAVES = (40, 60)
"""(min, max) leaves of ``base``, visual only, over the whole frame."""
_VIEW_Y = 0.40
"""Half width (m) of the band, about y = 0, that leaves are spread over (the view is +-0.36)."""
_VIEW_Z = (0.70, 1.30)
_POST_RGBA = (0.50, 0.52, 0.55, 1.0)
_CLAMP_RGBA = (0.08, 0.08, 0.09, 1.0)
_WIRE_RGBA = (0.55, 0.56, 0.58, 1.0)
_PETIOLE_RGBA = (0.30, 0.36, 0.14, 1.0)
_PETIOLE_MASS = 0.0003
_PETIOLE_RADIUS = 0.0015
_BLADE_BOX_THICKNESS = 0.024
_BEND_LIMIT = 1.4
_TWIST_LIMIT = 0.35
_TWIST_STIFFNESS_RATIO = 4.0
"""Twist spring stiffness as a fraction of the bend spring's."""


@dataclass(frozen=True)
class CaneLayout:
    """A woody cane or a wire: cylinders between the points (visual only, on ``base``).

    Attributes:
        points_W: Polyline vertices (m, world).
        radius: Cylinder radius (m).
        rgba: Colour.
    """

    points_W: tuple[Vec3, ...]
    radius: float
    rgba: RGBA

    def z_at(self, y: float) -> float:
        """Height (m) of the polyline at world ``y`` (vertices sorted by y), linear between."""
        points = np.asarray(self.points_W)
        order = np.argsort(points[:, 1])
        return float(np.interp(y, points[order, 1], points[order, 2]))


@dataclass(frozen=True)
class IvyLeafLayout:
    """One ivy leaf: a blade mesh at the end of a petiole.

    Frames: L at ``attach_W`` is the world frame turned by ``hang`` about +x; the petiole runs
    ``petiole_length`` along -z of L to the blade frame B, which is L turned by ``twist`` about
    its z axis (and, for leaves of ``base``, by ``pitch`` about its y axis); the blade mesh
    hangs along -z of B, scaled by ``length``.

    Attributes:
        shape: Index of the ivy mesh (`ivy_meshes.ivy_leaf_meshes`).
        attach_W: Petiole's upper end (m, world).
        length: Blade length (m).
        petiole_length: Petiole length (m).
        hang: In-plane angle of the petiole from straight down, about world +x (rad).
        twist: Blade rotation about the petiole (rad).
        pitch: Blade tilt about B's y axis, tip towards the camera when > 0 (rad; 0 on chains).
        chain: True for a leaf on a petiole chain, False for visual geometry of ``base``.
        stalk_from_W: Where the visual stalk from the cane to ``attach_W`` starts (m, world).
        occludes: Index of the bunch whose stem it was hung over, or -1.
        mass: Blade mass (kg; 0 for leaves of ``base``).
        bend_stiffness: Bend spring (N m/rad).
        twist_stiffness: Twist spring (N m/rad).
        bend_damping: Bend damping (N m s/rad).
        twist_damping: Twist damping (N m s/rad).
        bend_reference: Bend spring reference (rad) balancing gravity at q = 0.
        twist_reference: Twist spring reference (rad) balancing gravity at q = 0.
        friction: Coulomb friction of the blade's collision box.
    """

    shape: int
    attach_W: Vec3
    length: float
    petiole_length: float
    hang: float
    twist: float
    pitch: float
    chain: bool
    stalk_from_W: Vec3
    occludes: int
    mass: float = 0.0
    bend_stiffness: float = 0.0
    twist_stiffness: float = 0.0
    bend_damping: float = 0.0
    twist_damping: float = 0.0
    bend_reference: float = 0.0
    twist_reference: float = 0.0
    friction: float = 0.6


@dataclass(frozen=True)
class LightLayout:
    """One light of the camera's renderer.

    Attributes:
        frame: "camera" (moves with the camera) or "world".
        direction: Direction the light travels, in ``frame``.
        intensity: Intensity (1 is the renderer's default headlight).
        rgb: Colour, each in [0, 1].
    """

    frame: str
    direction: Vec3
    intensity: float
    rgb: Vec3

    def parameter(self) -> LightParameter:
        """The LightParameter of a directional light."""
        return LightParameter(
            type="directional",
            color=Rgba(*self.rgb, 1.0),
            frame=self.frame,
            intensity=self.intensity,
            direction=np.asarray(self.direction, dtype=float),
        )


@dataclass(frozen=True)
class MockupLayout:
    """Everything `draw_mockup_layout` draws for one scene; `write_mockup_sdf` writes it.

    Attributes:
        texture_path: The board's texture PNG for a textured or photo background; None for the
            folded sheet.
        sheet_variant: Which folded sheet (`ivy_meshes.sheet_mesh`).
        post_ys: World y of the two frame posts (m).
        top_bar_z: Height of the frame's top bar (m).
        cane: The cane the bunches hang from.
        canes: Further canes, twigs and wires (behind the stems).
        bunches: The stems with their bunches.
        leaves: The ivy leaves, those on chains first.
        target_index: Index into ``bunches`` of the bunch nearest the image centre from the
            default viewpoint.
        lights: The renderer's lights.
    """

    texture_path: str | None
    sheet_variant: int
    post_ys: tuple[float, float]
    top_bar_z: float
    cane: CaneLayout
    canes: tuple[CaneLayout, ...]
    bunches: tuple[BunchLayout, ...]
    leaves: tuple[IvyLeafLayout, ...]
    target_index: int
    lights: tuple[LightLayout, ...]


# --------------------------------------------------------------------------- geometry


def _R_L(hang: float) -> RotationMatrix:
    return RotationMatrix.MakeXRotation(hang)


def _R_B(leaf: IvyLeafLayout) -> RotationMatrix:
    """Blade frame's orientation in world."""
    R = _R_L(leaf.hang).multiply(RotationMatrix.MakeZRotation(leaf.twist))
    return R.multiply(RotationMatrix.MakeYRotation(leaf.pitch))


def _blade_origin_W(leaf: IvyLeafLayout) -> np.ndarray:
    return np.asarray(leaf.attach_W) + _R_L(leaf.hang).multiply(
        np.array([0.0, 0.0, -leaf.petiole_length])
    )


def _centroid_B(shape: int, length: float) -> np.ndarray:
    cy, cz = ivy_leaf_centroid(shape)
    return np.array([0.0, cy * length, cz * length])


def blade_centre_W(leaf: IvyLeafLayout) -> np.ndarray:
    """The blade's centroid at rest (m, world)."""
    return _blade_origin_W(leaf) + _R_B(leaf).multiply(_centroid_B(leaf.shape, leaf.length))


def _blade_moments(shape: int, length: float, mass: float) -> tuple[float, float, float]:
    """Principal moments (kg m^2) of the blade about its centroid along B's axes: a plate in
    B's y-z plane, its width and length from the outline, 3 mm effective thickness."""
    width, thick = ivy_leaf_width(shape) * length, 0.003
    return (
        mass * (width**2 + length**2) / 12,
        mass * (length**2 + thick**2) / 12,
        mass * (width**2 + thick**2) / 12,
    )


def _gravity_torque(axis_W, point_W, masses_and_centres) -> float:
    """Gravity's torque (N m) about the axis through ``point_W`` of point masses."""
    g = np.array([0.0, 0.0, -GRAVITY])
    total = np.zeros(3)
    for mass, centre in masses_and_centres:
        total += np.cross(np.asarray(centre) - point_W, mass * g)
    return float(np.asarray(axis_W) @ total)


def _with_springs(leaf: IvyLeafLayout, stiffness: float, config: VineSceneConfig):
    """The chain leaf with its mass, springs balancing gravity at rest, and damping."""
    mass = config.leaf_areal_density * ivy_leaf_area(leaf.shape) * leaf.length**2
    attach = np.asarray(leaf.attach_W)
    R_L = _R_L(leaf.hang)
    petiole_centre = attach + R_L.multiply(np.array([0.0, 0.0, -leaf.petiole_length / 2]))
    end = _blade_origin_W(leaf)
    leaf_draft = IvyLeafLayout(**{**leaf.__dict__, "pitch": 0.0})
    centre = blade_centre_W(leaf_draft)
    bend_axis = np.array([1.0, 0.0, 0.0])
    twist_axis = R_L.multiply(np.array([0.0, 0.0, 1.0]))
    tau_bend = _gravity_torque(bend_axis, attach, [(_PETIOLE_MASS, petiole_centre), (mass, centre)])
    tau_twist = _gravity_torque(twist_axis, end, [(mass, centre)])
    twist_k = _TWIST_STIFFNESS_RATIO * stiffness
    moments = _blade_moments(leaf.shape, leaf.length, mass)
    r_bend = np.linalg.norm(np.cross(bend_axis, centre - attach))
    i_bend = moments[0] + mass * r_bend**2 + _PETIOLE_MASS * leaf.petiole_length**2 / 3
    r_twist = np.linalg.norm(np.cross(twist_axis, centre - end))
    i_twist = moments[2] + mass * r_twist**2
    ratio = config.leaf_damping_ratio
    return IvyLeafLayout(
        **{
            **leaf_draft.__dict__,
            "mass": float(mass),
            "bend_stiffness": float(stiffness),
            "twist_stiffness": float(twist_k),
            "bend_damping": float(2.0 * ratio * math.sqrt(stiffness * i_bend)),
            "twist_damping": float(2.0 * ratio * math.sqrt(twist_k * i_twist)),
            "bend_reference": -tau_bend / stiffness,
            "twist_reference": -tau_twist / twist_k,
            "friction": config.leaf_friction,
        }
    )


# --------------------------------------------------------------------------- drawing


def _draw_frame(rng: np.random.Generator) -> tuple[tuple[float, float], float]:
    """The posts' y (about +-0.30 m: the image edges at the default view) and the top bar's z."""
    left = float(0.30 + rng.uniform(-0.02, 0.02))
    right = float(-0.30 + rng.uniform(-0.02, 0.02))
    return (left, right), float(rng.uniform(1.22, 1.25))


def _polyline(rng, start, end, n: int, wobble: float, x: float) -> tuple[Vec3, ...]:
    """``n`` points from (y, z) ``start`` to ``end`` at depth ``x`` with +-``wobble`` (m)."""
    t = np.linspace(0.0, 1.0, n)
    y = start[0] + t * (end[0] - start[0])
    z = start[1] + t * (end[1] - start[1]) + rng.uniform(-wobble, wobble, n)
    return tuple(vec((x, yi, zi)) for yi, zi in zip(y, z, strict=True))


def _bark(rng: np.random.Generator) -> RGBA:
    s = float(rng.uniform(-0.06, 0.06))
    return (BARK_RGBA[0] + s, BARK_RGBA[1] + s, BARK_RGBA[2] + 0.5 * s, 1.0)


def _draw_main_cane(rng: np.random.Generator) -> CaneLayout:
    """The cane the bunches hang from: across the view at z 1.10-1.16 m, a little sloped."""
    z0, slope = float(rng.uniform(1.10, 1.16)), float(rng.uniform(-0.06, 0.06))
    points = _polyline(rng, (0.45, z0 + slope), (-0.45, z0 - slope), 9, 0.01, CANE_X)
    return CaneLayout(points, float(rng.uniform(0.006, 0.010)), _bark(rng))


def _draw_back_canes(rng: np.random.Generator) -> tuple[CaneLayout, ...]:
    """A low cane, 2-4 diagonal canes, 4-8 twigs and 1-2 wires, all behind the stems."""
    canes = []
    z_low = float(rng.uniform(0.80, 0.88))
    x = float(rng.uniform(*BACK_X))
    canes.append(
        CaneLayout(
            _polyline(rng, (0.45, z_low), (-0.45, z_low + rng.uniform(-0.05, 0.05)), 9, 0.012, x),
            float(rng.uniform(0.006, 0.010)),
            _bark(rng),
        )
    )
    for _ in range(int(rng.integers(2, 5))):
        y0 = float(rng.uniform(-0.35, 0.35))
        y1 = float(np.clip(y0 + rng.choice([-1, 1]) * rng.uniform(0.2, 0.5), -0.45, 0.45))
        start, end = (y0, rng.uniform(0.68, 0.80)), (y1, rng.uniform(1.18, 1.32))
        x = float(rng.uniform(*BACK_X))
        canes.append(
            CaneLayout(
                _polyline(rng, start, end, 7, 0.01, x), float(rng.uniform(0.004, 0.008)), _bark(rng)
            )
        )
    for _ in range(int(rng.integers(4, 9))):
        y0, z0 = float(rng.uniform(-0.35, 0.35)), float(rng.uniform(0.75, 1.25))
        angle = float(rng.uniform(0.0, 2 * math.pi))
        reach = float(rng.uniform(0.08, 0.2))
        end = (y0 + reach * math.cos(angle), z0 + reach * math.sin(angle))
        x = float(rng.uniform(*BACK_X))
        canes.append(CaneLayout(_polyline(rng, (y0, z0), end, 3, 0.004, x), 0.002, _bark(rng)))
    for _ in range(int(rng.integers(1, 3))):
        z = float(rng.uniform(0.9, 1.25))
        x = float(rng.uniform(*BACK_X))
        points = _polyline(rng, (0.45, z), (-0.45, z + rng.uniform(-0.08, 0.08)), 2, 0.0, x)
        canes.append(CaneLayout(points, 0.0012, _WIRE_RGBA))
    return tuple(canes)


def _sample_bunch_ys(rng: np.random.Generator, n: int) -> list[float]:
    """The target's bunch near the view centre, others >= 0.14 m apart within the posts."""
    ys = [float(rng.uniform(-0.06, 0.06))]
    for _ in range(200):
        if len(ys) >= n:
            break
        y = float(rng.uniform(-0.26, 0.26))
        if all(abs(y - other) >= 0.14 for other in ys):
            ys.append(y)
    return ys


def _berry_rgba(rng: np.random.Generator, pale: bool) -> RGBA:
    """Pale green (as the mock-up's) or dark purple grapes, a little varied."""
    s = float(rng.uniform(-0.05, 0.05))
    if pale:
        return (0.78 + s, 0.84 + s, 0.58 + 1.5 * s, 1.0)
    return (0.22 + s, 0.08, 0.24 + s, 1.0)


def _draw_bunch(
    rng: np.random.Generator, cane: CaneLayout, y: float, config: VineSceneConfig
) -> BunchLayout:
    """A stem from the cane at ``y`` and its bunch, pale or dark, with a wing 40 % of the time."""
    pale = bool(rng.random() < 0.7)
    stem_length = float(rng.uniform(*config.stem_length))
    lean = float(rng.uniform(-0.15, 0.15))
    top = np.array([0.0, y, cane.z_at(y) - 0.5 * cane.radius])
    bottom = top + stem_length * np.array([0.0, math.sin(lean), -math.cos(lean)])
    length = float(rng.uniform(*config.bunch_length))
    width = float(rng.uniform(*config.bunch_width))
    r_lo, r_hi = config.berry_radius
    centres, radii = berries(rng, length, width, (r_lo + r_hi) / 2, (r_hi - r_lo) / 2)
    if rng.random() < 0.4:
        side = float(rng.choice([-1.0, 1.0]))
        wing_c, wing_r = berries(rng, 0.45 * length, 0.5 * width, (r_lo + r_hi) / 2, 0.0)
        offset = np.array([0.0, side * 0.45 * width, -0.12 * length])
        keep = [
            i
            for i, c in enumerate(wing_c + offset)
            if np.all(np.linalg.norm(centres - c, axis=1) >= 0.85 * (radii + wing_r[i]))
        ]
        centres = np.vstack([centres, wing_c[keep] + offset])
        radii = np.concatenate([radii, wing_r[keep]])
    return BunchLayout(
        stem_top_W=vec(top),
        stem_bottom_W=vec(bottom),
        stem_length=stem_length,
        stem_radius=config.stem_radius,
        length=length,
        berry_centres_B=tuple(vec(c) for c in centres),
        berry_radii=vec(radii),
        berry_rgba=tuple(_berry_rgba(rng, pale) for _ in radii),
    )


def _reach_centre(bunch: BunchLayout) -> np.ndarray:
    """The reach disc's centre: the target stem's bottom raised _REACH_LIFT (m, world)."""
    return np.asarray(bunch.stem_bottom_W) + np.array([0.0, 0.0, _REACH_LIFT])


def _in_reach(leaf: IvyLeafLayout, centre_W: np.ndarray) -> bool:
    """Whether any of the blade may lie within REACH_RADIUS of ``centre_W`` in the y-z plane."""
    d = (blade_centre_W(leaf) - centre_W)[1:]
    return float(np.linalg.norm(d)) < REACH_RADIUS + 0.6 * leaf.length


def _draw_leaf(
    rng: np.random.Generator,
    attach_yz: tuple[float, float],
    x: float,
    stalk_from_W,
    length: float,
    hang: float,
    occludes: int,
    static: bool,
    petiole: tuple[float, float] = (0.15, 0.35),
) -> IvyLeafLayout:
    """One leaf of a random shape at depth ``x``, its petiole ``petiole`` (a range) times its
    length; a leaf of ``base`` gets a random pitch."""
    return IvyLeafLayout(
        shape=int(rng.integers(IVY_SHAPES)),
        attach_W=(float(x), float(attach_yz[0]), float(attach_yz[1])),
        length=float(length),
        petiole_length=float(rng.uniform(*petiole) * length),
        hang=float(hang),
        twist=float(rng.uniform(-0.6, 0.6) if static else rng.uniform(-0.25, 0.25)),
        pitch=float(rng.uniform(-0.35, 0.35) if static else 0.0),
        chain=not static,
        stalk_from_W=vec(stalk_from_W),
        occludes=int(occludes),
    )


OCCLUDER_LENGTH = (0.06, 0.17)
"""Range (m) an occluder's blade length is kept in; within it the length is set by the cover."""


def _draw_occluders(rng, cane, bunches, target_index) -> list[IvyLeafLayout]:
    """Two to four leaves hung over the target stem, one or two over each other bunch's, from
    one twig 3-7 cm above the cane (+-8 mm, +-10 mm beside the stem, hanging within 0.2 rad
    of straight down); each as long as it takes for its lowest point to reach 1.5-3 cm below
    its stem's bottom (within OCCLUDER_LENGTH), so the blades' broad part covers the stem and a
    finger at the bunch's top starts on their tips."""
    leaves = []
    for i, bunch in enumerate(bunches):
        count = int(rng.integers(2, 5)) if i == target_index else int(rng.integers(1, 3))
        twig = float(rng.uniform(0.03, 0.07))
        for _ in range(count):
            y = float(bunch.stem_top_W[1] + rng.uniform(-0.01, 0.01))
            z = float(cane.z_at(y) + twig + rng.uniform(-0.008, 0.008))
            hang = float(rng.uniform(-0.2, 0.2))
            unit = _draw_leaf(
                rng, (0.0, 0.0), 0.0, (0, 0, 0), 1.0, hang, i, static=False, petiole=(0.08, 0.18)
            )
            reach = -float(blade_outline_W(unit)[:, 1].min())
            bottom = float(bunch.stem_bottom_W[2] - rng.uniform(0.015, 0.03))
            length = float(np.clip((z - bottom) / reach, *OCCLUDER_LENGTH))
            leaves.append(
                IvyLeafLayout(
                    **{
                        **unit.__dict__,
                        "attach_W": (0.0, y, z),
                        "stalk_from_W": (CANE_X, y, cane.z_at(y)),
                        "length": length,
                        "petiole_length": unit.petiole_length * length,
                    }
                )
            )
    return leaves


def _outline_points_W(leaf: IvyLeafLayout) -> np.ndarray:
    """The blade's outline at rest (m, world), shape (n, 3)."""
    outline = ivy_leaf_outline(leaf.shape) * leaf.length
    points_B = np.column_stack([np.zeros(len(outline)), outline])
    return _blade_origin_W(leaf) + (_R_B(leaf).matrix() @ points_B.T).T


def blade_outline_W(leaf: IvyLeafLayout) -> np.ndarray:
    """The blade's outline at rest in the world's y-z plane (m), shape (n, 2)."""
    return _outline_points_W(leaf)[:, 1:]


def _behind_stems(leaf: IvyLeafLayout) -> IvyLeafLayout:
    """The leaf moved back along x until no point of its outline (twisted and pitched as it
    is) comes nearer the camera than BACK_X[0], behind the stems and the bunches' middle."""
    gap = BACK_X[0] - float(_outline_points_W(leaf)[:, 0].min())
    if gap <= 0.0:
        return leaf
    x, y, z = leaf.attach_W
    return IvyLeafLayout(**{**leaf.__dict__, "attach_W": (x + gap, y, z)})


def _inside(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Which of ``points`` (n, 2) lie inside ``polygon`` (m, 2) (even-odd rule)."""
    inside = np.zeros(len(points), dtype=bool)
    a, b = polygon, np.roll(polygon, -1, axis=0)
    for (ay, az), (by, bz) in zip(a, b, strict=True):
        crosses = (az > points[:, 1]) != (bz > points[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            y_cross = ay + (points[:, 1] - az) * (by - ay) / (bz - az)
        inside ^= crosses & (points[:, 0] < y_cross)
    return inside


def covers_stem(leaf: IvyLeafLayout, bunch: BunchLayout, margin: float = 0.01) -> bool:
    """Whether the blade at rest covers any of the stem or the 2 cm below it (where a sweep
    starts), widened by ``margin`` (m) each side, seen along x."""
    top = np.asarray(bunch.stem_top_W)[1:]
    bottom = np.asarray(bunch.stem_bottom_W)[1:] - [0.0, 0.02]
    t = np.linspace(0.0, 1.0, 12)[:, None]
    line = top + t * (bottom - top)
    points = np.vstack([line + [dy, 0.0] for dy in (-margin, 0.0, margin)])
    return bool(_inside(points, blade_outline_W(leaf)).any())


def _draw_neighbours(rng, cane, target: BunchLayout, config) -> list[IvyLeafLayout]:
    """Four to eight leaves near the target stem, on the cane beside it or on twigs above,
    none covering the stem (those over it are the occluders'): a draw that would is drawn
    again, up to five times, then left out."""
    leaves = []
    y_t = target.stem_top_W[1]
    for _ in range(int(rng.integers(4, 9))):
        for _ in range(5):
            y = float(y_t + rng.choice([-1, 1]) * rng.uniform(0.03, 0.15))
            z = float(cane.z_at(y) + (rng.uniform(0.03, 0.09) if rng.random() < 0.4 else 0.005))
            length = float(rng.uniform(0.06, config.leaf_length[1]))
            hang = float(rng.uniform(-1.0, 1.0))
            support = (CANE_X, y, cane.z_at(y))
            leaf = _draw_leaf(rng, (y, z), 0.0, support, length, hang, -1, static=False)
            if not covers_stem(leaf, target):
                leaves.append(leaf)
                break
    return leaves


def _over_bunch(leaf: IvyLeafLayout, bunches: tuple[BunchLayout, ...]) -> bool:
    """Whether the blade's centre lies over a bunch's berries (their box in the y-z plane,
    widened by a quarter of the leaf's length)."""
    centre = blade_centre_W(leaf)
    for bunch in bunches:
        box_centre, half = bunch_box(bunch)
        d = np.abs(centre - (np.asarray(bunch.stem_bottom_W) + box_centre))[1:]
        if np.all(d < half[1:] + 0.25 * leaf.length):
            return True
    return False


def _draw_static_leaves(rng, cane, canes, bunches, reach_W) -> list[IvyLeafLayout]:
    """STATIC_LEAVES leaves of ``base`` on the canes and wires over the whole frame, half of
    them in front of the stems; one whose blade may enter the reach disc, or that would hang
    over a bunch's berries, goes behind them."""
    supports = (cane, *canes)
    leaves = []
    for _ in range(int(rng.integers(STATIC_LEAVES[0], STATIC_LEAVES[1] + 1))):
        support = supports[int(rng.integers(len(supports)))]
        points = np.asarray(support.points_W)
        j = int(rng.integers(len(points) - 1))
        p = points[j] + rng.uniform(0.0, 1.0) * (points[j + 1] - points[j])
        if abs(p[1]) > _VIEW_Y or not _VIEW_Z[0] <= p[2] <= _VIEW_Z[1]:
            p[1] = float(rng.uniform(-_VIEW_Y, _VIEW_Y))
            p[2] = float(support.z_at(p[1])) if support is cane else float(rng.uniform(*_VIEW_Z))
        length = float(rng.uniform(0.06, 0.15))
        hang = float(rng.uniform(-1.6, 1.6))
        front = rng.random() < 0.5
        x = float(rng.uniform(-0.035, -0.012)) if front else float(rng.uniform(*BACK_X))
        leaf = _draw_leaf(rng, (p[1], p[2]), x, p, length, hang, -1, static=True)
        if x < BACK_X[0] and (_in_reach(leaf, reach_W) or _over_bunch(leaf, bunches)):
            leaf = IvyLeafLayout(
                **{**leaf.__dict__, "attach_W": (float(rng.uniform(*BACK_X)), p[1], p[2])}
            )
        leaves.append(_behind_stems(leaf) if leaf.attach_W[0] >= BACK_X[0] else leaf)
    return leaves


def _place_chains(rng, chains, target_index, reach_W, config) -> tuple[list, list]:
    """The target's occluders and the leaves in reach (at most MAX_CHAIN_LEAVES, in that order)
    on chains at distinct depths CHAIN_SPACING apart about the task plane, the occluders
    nearest it, springs set; the others become leaves of ``base``: other bunches' occluders
    in front of the stems, the rest behind them."""
    kept, moved = [], []
    for leaf in chains:
        wanted = leaf.occludes == target_index or _in_reach(leaf, reach_W)
        if wanted and len(kept) < MAX_CHAIN_LEAVES:
            kept.append(leaf)
        else:
            x = float(rng.uniform(*BACK_X)) if leaf.occludes < 0 else -0.02
            leaf = IvyLeafLayout(
                **{**leaf.__dict__, "chain": False, "attach_W": (x, *leaf.attach_W[1:])}
            )
            moved.append(_behind_stems(leaf) if x >= BACK_X[0] else leaf)
    n = len(kept)
    offsets = (np.arange(n) - (n - 1) / 2) * CHAIN_SPACING
    offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]
    n_occluders = sum(leaf.occludes == target_index for leaf in kept)
    order = np.concatenate(
        [rng.permutation(n_occluders), n_occluders + rng.permutation(n - n_occluders)]
    )
    stiffness = rng.uniform(*config.leaf_stiffness, size=n)
    placed = [
        _with_springs(
            IvyLeafLayout(
                **{
                    **leaf.__dict__,
                    "attach_W": (config.task_plane_x + float(offsets[slot]), *leaf.attach_W[1:]),
                }
            ),
            float(k),
            config,
        )
        for leaf, slot, k in zip(kept, order, stiffness, strict=True)
    ]
    return placed, moved


def _draw_lights(rng: np.random.Generator) -> tuple[LightLayout, ...]:
    """A camera headlight (0.45-0.7) and a world key light from the front, above and a side
    (0.35-0.65, so the sheet's folds and the leaves' bends shade), tinted a little warm or
    cool."""
    tint = float(rng.uniform(-0.06, 0.06))
    rgb = (1.0, 1.0 - 0.3 * abs(tint), 1.0 - abs(tint)) if tint > 0 else (1.0 + tint, 1.0, 1.0)
    head = LightLayout("camera", (0.0, 0.0, 1.0), float(rng.uniform(0.45, 0.7)), vec(rgb))
    side = float(rng.choice([-1.0, 1.0]))
    d = np.array([rng.uniform(0.4, 0.8), side * rng.uniform(0.4, 0.9), -rng.uniform(0.1, 0.6)])
    key = LightLayout(
        "world", vec(d / np.linalg.norm(d)), float(rng.uniform(0.35, 0.65)), (1, 1, 1)
    )
    return head, key


def draw_mockup_layout(seed: int, config: VineSceneConfig | None = None) -> MockupLayout:
    """Draws the mock-up vine of ``seed``: every random choice of the scene is made here.

    The draws come from ``numpy.random.default_rng(seed)`` in this order: the background
    texture (`scene.draw_texture_path`), the sheet, the frame, the canes, the bunches, the
    leaves over the stems, the target's neighbours, the leaves of ``base``, their chain
    placement and springs, the lights. Uses the config's bunch, berry, stem, leaf-length,
    leaf physics and task-plane fields; its leaf counts are this module's.

    Raises:
        ValueError: a bad seed or config field (the message names it).
    """
    seed = sdf_text.check_seed(seed)
    config = checked_config(config)
    rng = np.random.default_rng(seed)
    texture = draw_texture_path(rng, seed, config)
    sheet_variant = int(rng.integers(SHEET_VARIANTS))
    post_ys, top_bar_z = _draw_frame(rng)
    cane = _draw_main_cane(rng)
    canes = _draw_back_canes(rng)
    lo, hi = config.num_bunches
    ys = _sample_bunch_ys(rng, int(rng.integers(lo, hi + 1)))
    bunches = tuple(_draw_bunch(rng, cane, y, config) for y in ys)
    target_index = nearest_to_image_centre([bunch_centre_W(b) for b in bunches])
    reach_W = _reach_centre(bunches[target_index])
    chains = _draw_occluders(rng, cane, bunches, target_index)
    chains += _draw_neighbours(rng, cane, bunches[target_index], config)
    static = _draw_static_leaves(rng, cane, canes, bunches, reach_W)
    placed, moved = _place_chains(rng, chains, target_index, reach_W, config)
    return MockupLayout(
        texture_path=texture,
        sheet_variant=sheet_variant,
        post_ys=post_ys,
        top_bar_z=top_bar_z,
        cane=cane,
        canes=canes,
        bunches=bunches,
        leaves=tuple(placed + moved + static),
        target_index=target_index,
        lights=_draw_lights(rng),
    )


# --------------------------------------------------------------------------- writing


def _leaf_name(k: int) -> str:
    return f"leaf_{k}"


def _mesh_visuals(name: str, shape: int, length: float, pose_xml: str) -> str:
    """The blade's front and back meshes (their own MTL materials), scaled by ``length``."""
    xml = ""
    for side, path in zip(("front", "back"), ivy_leaf_meshes(shape), strict=True):
        xml += (
            f'<visual name="{name}_{side}">{pose_xml}<geometry><mesh><uri>{path.as_uri()}</uri>'
            f"<scale>{sdf_text.fmt(length)} {sdf_text.fmt(length)} {sdf_text.fmt(length)}"
            "</scale></mesh></geometry></visual>"
        )
    return xml


def _static_leaf_xml(k: int, leaf: IvyLeafLayout) -> str:
    """A leaf of ``base``: stalk from its support, petiole and blade (world coordinates)."""
    name = f"ivy_{k}"
    attach = np.asarray(leaf.attach_W)
    xml = ""
    if np.linalg.norm(attach - leaf.stalk_from_W) > 1e-4:
        xml += cylinder_between(f"{name}_stalk", leaf.stalk_from_W, attach, 0.0015, BARK_RGBA)
    xml += cylinder_between(
        f"{name}_petiole", attach, _blade_origin_W(leaf), _PETIOLE_RADIUS, _PETIOLE_RGBA
    )
    rpy = RollPitchYaw(_R_B(leaf)).vector()
    return xml + _mesh_visuals(
        name, leaf.shape, leaf.length, sdf_text.pose(_blade_origin_W(leaf), rpy)
    )


def _petiole_link(name: str, leaf: IvyLeafLayout) -> str:
    """The petiole link in frame L (origin at the attachment)."""
    p = leaf.petiole_length
    i = _PETIOLE_MASS * p**2 / 12
    body = sdf_text.inertial(_PETIOLE_MASS, (0, 0, -p / 2), i, i, _PETIOLE_MASS * 1e-6)
    body += cylinder_between("petiole", (0, 0, 0), (0, 0, -p), _PETIOLE_RADIUS, _PETIOLE_RGBA)
    pose = sdf_text.pose(leaf.attach_W, (leaf.hang, 0.0, 0.0))
    return f'<link name="{name}_petiole">{pose}{body}</link>'


def _blade_link(name: str, leaf: IvyLeafLayout) -> str:
    """The blade link in frame B: inertia at the centroid, meshes and the collision box."""
    centre = _centroid_B(leaf.shape, leaf.length)
    body = sdf_text.inertial(leaf.mass, centre, *_blade_moments(leaf.shape, leaf.length, leaf.mass))
    body += _mesh_visuals(name, leaf.shape, leaf.length, sdf_text.pose((0, 0, 0)))
    width = ivy_leaf_width(leaf.shape) * leaf.length
    body += sdf_text.collision(
        "blade",
        sdf_text.pose(centre),
        sdf_text.box((_BLADE_BOX_THICKNESS, 0.8 * width, 0.95 * leaf.length)),
        leaf.friction,
    )
    pose = sdf_text.pose(_blade_origin_W(leaf), RollPitchYaw(_R_B(leaf)).vector())
    return f'<link name="{name}">{pose}{body}</link>'


def _spring_joint(name, parent, child, axis, limit, damping, reference, stiffness) -> str:
    xyz = " ".join(sdf_text.fmt(a) for a in axis)
    return (
        f'<joint name="{name}" type="revolute"><parent>{parent}</parent><child>{child}</child>'
        f'<axis><xyz expressed_in="__model__">{xyz}</xyz>'
        f"<limit><lower>{-limit}</lower><upper>{limit}</upper></limit>"
        f"<dynamics><damping>{damping:.9e}</damping><friction>0</friction>"
        f"<spring_reference>{reference:.9e}</spring_reference>"
        f"<spring_stiffness>{stiffness:.9e}</spring_stiffness></dynamics></axis></joint>"
    )


def _chain_xml(name: str, leaf: IvyLeafLayout) -> list[str]:
    """The petiole and blade links with their bend and twist joints."""
    twist_axis = _R_L(leaf.hang).multiply(np.array([0.0, 0.0, 1.0]))
    return [
        _petiole_link(name, leaf),
        _spring_joint(
            f"{name}_bend",
            "base",
            f"{name}_petiole",
            (1.0, 0.0, 0.0),
            _BEND_LIMIT,
            leaf.bend_damping,
            leaf.bend_reference,
            leaf.bend_stiffness,
        ),
        _blade_link(name, leaf),
        _spring_joint(
            f"{name}_twist",
            f"{name}_petiole",
            name,
            twist_axis,
            _TWIST_LIMIT,
            leaf.twist_damping,
            leaf.twist_reference,
            leaf.twist_stiffness,
        ),
    ]


def _frame_xml(layout: MockupLayout) -> str:
    """The sheet (or a textured board), the posts with clamps and the top bar (world)."""
    centre = (SHEET_X, 0.0, SHEET_CENTRE_Z)
    if layout.texture_path is None:
        path = sheet_mesh(layout.sheet_variant)
        xml = (
            f'<visual name="sheet">{sdf_text.pose(centre)}<geometry><mesh>'
            f"<uri>{path.as_uri()}</uri></mesh></geometry></visual>"
        )
    else:
        uri = Path(layout.texture_path).as_uri()
        xml = sdf_text.visual(
            "board", sdf_text.pose(centre), sdf_text.box((0.01, *BOARD_SIZE_YZ)), (1, 1, 1, 1), uri
        )
    for i, y in enumerate(layout.post_ys):
        xml += sdf_text.visual(
            f"post_{i}",
            sdf_text.pose((POST_X, y, 0.85)),
            sdf_text.box((0.03, 0.03, 0.8)),
            _POST_RGBA,
        )
        for j, z in enumerate((layout.top_bar_z, 0.84)):
            xml += sdf_text.visual(
                f"clamp_{i}_{j}",
                sdf_text.pose((POST_X - 0.01, y, z)),
                sdf_text.box((0.03, 0.05, 0.04)),
                _CLAMP_RGBA,
            )
    span = abs(layout.post_ys[0] - layout.post_ys[1]) + 0.06
    xml += sdf_text.visual(
        "top_bar",
        sdf_text.pose((POST_X - 0.005, sum(layout.post_ys) / 2, layout.top_bar_z)),
        sdf_text.box((0.02, span, 0.02)),
        _POST_RGBA,
    )
    return xml


def _canes_xml(canes: tuple[CaneLayout, ...]) -> str:
    xml = ""
    for c, cane in enumerate(canes):
        for i in range(len(cane.points_W) - 1):
            p0, p1 = cane.points_W[i], cane.points_W[i + 1]
            xml += cylinder_between(f"cane_{c}_{i}", p0, p1, cane.radius, cane.rgba)
    return xml


def write_mockup_sdf(layout: MockupLayout) -> str:
    """The SDFormat 1.9 text of ``layout``: one model ``vine``, coordinates in world.

    Links: ``base`` (sheet, frame, canes, leaves out of reach), then ``stem_<i>`` and
    ``bunch_<i>`` with their welds, then ``leaf_<k>_petiole`` and ``leaf_<k>`` with their
    joints for each leaf on a chain; all in the collision filter group ``vine``.
    """
    base = _frame_xml(layout) + _canes_xml((layout.cane, *layout.canes))
    links, names = [], ["base"]
    for i, bunch in enumerate(layout.bunches):
        stem_name, bunch_name = f"stem_{i}", f"bunch_{i}"
        links += [stem_link(stem_name, bunch), weld("base", stem_name)]
        links += [bunch_link(bunch_name, bunch), weld(stem_name, bunch_name)]
        names += [stem_name, bunch_name]
    chains = [leaf for leaf in layout.leaves if leaf.chain]
    for k, leaf in enumerate(chains):
        name = _leaf_name(k)
        links += _chain_xml(name, leaf)
        names += [f"{name}_petiole", name]
        if np.linalg.norm(np.asarray(leaf.attach_W) - leaf.stalk_from_W) > 1e-4:
            base += cylinder_between(
                f"{name}_stalk", leaf.stalk_from_W, leaf.attach_W, 0.0015, BARK_RGBA
            )
    statics = [leaf for leaf in layout.leaves if not leaf.chain]
    for k, leaf in enumerate(statics):
        base += _static_leaf_xml(k, leaf)
    base_inertial = sdf_text.inertial(5.0, (SHEET_X, 0.0, SHEET_CENTRE_Z), 0.5, 0.5, 0.5)
    return (
        '<?xml version="1.0"?>\n<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n'
        f'<model name="{MODEL_NAME}">\n'
        f'<link name="base">{base_inertial}{base}</link>\n'
        + "\n".join(links)
        + "\n"
        + collision_filter_group(names)
        + "\n</model>\n</sdf>\n"
    )


# --------------------------------------------------------------------------- the scene


def _leaf(k: int, leaf: IvyLeafLayout) -> Leaf:
    name = _leaf_name(k)
    return Leaf(
        body_name=name,
        joint_name=f"{name}_bend",
        hinge_W=np.array(leaf.attach_W),
        length=leaf.length + leaf.petiole_length,
        width=ivy_leaf_width(leaf.shape) * leaf.length,
        rest_tilt=leaf.hang,
        mass=leaf.mass + _PETIOLE_MASS,
        stiffness=leaf.bend_stiffness,
        damping=leaf.bend_damping,
        spring_reference=leaf.bend_reference,
        blade_centre_W=blade_centre_W(leaf),
        occludes=leaf.occludes,
        body_names=(f"{name}_petiole", name),
        joint_names=(f"{name}_bend", f"{name}_twist"),
    )


def make_mockup_scene(seed: int, config: VineSceneConfig | None = None) -> VineScene:
    """Generates a mock-up vine scene: `draw_mockup_layout`, then `write_mockup_sdf`.

    Returns:
        The scene; its ``leaves`` are the leaves on chains (the ones the tool can move),
        ``branch_points_W`` the bunches' cane, ``lights`` the renderer's lights.

    Raises:
        ValueError: a bad seed or config field (the message names it).
    """
    seed = sdf_text.check_seed(seed)
    config = checked_config(config)
    layout = draw_mockup_layout(seed, config)
    chains = [leaf for leaf in layout.leaves if leaf.chain]
    return VineScene(
        seed=seed,
        config=config,
        sdf=write_mockup_sdf(layout),
        model_name=MODEL_NAME,
        task_plane_point_W=np.array([config.task_plane_x, 0.0, 1.0]),
        task_plane_normal_W=np.array([-1.0, 0.0, 0.0]),
        stems=[stem_record(i, bunch) for i, bunch in enumerate(layout.bunches)],
        leaves=[_leaf(k, leaf) for k, leaf in enumerate(chains)],
        target_index=layout.target_index,
        background=config.background,
        texture_path=layout.texture_path,
        branch_points_W=np.array(layout.cane.points_W),
        lights=tuple(light.parameter() for light in layout.lights),
    )
