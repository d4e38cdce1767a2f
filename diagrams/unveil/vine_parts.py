"""SDF parts both vine generators share: cylinders, stems, grape bunches and their berries.

Frames and units as in `rgb2dmp.diagrams.unveil.scene` (world W, z up, metres). Every function
here draws only from the generator it is given and writes text only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix

from rgb2dmp.diagrams.station import sdf_text

__all__ = [
    "BARK_RGBA",
    "DEFAULT_CAMERA_POSITION_W",
    "DEFAULT_FOCAL_PX",
    "GRAVITY",
    "STEM_RGBA",
    "BunchLayout",
    "berries",
    "bunch_box",
    "bunch_centre_W",
    "bunch_link",
    "collision_filter_group",
    "cylinder_between",
    "nearest_to_image_centre",
    "rpy_z_along",
    "stem_link",
    "vec",
    "weld",
]

GRAVITY = 9.81
DEFAULT_CAMERA_POSITION_W = np.array([-0.68, 0.0, 1.0])
DEFAULT_FOCAL_PX = 615.0
"""The default camera's focal length (px) for 640 x 480 images."""
BARK_RGBA = (0.40, 0.28, 0.16, 1.0)
STEM_RGBA = (0.45, 0.50, 0.20, 1.0)

Vec3 = tuple[float, float, float]
RGBA = tuple[float, float, float, float]


