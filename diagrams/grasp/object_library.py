"""The everyday-object library of the dense clutter: the shape families' models and files.

`family_model` builds a shape family's (`shape_families.ShapeFamily`) model at scale 1 in its
body frame O (bottom-face centre, z up; lengths in m): its visuals (library meshes and
primitives, each with its texture and the palette that tints it), its collision pieces
(primitives, or convex meshes for `<drake:declare_convex/>`), its footprint (convex polygons
in the table plane), height, mass properties per kilogram and its kind's sizes. A scene scales
a family uniformly (`everyday_shapes.EverydayShape`).

The meshes (OBJ with texture coordinates and normals, no material library: the SDF names the
texture and its tint) and textures (PNG) are committed under ``models/everyday/``;
``python -m rgb2dmp.diagrams.grasp.object_library`` regenerates them byte for byte.

Generators (parameters in m unless stated):

- ``mug``: a glazed mug, hollow, the wall 4.5 mm thick; ``radius_bottom``, ``radius_top``,
  ``height``; a handle tube (13 x 9 mm) on +x reaching ``reach`` beyond the wall between
  ``span`` (fractions of the height), ``squareness`` in (0, 1] (1 round, lower squarer).
  Collisions: the body (a cylinder, or a convex frustum where it tapers) and four boxes along
  the handle.
- ``can``: a drink or food can, ``radius``, ``height``: a metal shell and a printed label band.
  Collision: a cylinder.
- ``bottle``: ``radius``, ``height``, ``shoulder`` (where the dome starts, a fraction of the
  height), ``neck_radius``, ``neck_height``, ``cap_height``: a tinted body, a label band and a
  cap. Collisions: a cylinder, the convex shoulder dome, a cylinder for neck and cap.
- ``box``: printed cardboard of ``size`` (x, y, z). Collision: a box.
- ``ball``: a sphere of ``radius``, ``style`` "tennis" or "toy". Collision: a sphere.
- ``fruit``: ``fruit`` ("orange", "mandarin", "apple", "lemon") of semi-axes ``axes`` (x, y,
  z; a lemon lies with its tips along x). Collision: an ellipsoid.
- ``block``: a painted wooden block of ``size``. Collision: a box.
- ``book``: lying flat, ``size`` (x, y, thickness): cover boards and a page block.
  Collision: a box.
- ``irregular``: the convex hull of seeded points over a flat bottom, ``half_size`` (x, y),
  ``height``. Collision: the convex mesh itself.
"""

from __future__ import annotations

import argparse
import functools
import os
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rgb2dmp.diagrams.grasp import object_textures as tex
from rgb2dmp.diagrams.grasp.object_meshes import (
    TriangleMesh,
    box_mesh,
    circle_polygon,
    convex_hull,
    convex_polygon,
    deformed_sphere,
    hull_mesh,
    lathe,
    mass_properties,
    obj_text,
    rectangle_polygon,
    tube,
)
from rgb2dmp.diagrams.grasp.shape_families import FAMILIES, ShapeFamily, family
from rgb2dmp.models import MODELS_DIR
from rgb2dmp.system.atomic_files import write_atomic
from rgb2dmp.system.errors import InputError

__all__ = [
    "EVERYDAY_DIR",
    "CollisionPart",
    "FamilyModel",
    "VisualPart",
    "family_model",
    "library_files",
    "main",
    "write_object_library",
]

EVERYDAY_DIR = MODELS_DIR / "everyday"
"""Folder of the committed library."""


@dataclass(frozen=True)
class _Part:
    """What a visual and a collision piece share: a name in the SDF, a geometry, the
    primitive's sizes, a pose (xyz m, rpy rad) in O at scale 1 and the library OBJ's stem."""

    name: str
    geometry: str
    size: tuple = ()
    xyz: tuple = (0.0, 0.0, 0.0)
    rpy: tuple = (0.0, 0.0, 0.0)
    mesh: str | None = None


