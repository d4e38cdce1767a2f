"""The mock-up vine's layout: its constants, the frozen dataclasses `draw_mockup_layout` fills
and the rest geometry and springs of a leaf (`rgb2dmp.diagrams.unveil.ivy_scene` describes the
scene; world W, z up, metres)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import LightParameter, Rgba
from pydrake.math import RotationMatrix

from rgb2dmp.diagrams.unveil.ivy_meshes import (
    ivy_leaf_area,
    ivy_leaf_centroid,
    ivy_leaf_width,
)
from rgb2dmp.diagrams.unveil.vine_config import (
    VineSceneConfig,
)
from rgb2dmp.diagrams.unveil.vine_parts import (
    GRAVITY,
    RGBA,
    BunchLayout,
    Vec3,
)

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
REACH_LIFT = 0.06
MAX_CHAIN_LEAVES = 12
"""At most this many leaves on petiole chains (the rest of the reach disc's leaves go behind)."""
CHAIN_SPACING = 0.001
"""Depth step (m) between the chain leaves' planes (they do not collide with each other)."""
STATIC_LEAVES = (40, 60)
"""(min, max) leaves of ``base``, visual only, over the whole frame."""
VIEW_Y = 0.40
"""Half width (m) of the band, about y = 0, that leaves are spread over (the view is +-0.36)."""
VIEW_Z = (0.70, 1.30)
POST_RGBA = (0.50, 0.52, 0.55, 1.0)
CLAMP_RGBA = (0.08, 0.08, 0.09, 1.0)
WIRE_RGBA = (0.55, 0.56, 0.58, 1.0)
PETIOLE_RGBA = (0.30, 0.36, 0.14, 1.0)
PETIOLE_MASS = 0.0003
PETIOLE_RADIUS = 0.0015
BLADE_BOX_THICKNESS = 0.024
BEND_LIMIT = 1.4
TWIST_LIMIT = 0.35
TWIST_STIFFNESS_RATIO = 4.0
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


def petiole_rotation(hang: float) -> RotationMatrix:
    return RotationMatrix.MakeXRotation(hang)


def blade_rotation(leaf: IvyLeafLayout) -> RotationMatrix:
    """Blade frame's orientation in world."""
    R = petiole_rotation(leaf.hang).multiply(RotationMatrix.MakeZRotation(leaf.twist))
    return R.multiply(RotationMatrix.MakeYRotation(leaf.pitch))


def blade_origin_W(leaf: IvyLeafLayout) -> np.ndarray:
    return np.asarray(leaf.attach_W) + petiole_rotation(leaf.hang).multiply(
        np.array([0.0, 0.0, -leaf.petiole_length])
    )


def centroid_B(shape: int, length: float) -> np.ndarray:
    cy, cz = ivy_leaf_centroid(shape)
    return np.array([0.0, cy * length, cz * length])


def blade_centre_W(leaf: IvyLeafLayout) -> np.ndarray:
    """The blade's centroid at rest (m, world)."""
    return blade_origin_W(leaf) + blade_rotation(leaf).multiply(centroid_B(leaf.shape, leaf.length))


def blade_moments(shape: int, length: float, mass: float) -> tuple[float, float, float]:
    """Principal moments (kg m^2) of the blade about its centroid along B's axes: a plate in
    B's y-z plane, its width and length from the outline, 3 mm effective thickness."""
    width, thick = ivy_leaf_width(shape) * length, 0.003
    return (
        mass * (width**2 + length**2) / 12,
        mass * (length**2 + thick**2) / 12,
        mass * (width**2 + thick**2) / 12,
    )


def gravity_torque(axis_W, point_W, masses_and_centres) -> float:
    """Gravity's torque (N m) about the axis through ``point_W`` of point masses."""
    g = np.array([0.0, 0.0, -GRAVITY])
    total = np.zeros(3)
    for mass, centre in masses_and_centres:
        total += np.cross(np.asarray(centre) - point_W, mass * g)
    return float(np.asarray(axis_W) @ total)


def with_springs(leaf: IvyLeafLayout, stiffness: float, config: VineSceneConfig):
    """The chain leaf with its mass, springs balancing gravity at rest, and damping."""
    mass = config.leaf_areal_density * ivy_leaf_area(leaf.shape) * leaf.length**2
    attach = np.asarray(leaf.attach_W)
    R_L = petiole_rotation(leaf.hang)
    petiole_centre = attach + R_L.multiply(np.array([0.0, 0.0, -leaf.petiole_length / 2]))
    end = blade_origin_W(leaf)
    leaf_draft = dataclasses.replace(leaf, pitch=0.0)
    centre = blade_centre_W(leaf_draft)
    bend_axis = np.array([1.0, 0.0, 0.0])
    twist_axis = R_L.multiply(np.array([0.0, 0.0, 1.0]))
    tau_bend = gravity_torque(bend_axis, attach, [(PETIOLE_MASS, petiole_centre), (mass, centre)])
    tau_twist = gravity_torque(twist_axis, end, [(mass, centre)])
    twist_k = TWIST_STIFFNESS_RATIO * stiffness
    moments = blade_moments(leaf.shape, leaf.length, mass)
    r_bend = np.linalg.norm(np.cross(bend_axis, centre - attach))
    i_bend = moments[0] + mass * r_bend**2 + PETIOLE_MASS * leaf.petiole_length**2 / 3
    r_twist = np.linalg.norm(np.cross(twist_axis, centre - end))
    i_twist = moments[2] + mass * r_twist**2
    ratio = config.leaf_damping_ratio
    return dataclasses.replace(
        leaf_draft,
        mass=float(mass),
        bend_stiffness=float(stiffness),
        twist_stiffness=float(twist_k),
        bend_damping=float(2.0 * ratio * math.sqrt(stiffness * i_bend)),
        twist_damping=float(2.0 * ratio * math.sqrt(twist_k * i_twist)),
        bend_reference=-tau_bend / stiffness,
        twist_reference=-tau_twist / twist_k,
        friction=config.leaf_friction,
    )