def rpy_z_along(direction: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw of a frame whose z axis is ``direction`` (a cylinder's axis)."""
    R = RotationMatrix.MakeFromOneVector(np.asarray(direction, float), 2)
    return RollPitchYaw(R).vector()


def cylinder_between(name: str, p0, p1, radius: float, rgba) -> str:
    """A cylinder visual from point ``p0`` to ``p1`` (m, in the link frame)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    length = float(np.linalg.norm(d))
    return sdf_text.visual(
        name,
        sdf_text.pose((p0 + p1) / 2, rpy_z_along(d / length)),
        sdf_text.cylinder(radius, length),
        rgba,
    )


def vec(p) -> tuple[float, ...]:
    """The entries of ``p`` as a tuple of floats."""
    return tuple(float(v) for v in p)


def berries(rng, length: float, width: float, r_mean: float, r_spread: float):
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


def draw_bunch_berries(rng, config) -> tuple[float, float, np.ndarray, np.ndarray]:
    """A bunch's length and width (m) from the config's ranges and its berries (`berries`):
    (length, width, centres (n, 3) in the bunch frame, radii (n,))."""
    length = float(rng.uniform(*config.bunch_length))
    width = float(rng.uniform(*config.bunch_width))
    r_lo, r_hi = config.berry_radius
    centres, radii = berries(rng, length, width, (r_lo + r_hi) / 2, (r_hi - r_lo) / 2)
    return length, width, centres, radii


def bunch_layout(top, bottom, stem_length, stem_radius, length, centres, radii, rgba):
    """The `BunchLayout` of a stem from ``top`` to ``bottom`` (m, world) and its berries."""
    return BunchLayout(
        stem_top_W=vec(top),
        stem_bottom_W=vec(bottom),
        stem_length=stem_length,
        stem_radius=stem_radius,
        length=length,
        berry_centres_B=tuple(vec(c) for c in centres),
        berry_radii=vec(radii),
        berry_rgba=tuple(rgba),
    )


def bunch_box(bunch: BunchLayout) -> tuple[np.ndarray, np.ndarray]:
    """(centre, half extents) of the berries' bounding box (m, bunch frame B)."""
    centres, radii = np.asarray(bunch.berry_centres_B), np.asarray(bunch.berry_radii)
    lo = (centres - radii[:, None]).min(axis=0)
    hi = (centres + radii[:, None]).max(axis=0)
    return (lo + hi) / 2, (hi - lo) / 2


def bunch_centre_W(bunch: BunchLayout) -> np.ndarray:
    """Centre of the bunch's bounding box (m, world)."""
    return np.asarray(bunch.stem_bottom_W) + bunch_box(bunch)[0]


def weld(parent: str, child: str) -> str:
    return (
        f'<joint name="{child}_weld" type="fixed"><parent>{parent}</parent>'
        f"<child>{child}</child></joint>"
    )


def stem_link(name: str, bunch: BunchLayout) -> str:
    """The stem's link: frame at the stem's midpoint with the world's axes, 1000 kg/m^3."""
    top, bottom = np.asarray(bunch.stem_top_W), np.asarray(bunch.stem_bottom_W)
    mid = (top + bottom) / 2
    r, length = bunch.stem_radius, bunch.stem_length
    xml = cylinder_between("stem", top - mid, bottom - mid, r, STEM_RGBA)
    xml += sdf_text.collision(
        "stem",
        sdf_text.pose((0, 0, 0), rpy_z_along(bottom - top)),
        sdf_text.cylinder(r, length),
        0.5,
    )
    mass = 1000.0 * math.pi * r**2 * length
    ic = mass * length**2 / 12
    return (
        f'<link name="{name}">{sdf_text.pose(mid)}'
        f"{sdf_text.inertial(mass, (0, 0, 0), ic, ic, ic)}{xml}</link>"
    )


def bunch_link(name: str, bunch: BunchLayout) -> str:
    """The bunch's link in frame B: berries, rachis, an ellipsoid collision around the berries
    and the inertia of that ellipsoid with the berries' mass (1050 kg/m^3)."""
    xml = ""
    berries = zip(bunch.berry_centres_B, bunch.berry_radii, bunch.berry_rgba, strict=True)
    for j, (c, r, rgba) in enumerate(berries):
        xml += sdf_text.visual(f"berry_{j}", sdf_text.pose(c), sdf_text.sphere(r), rgba)
    rachis_end = np.array([0.0, 0.0, -0.8 * bunch.length])
    xml += cylinder_between("rachis", (0, 0, 0.002), rachis_end, 0.0025, STEM_RGBA)
    centre, half = bunch_box(bunch)
    xml += sdf_text.collision("bunch", sdf_text.pose(centre), sdf_text.ellipsoid(*half), 0.5)
    mass = float(np.sum(1050.0 * 4 / 3 * math.pi * np.asarray(bunch.berry_radii) ** 3))
    a2, b2, c2 = half**2
    inertial = sdf_text.inertial(
        mass, centre, mass * (b2 + c2) / 5, mass * (a2 + c2) / 5, mass * (a2 + b2) / 5
    )
    return f'<link name="{name}">{sdf_text.pose(bunch.stem_bottom_W)}{inertial}{xml}</link>'


def collision_filter_group(names: list[str]) -> str:
    """The group ``vine`` of ``names`` that ignores itself."""
    members = "".join(f"<drake:member>{n}</drake:member>" for n in names)
    return (
        f'<drake:collision_filter_group name="vine">{members}'
        "<drake:ignored_collision_filter_group>vine</drake:ignored_collision_filter_group>"
        "</drake:collision_filter_group>"
    )


def nearest_to_image_centre(points_W: list[np.ndarray]) -> int:
    """Index of the point whose pinhole projection from the default camera is nearest the
    image centre (camera at DEFAULT_CAMERA_POSITION_W looking +x, image x = world -y)."""
    best, best_d = 0, math.inf
    for i, p in enumerate(points_W):
        depth = p[0] - DEFAULT_CAMERA_POSITION_W[0]
        u = DEFAULT_FOCAL_PX * -(p[1] - DEFAULT_CAMERA_POSITION_W[1]) / depth
        v = DEFAULT_FOCAL_PX * -(p[2] - DEFAULT_CAMERA_POSITION_W[2]) / depth
        d = math.hypot(u, v)
        if d < best_d:
            best, best_d = i, d
    return best


@dataclass(frozen=True)
class BunchLayout:
    """One stem hanging from the branch and the bunch of berries at its lower end.

    The bunch frame B has the world's axes and its origin at ``stem_bottom_W``.

    Attributes:
        stem_top_W: Stem top, on the branch (m, world).
        stem_bottom_W: Stem bottom, the bunch top (m, world).
        stem_length: Distance from top to bottom as drawn (m).
        stem_radius: Stem radius (m).
        length: Bunch length below B's origin (m); the rachis runs 0.8 of it.
        berry_centres_B: Berry centres (m, frame B; z < 0).
        berry_radii: Berry radii (m), one per centre.
        berry_rgba: Berry colours, one per centre.
    """

    stem_top_W: Vec3
    stem_bottom_W: Vec3
    stem_length: float
    stem_radius: float
    length: float
    berry_centres_B: tuple[Vec3, ...]
    berry_radii: tuple[float, ...]
    berry_rgba: tuple[RGBA, ...]