@dataclass(frozen=True)
class VisualPart(_Part):
    """One visual of a family at scale 1, frame O.

    Attributes:
        name: The visual's name in the SDF.
        geometry: "mesh" (the library's ``<mesh>.obj``) or a primitive: "box", "cylinder".
        size: The primitive's sizes: box (x, y, z), cylinder (radius, length); () for "mesh".
        xyz, rpy: Its pose in O (m, rad).
        mesh: The OBJ's file stem (geometry "mesh").
        texture: The textures' file stem (files ``<texture>_<k>.png``, k < ``textures``);
            None for none.
        textures: How many textures it has to draw from.
        palette: What tints it (`everyday_shapes.PALETTES`): "print" for a texture shown as
            drawn, any other name for a colour drawn from that palette.
    """

    texture: str | None = None
    textures: int = 0
    palette: str = "print"


@dataclass(frozen=True)
class CollisionPart(_Part):
    """One collision piece of a family at scale 1, frame O.

    Attributes:
        name: The collision's name in the SDF.
        geometry: "box" (x, y, z), "cylinder" (radius, length), "sphere" (radius,),
            "ellipsoid" (a, b, c) or "convex" (the library's ``<mesh>.obj`` as its hull).
        size: The primitive's sizes; () for "convex".
        xyz, rpy: Its pose in O (m, rad).
        mesh: The OBJ's file stem ("convex").
    """


@dataclass(frozen=True)
class FamilyModel:
    """A family's model at scale 1 (see the module docstring).

    Attributes:
        visuals, collisions: Its parts.
        footprint: Convex polygons (k, 2) in O's (x, y) whose union contains the object's
            shadow on the table (m).
        height: Its height above its bottom (m).
        volume: The volume of its collision pieces (m^3), added.
        com: Centre of mass in O (m), shape (3,).
        inertia_per_kg: Rotational inertia about the centre of mass, axes of O, per kg of mass
            (m^2), shape (3, 3); the collision pieces' solid at uniform density.
        dims: Its kind's sizes (m): "radius" and "height" (mug, can, bottle; a mug's
            "radius_bottom", "radius_top" and "handle_reach" too), "size" (box, block, book,
            irregular), "radius" (the largest semi-axis) and "semi_axes" (ball).
    """

    visuals: tuple[VisualPart, ...]
    collisions: tuple[CollisionPart, ...]
    footprint: tuple[np.ndarray, ...]
    height: float
    volume: float
    com: np.ndarray
    inertia_per_kg: np.ndarray
    dims: dict


@dataclass(frozen=True)
class _Build:
    """A family's model and what its library files are made of: meshes by file stem and, by
    texture stem, a function of a variant's seeded stream giving its image."""

    model: FamilyModel
    meshes: dict
    textures: dict


_LABEL_GAP = 0.0003
"""A label band's radius beyond the surface it is printed on (m)."""


def _texture_rng(stem: str, variant: int) -> np.random.Generator:
    return np.random.default_rng([0x45564459, zlib.crc32(stem.encode()), variant])


def _band(radius: float, z0: float, z1: float) -> TriangleMesh:
    """An open band around z at `radius` from z0 to z1 (a label), u around, v up."""
    return lathe([(radius, z0), (radius, z1)], 32, v=np.array([0.0, 1.0]))


def _mug(f: ShapeFamily) -> _Build:
    rb, rt, h = f.param("radius_bottom"), f.param("radius_top"), f.param("height")
    reach, (s0, s1), square = f.param("reach"), f.param("span"), f.param("squareness")
    wall, floor = 0.0045, 0.008

    def r_at(z):
        return rb + (rt - rb) * np.asarray(z) / h

    inner = lambda z: r_at(z) - wall  # noqa: E731
    profile = [
        (0.0, 0.0), (rb - 0.003, 0.0), (rb, 0.003), (r_at(h - 0.002), h - 0.002),
        (rt - wall / 2, h), (inner(h - 0.002), h - 0.002), (inner(floor + 0.003), floor + 0.003),
        (inner(floor) - 0.003, floor), (0.0, floor),
    ]  # fmt: skip
    v = np.array([0.0, 0.25, 0.27, 0.55, 0.58, 0.61, 0.95, 0.98, 1.0])
    body = lathe(profile, 32, v=v, corners=(1, 7))
    t = np.linspace(0.0, 1.0, 25)
    z = h * (s0 + (s1 - s0) * (1 - np.cos(np.pi * t)) / 2)
    x = r_at(z) - 0.003 + (reach + 0.003) * np.sin(np.pi * t) ** square
    half_y, half_n = 0.0065, 0.0045
    handle = tube(np.stack([x, z], 1), half_y, half_n)
    stem = f.name
    visuals = (
        VisualPart("body", "mesh", mesh=f"{stem}_body", texture=f"{stem}_glaze", textures=3,
                   palette="glaze"),
        VisualPart("handle", "mesh", mesh=f"{stem}_handle", texture=f"{stem}_glaze", textures=3,
                   palette="glaze"),
    )  # fmt: skip
    meshes = {f"{stem}_body": body, f"{stem}_handle": handle}
    if rb == rt:
        collisions = [CollisionPart("body", "cylinder", (rb, h), (0.0, 0.0, h / 2))]
    else:
        hull = lathe([(0.0, 0.0), (rb, 0.0), (rt, h), (0.0, h)], 16, corners=(1, 2))
        meshes[f"{stem}_hull"] = hull
        collisions = [CollisionPart("body", "convex", mesh=f"{stem}_hull")]
    knots = [0, 6, 12, 18, 24]
    outer = float(handle.vertices[:, 0].max())
    for k, (i, j) in enumerate(zip(knots[:-1], knots[1:], strict=True)):
        (xa, za), (xb, zb) = (x[i], z[i]), (x[j], z[j])
        length = float(np.hypot(xb - xa, zb - za)) + half_n  # overlapping the next piece
        pitch = float(np.arctan2(-(zb - za), xb - xa))
        centre = ((xa + xb) / 2, 0.0, (za + zb) / 2)
        collisions.append(
            CollisionPart(f"handle_{k}", "box", (length, 2 * half_y, 2 * half_n), centre,
                          (0.0, pitch, 0.0))
        )  # fmt: skip
        spread = length / 2 * abs(np.cos(pitch)) + half_n * abs(np.sin(pitch))
        outer = max(outer, centre[0] + spread)
    footprint = (
        circle_polygon(max(rb, rt)),
        rectangle_polygon(min(rb, rt) - 0.003, outer, -half_y, half_y),
    )
    dims = {"radius": max(rb, rt), "radius_bottom": rb, "radius_top": rt, "height": h,
            "handle_reach": reach}  # fmt: skip
    textures = {f"{stem}_glaze": lambda rng, k: tex.glaze_texture(rng, k, 0.58)}
    return _assemble(visuals, collisions, footprint, h, dims, meshes, textures)


def _can(f: ShapeFamily) -> _Build:
    r, h = f.param("radius"), f.param("height")
    profile = [
        (0.0, 0.005), (0.7 * r, 0.0), (r - 0.003, 0.0), (r, 0.006), (r, h - 0.011),
        (r - 0.0045, h - 0.003), (r - 0.0045, h), (r - 0.006, h), (r - 0.006, h - 0.003),
        (0.0, h - 0.003),
    ]  # fmt: skip
    stem = f.name
    meshes = {
        f"{stem}_shell": lathe(profile, 32, corners=(2, 4, 6, 7, 8)),
        f"{stem}_label": _band(r + _LABEL_GAP, 0.008, h - 0.013),
    }
    visuals = (
        VisualPart("shell", "mesh", mesh=f"{stem}_shell", palette="metal"),
        VisualPart("label", "mesh", mesh=f"{stem}_label", texture=f"{stem}_label", textures=3),
    )
    collisions = [CollisionPart("body", "cylinder", (r, h), (0.0, 0.0, h / 2))]
    textures = {f"{stem}_label": lambda rng, k: tex.label_texture(rng, (96, 256))}
    dims = {"radius": r, "height": h}
    return _assemble(visuals, collisions, (circle_polygon(r),), h, dims, meshes, textures)


def _bottle(f: ShapeFamily) -> _Build:
    r, h, rn = f.param("radius"), f.param("height"), f.param("neck_radius")
    cap_h, neck_h = f.param("cap_height"), f.param("neck_height")
    zs, zn = f.param("shoulder") * h, h - cap_h - neck_h
    tau = np.linspace(0.0, 1.0, 9)
    dome = [(rn + (r - rn) * np.cos(np.pi / 2 * s), zs + (zn - zs) * s) for s in tau]
    profile = [(0.0, 0.004), (0.8 * r, 0.0), (r - 0.003, 0.0), (r, 0.004), *dome,
               (rn, h - cap_h), (0.0, h - cap_h)]  # fmt: skip
    stem = f.name
    cap_r = rn + 0.0015
    meshes = {
        f"{stem}_body": lathe(profile, 32, corners=(2, len(profile) - 2)),
        f"{stem}_label": _band(r + _LABEL_GAP, 0.25 * zs, 0.92 * zs),
        f"{stem}_shoulder": lathe([(0.0, zs), *dome, (0.0, zn)], 12, corners=(1, len(dome))),
    }
    visuals = (
        VisualPart("body", "mesh", mesh=f"{stem}_body", texture=f"{stem}_plastic", textures=1,
                   palette="bottle"),
        VisualPart("label", "mesh", mesh=f"{stem}_label", texture=f"{stem}_label", textures=2),
        VisualPart("cap", "cylinder", (cap_r, cap_h), (0.0, 0.0, h - cap_h / 2), palette="cap"),
    )  # fmt: skip
    collisions = [
        CollisionPart("body", "cylinder", (r, zs), (0.0, 0.0, zs / 2)),
        CollisionPart("shoulder", "convex", mesh=f"{stem}_shoulder"),
        CollisionPart("neck", "cylinder", (cap_r, h - zn), (0.0, 0.0, (h + zn) / 2)),
    ]
    textures = {
        f"{stem}_plastic": lambda rng, k: tex.plastic_texture(rng),
        f"{stem}_label": lambda rng, k: tex.label_texture(rng, (80, 256)),
    }
    dims = {"radius": r, "height": h}
    return _assemble(visuals, collisions, (circle_polygon(r),), h, dims, meshes, textures)


_BOX_PX_PER_M = 700.0
"""Texture pixels per metre of a printed box."""


def _box(f: ShapeFamily) -> _Build:
    size = f.param("size")
    stem = f.name
    meshes = {f"{stem}_box": box_mesh(size, tex.box_regions(size, _BOX_PX_PER_M))}
    visuals = (VisualPart("body", "mesh", mesh=f"{stem}_box", texture=f"{stem}_print", textures=2),)
    collisions = [CollisionPart("body", "box", size, (0.0, 0.0, size[2] / 2))]
    a, b = size[0] / 2, size[1] / 2
    textures = {f"{stem}_print": lambda rng, k: tex.box_print(rng, size, _BOX_PX_PER_M)}
    return _assemble(visuals, collisions, (rectangle_polygon(-a, a, -b, b),), size[2],
                     {"size": tuple(size)}, meshes, textures)  # fmt: skip


def _ellipsoid_radius(axes):
    a, b, c = axes

    def radius(theta, phi):
        d = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), -np.cos(theta)])
        return 1.0 / np.sqrt((d[0] / a) ** 2 + (d[1] / b) ** 2 + (d[2] / c) ** 2)

    return radius


def _round(f: ShapeFamily, radius_of, axes, texture, extra_visuals=()) -> _Build:
    """A ball or fruit: a deformed sphere (`radius_of`) about (0, 0, c) over the collision
    ellipsoid of semi-axes `axes` (a, b, c)."""
    a, b, c = axes
    sphere = deformed_sphere(radius_of, 14, 28)
    shift = np.array([0.0, 0.0, c])
    mesh = TriangleMesh(sphere.vertices + shift, sphere.normals, sphere.uv, sphere.triangles)
    stem = f.name
    visuals = (
        VisualPart("body", "mesh", mesh=f"{stem}_skin", texture=f"{stem}_skin", textures=1),
        *extra_visuals,
    )
    if a == b == c:
        collision = CollisionPart("body", "sphere", (a,), tuple(shift))
    else:
        collision = CollisionPart("body", "ellipsoid", tuple(axes), tuple(shift))
    dims = {"radius": max(axes), "semi_axes": tuple(axes)}
    rim = circle_polygon(1.0, sides=48) * [a, b]  # contains the collision's outline
    footprint = (convex_polygon(np.vstack([mesh.vertices[:, :2], rim])),)
    return _assemble(visuals, [collision], footprint, 2 * c, dims, {f"{stem}_skin": mesh},
                     {f"{stem}_skin": texture})  # fmt: skip


def _ball(f: ShapeFamily) -> _Build:
    r, style = f.param("radius"), f.param("style")
    texture = (
        (lambda rng, k: tex.felt_texture(rng))
        if style == "tennis"
        else (lambda rng, k: tex.toy_ball_texture(rng))
    )
    return _round(f, _ellipsoid_radius((r, r, r)), (r, r, r), texture)


_LEMON_TIP = 0.13
"""How far a lemon's tips stand out of its ellipsoid, a fraction of its long semi-axis."""


def _fruit(f: ShapeFamily) -> _Build:
    fruit, axes = f.param("fruit"), tuple(f.param("axes"))
    ellipsoid = _ellipsoid_radius(axes)
    extra = ()
    if fruit == "apple":

        def radius_of(theta, phi):
            dimples = 0.16 * np.exp(-(theta**2) / 0.08) + 0.22 * np.exp(
                -((np.pi - theta) ** 2) / 0.1
            )
            return (
                ellipsoid(theta, phi)
                * (1 - dimples)
                * (1 + 0.015 * np.cos(5 * phi) * np.sin(theta))
            )

        top = 2 * axes[2] * (1 - 0.22)
        extra = (VisualPart("stem", "cylinder", (0.0018, 0.014), (0.0015, 0.0, top + 0.004),
                            (0.0, 0.25, 0.0), palette="stem"),)  # fmt: skip
    elif fruit == "lemon":

        def radius_of(theta, phi):
            along = np.abs(np.sin(theta) * np.cos(phi))  # |cos| of the angle to the x axis
            return ellipsoid(theta, phi) * (1 + _LEMON_TIP * np.exp(-(1 - along) / 0.012))

        # The collision ellipsoid reaches half way out along the tips.
        axes = (axes[0] * (1 + _LEMON_TIP / 2), axes[1], axes[2])
    else:
        radius_of = ellipsoid
    return _round(f, radius_of, axes, lambda rng, k: tex.peel_texture(rng, fruit), extra)


def _block(f: ShapeFamily) -> _Build:
    size = f.param("size")
    centre = (0.0, 0.0, size[2] / 2)
    visuals = (VisualPart("body", "box", tuple(size), centre, texture=f"{f.name}_wood",
                          textures=2, palette="paint"),)  # fmt: skip
    a, b = size[0] / 2, size[1] / 2
    return _assemble(visuals, [CollisionPart("body", "box", tuple(size), centre)],
                     (rectangle_polygon(-a, a, -b, b),), size[2], {"size": tuple(size)}, {},
                     {f"{f.name}_wood": lambda rng, k: tex.wood_texture(rng)})  # fmt: skip


_BOARD = 0.0015
"""A book cover board's thickness (m)."""


def _book(f: ShapeFamily) -> _Build:
    a, b, t = f.param("size")
    cover = f"{f.name}_cover"
    visuals = (
        VisualPart("pages", "box", (a - 0.003, b - 0.004, t - 2 * _BOARD), (0.0005, 0.0, t / 2),
                   palette="pages"),
        VisualPart("cover_top", "box", (a, b, _BOARD), (0.0, 0.0, t - _BOARD / 2),
                   texture=cover, textures=3, palette="cover"),
        VisualPart("cover_bottom", "box", (a, b, _BOARD), (0.0, 0.0, _BOARD / 2), palette="cover"),
        VisualPart("spine", "box", (_BOARD, b, t), (-a / 2 + _BOARD / 2, 0.0, t / 2),
                   palette="cover"),
    )  # fmt: skip
    collisions = [CollisionPart("body", "box", (a, b, t), (0.0, 0.0, t / 2))]
    footprint = (rectangle_polygon(-a / 2, a / 2, -b / 2, b / 2),)
    textures = {cover: lambda rng, k: tex.cover_texture(rng)}
    return _assemble(visuals, collisions, footprint, t, {"size": (a, b, t)}, {}, textures)


def _irregular(f: ShapeFamily) -> _Build:
    (a, b), h = f.param("half_size"), f.param("height")
    rng = np.random.default_rng([0x49525247, zlib.crc32(f.name.encode())])
    ring_angle = rng.uniform(0, 2 * np.pi) + np.linspace(0, 2 * np.pi, 8, endpoint=False)
    ring = np.stack([0.7 * a * np.cos(ring_angle), 0.7 * b * np.sin(ring_angle), 0 * ring_angle], 1)
    up = rng.normal(size=(16, 3))
    up[:, 2] = np.abs(up[:, 2]) + 0.25
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    up *= rng.uniform(0.85, 1.0, (16, 1))
    upper = up * [a, b, h]
    upper[:, 2] = np.clip(upper[:, 2], 0.15 * h, None)
    points = np.vstack([ring, upper])
    triangles = convex_hull(points, flat=np.arange(8))

    def uv_of(p):
        return np.stack([np.arctan2(p[:, 1], p[:, 0]) / (2 * np.pi) + 0.5, p[:, 2] / h], 1)

    mesh = hull_mesh(points, triangles, uv_of)
    stem = f.name
    visuals = (VisualPart("body", "mesh", mesh=f"{stem}_hull", texture=f"{stem}_stone", textures=1,
                          palette="stone"),)  # fmt: skip
    footprint = (convex_polygon(points[:, :2]),)
    extent = np.ptp(points, axis=0)
    collisions = [CollisionPart("body", "convex", mesh=f"{stem}_hull")]
    dims = {"size": tuple(float(e) for e in extent)}
    textures = {f"{stem}_stone": lambda rng, k: tex.stone_texture(rng)}
    height = float(points[:, 2].max())
    build = _assemble(
        visuals, collisions, footprint, height, dims, {f"{stem}_hull": mesh}, textures
    )
    com_xy = build.model.com[:2]
    assert np.all(np.linalg.norm(ring[:, :2], axis=1).min() > 2 * np.linalg.norm(com_xy)), f.name
    return build


def _primitive_mesh(part: CollisionPart, meshes: dict) -> TriangleMesh:
    """A closed mesh of a collision piece in O (for its mass properties)."""
    if part.geometry == "convex":
        return meshes[part.mesh]
    if part.geometry == "box":
        mesh = box_mesh(part.size, [(0, 0, 1, 1)] * 6)
        mesh = TriangleMesh(
            mesh.vertices - [0, 0, part.size[2] / 2], mesh.normals, mesh.uv, mesh.triangles
        )
    elif part.geometry == "cylinder":
        r, length = part.size
        mesh = lathe(
            [(0, -length / 2), (r, -length / 2), (r, length / 2), (0, length / 2)],
            48,
            corners=(1, 2),
        )
    else:
        axes = part.size * 3 if part.geometry == "sphere" else part.size
        mesh = deformed_sphere(_ellipsoid_radius(axes), 24, 48)
    rotation = _rotation(part.rpy)
    return TriangleMesh(
        mesh.vertices @ rotation.T + part.xyz, mesh.normals @ rotation.T, mesh.uv, mesh.triangles
    )


def _rotation(rpy) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), as SDF poses read."""
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _assemble(visuals, collisions, footprint, height, dims, meshes, textures) -> _Build:
    """The model with mass properties of the collision pieces' solid (their volumes added)."""
    parts = [mass_properties(_primitive_mesh(part, meshes)) for part in collisions]
    volume = sum(v for v, _, _ in parts)
    com = sum(v * c for v, c, _ in parts) / volume
    inertia = sum(
        i + v * ((c - com) @ (c - com) * np.eye(3) - np.outer(c - com, c - com))
        for v, c, i in parts
    )
    model = FamilyModel(
        tuple(visuals),
        tuple(collisions),
        tuple(footprint),
        float(height),
        float(volume),
        com,
        inertia / volume,
        dims,
    )
    return _Build(model, meshes, textures)


_GENERATORS = {
    "mug": _mug,
    "can": _can,
    "bottle": _bottle,
    "box": _box,
    "ball": _ball,
    "fruit": _fruit,
    "block": _block,
    "book": _book,
    "irregular": _irregular,
}


@functools.cache
def _build(name: str) -> _Build:
    f = family(name)
    return _GENERATORS[f.generator](f)


def family_model(name: str) -> FamilyModel:
    """The model of family `name` at scale 1 (see `FamilyModel`).

    Raises:
        InputError: an unknown name.
    """
    return _build(name).model


def library_files() -> dict[str, bytes]:
    """File name -> bytes of every family's meshes (OBJ) and textures (PNG)."""
    files = {}
    for f in FAMILIES:
        build = _build(f.name)
        for stem, mesh in build.meshes.items():
            files[f"{stem}.obj"] = obj_text(stem, mesh).encode()
        counts = {v.texture: v.textures for v in build.model.visuals if v.texture}
        for stem, make in build.textures.items():
            for k in range(counts[stem]):
                files[f"{stem}_{k}.png"] = tex.png_bytes(make(_texture_rng(stem, k), k))
    return files


def write_object_library(folder: str | os.PathLike) -> list[Path]:
    """Writes every family's files into `folder` (made if missing), the same bytes on every
    call; files of the same names are replaced, others left alone.

    Returns:
        The written paths (absolute), sorted.

    Raises:
        InputError: `folder` is a file.
    """
    folder = Path(folder).resolve()
    if folder.exists() and not folder.is_dir():
        raise InputError(f"folder: expected a folder, got the file {str(folder)!r}")
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, data in library_files().items():
        write_atomic(folder / name, lambda tmp, data=data: tmp.write_bytes(data))
        written.append(folder / name)
    return sorted(written)


def main(argv: list[str] | None = None) -> int:
    """``[FOLDER]``: writes the library into FOLDER (default models/everyday) and prints the
    written paths; a FOLDER that is a file is refused in one line, exit status 2."""
    parser = argparse.ArgumentParser(
        prog="python -m rgb2dmp.diagrams.grasp.object_library",
        description="Regenerates the everyday-object meshes and textures of the dense clutter.",
    )
    parser.add_argument("folder", nargs="?", type=Path, default=EVERYDAY_DIR)
    folder = parser.parse_args(argv).folder
    try:
        print("\n".join(str(path) for path in write_object_library(folder)))
    except InputError as error:
        parser.error(str(error))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
