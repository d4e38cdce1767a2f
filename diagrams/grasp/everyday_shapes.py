"""Everyday objects of the dense clutter as a scene draws them: a library family
(`shape_families`, its model built by `object_library`) at a uniform scale, with its mass,
friction, stiffness, colours and textures, and the SDF of its link (lengths in m, masses in
kg, frame O: bottom-face centre, z up).

Scene-time values: the scale is uniform in SCALE_RANGE (the meshes are scaled by the SDF's
``<scale>``, the primitives' sizes multiplied); the mass is uniform in the family's range
times the scale cubed; the friction coefficient uniform in the family's range (static and
dynamic alike); the hydroelastic modulus uniform in MODULUS_RANGE, a book's in
BOOK_MODULUS_RANGE (compliant, Hunt-Crossley dissipation 5 s/m, a HYDROELASTIC_MARGIN; curved
primitives meshed with a 3 cm resolution hint); each palette a colour (`PALETTES`, jittered by
up to 0.04 a channel; "print" a grey level that dims the printed texture a little); each
texture one of its variants.

Held-out shapes: the families in the bands of HELD_OUT_BANDS (measured on an object's own
sizes, so at any scale) are the "unseen" shapes, every other family the "seen" ones; a scene
draws from one set only (`families_of`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rgb2dmp.diagrams.grasp.object_library import EVERYDAY_DIR, FamilyModel, family_model
from rgb2dmp.diagrams.grasp.shape_families import FAMILIES, ShapeFamily
from rgb2dmp.diagrams.station import sdf_text
from rgb2dmp.system.errors import InputError

__all__ = [
    "DENSE_KINDS",
    "EverydayShape",
    "HELD_OUT_BANDS",
    "HYDROELASTIC_MARGIN",
    "MODULUS_RANGE",
    "PALETTES",
    "SCALE_RANGE",
    "SHAPE_SETS",
    "check_shape_set",
    "draw_everyday_shape",
    "everyday_link_body",
    "families_of",
    "in_held_out_band",
]

SHAPE_SETS = ("seen", "unseen")
"""What a scene's shapes are drawn from: the training families or the held-out ones."""

DENSE_KINDS = ("mug", "can", "box", "ball", "bottle", "block", "book", "irregular")
"""The kinds of the dense clutter's objects (the target's among the first four)."""

SCALE_RANGE = (0.95, 1.05)
"""The uniform scale of a drawn object."""

MODULUS_RANGE = (5e5, 2e6)
"""The hydroelastic modulus of a drawn object (Pa)."""

BOOK_MODULUS_RANGE = (2e5, 5e5)
"""The hydroelastic modulus of a drawn book (Pa): a book lies flat, its broad face on the rigid
table over a pressure field that reaches the modulus at its half thickness (6-22 mm), and from
about 1e6 Pa up one alone on the table hops and spins up in 5 ms steps until the simulation
fails (the five book families at both ends of their mass ranges); at 5e5 Pa and under every one
rests."""

HYDROELASTIC_MARGIN = 1e-4
"""Hydroelastic margin of every collision (m): without it a light thin object (a 12 mm
notebook) on the rigid table bounces off it in 5 ms steps where the table's top face is split
into its triangles; with it, it rests."""

_RESOLUTION_HINT = 0.03
"""Resolution hint of the compliant meshes of cylinders, spheres and ellipsoids (m)."""

PALETTES = {
    "glaze": ((0.95, 0.95, 0.93), (0.93, 0.88, 0.76), (0.16, 0.16, 0.18), (0.15, 0.22, 0.45),
              (0.75, 0.16, 0.13), (0.15, 0.5, 0.5), (0.85, 0.65, 0.2), (0.55, 0.65, 0.5),
              (0.6, 0.75, 0.9), (0.55, 0.55, 0.57)),
    "metal": ((0.82, 0.82, 0.84), (0.86, 0.76, 0.52), (0.62, 0.63, 0.67)),
    "bottle": ((0.78, 0.87, 0.92), (0.2, 0.48, 0.3), (0.45, 0.28, 0.12), (0.3, 0.5, 0.85),
               (0.92, 0.92, 0.92), (0.8, 0.18, 0.12)),
    "cap": ((0.95, 0.95, 0.95), (0.15, 0.35, 0.8), (0.8, 0.1, 0.1), (0.1, 0.55, 0.2),
            (0.1, 0.1, 0.1), (0.95, 0.55, 0.1)),
    "paint": ((0.85, 0.15, 0.12), (0.95, 0.8, 0.15), (0.15, 0.35, 0.8), (0.2, 0.6, 0.25),
              (0.95, 0.5, 0.1), (0.85, 0.7, 0.5), (0.55, 0.3, 0.65)),
    "pages": ((0.94, 0.92, 0.85), (0.97, 0.97, 0.95)),
    "cover": ((0.7, 0.12, 0.12), (0.15, 0.25, 0.6), (0.15, 0.45, 0.25), (0.12, 0.12, 0.14),
              (0.9, 0.5, 0.1), (0.55, 0.55, 0.58), (0.45, 0.25, 0.55), (0.1, 0.5, 0.55),
              (0.9, 0.85, 0.7)),
    "stone": ((0.6, 0.6, 0.6), (0.8, 0.72, 0.58), (0.72, 0.42, 0.3), (0.42, 0.47, 0.52),
              (0.9, 0.55, 0.65), (0.5, 0.75, 0.45)),
    "stem": ((0.35, 0.25, 0.12),),
}  # fmt: skip
"""The colours (RGB) a tinted part's colour is drawn from, by palette."""

_PRINT_BRIGHTNESS = (0.88, 1.0)


def _ratio(x: float, y: float) -> float:
    return max(x, y) / min(x, y)


HELD_OUT_BANDS = {
    "mug": ("height over mean diameter >= 1.4",
            lambda d: d["height"] / (d["radius_bottom"] + d["radius_top"]) >= 1.4),
    "can": ("radius < 30 mm", lambda d: d["radius"] < 0.030),
    "box": ("footprint aspect (long side / short side) in [1.85, 2.35]",
            lambda d: 1.85 <= _ratio(*d["size"][:2]) <= 2.35),
    "ball": ("longest semi-axis >= 1.25 x shortest (lemon), or radius >= 44 mm",
             lambda d: max(d["semi_axes"]) >= 1.25 * min(d["semi_axes"]) or d["radius"] >= 0.044),
    "bottle": ("height >= 0.24 m", lambda d: d["height"] >= 0.24),
    "block": ("longest side >= 2.7 x shortest", lambda d: max(d["size"]) >= 2.7 * min(d["size"])),
    "book": ("thickness >= 36 mm", lambda d: d["size"][2] >= 0.036),
    "irregular": ("height <= half the wider side",
                  lambda d: d["size"][2] <= 0.5 * max(d["size"][:2])),
}  # fmt: skip
"""Per kind, (the band in words, whether an object's `EverydayShape.dims` lie in it): the
shapes kept out of training."""


def in_held_out_band(kind: str, dims: dict) -> bool:
    """Whether an object of `kind` with sizes `dims` (`EverydayShape.dims`) lies in its kind's
    held-out band."""
    return bool(HELD_OUT_BANDS[kind][1](dims))


def check_shape_set(shapes, what: str = "shapes") -> str:
    """`shapes` when it is one of SHAPE_SETS.

    Raises:
        InputError: naming `what`, for anything else.
    """
    if not isinstance(shapes, str) or shapes not in SHAPE_SETS:
        raise InputError(f"{what} must be one of {list(SHAPE_SETS)}; got {shapes!r}")
    return shapes


def families_of(kinds, shapes: str = "seen") -> list[ShapeFamily]:
    """The families of the kinds `kinds` in shape set `shapes` ("seen": the training
    families, "unseen": the held-out ones), in library order."""
    check_shape_set(shapes)
    held_out = shapes == "unseen"
    return [f for f in FAMILIES if f.kind in kinds and f.held_out == held_out]


@dataclass(frozen=True)
class EverydayShape:
    """An object of a library family as a scene draws it (see the module docstring).

    Attributes:
        family: The family's name.
        kind: Its kind.
        scale: The uniform scale.
        mass: Mass (kg).
        friction: Coulomb friction coefficient.
        modulus: Hydroelastic modulus (Pa).
        colours: (palette, RGB) of each palette its visuals use.
        textures: (texture stem, variant) of each texture its visuals show.
    """

    family: str
    kind: str
    scale: float
    mass: float
    friction: float
    modulus: float
    colours: tuple
    textures: tuple

    @property
    def model(self) -> FamilyModel:
        """The family's model at scale 1."""
        return family_model(self.family)

    @property
    def footprint(self) -> tuple[np.ndarray, ...]:
        """Convex polygons (k, 2) in O's (x, y) whose union contains its shadow (m)."""
        return tuple(self.scale * p for p in self.model.footprint)

    @property
    def footprint_radius(self) -> float:
        """Radius of the circle about O in the table plane that contains it (m)."""
        return float(max(np.linalg.norm(p, axis=1).max() for p in self.footprint))

    @property
    def height(self) -> float:
        """Height above its bottom (m)."""
        return self.scale * self.model.height

    @property
    def dims(self) -> dict:
        """Its kind's sizes (`object_library.FamilyModel.dims`) at its scale (m)."""
        return {
            k: tuple(self.scale * x for x in v) if isinstance(v, tuple) else self.scale * v
            for k, v in self.model.dims.items()
        }


def draw_everyday_shape(rng: np.random.Generator, family: ShapeFamily) -> EverydayShape:
    """Draws an object of `family`: scale, mass, friction, modulus, then each palette's colour
    and each texture's variant in the order its visuals name them."""
    model = family_model(family.name)
    scale = float(rng.uniform(*SCALE_RANGE))
    mass = float(rng.uniform(*family.mass)) * scale**3
    friction = float(rng.uniform(*family.friction))
    modulus = float(rng.uniform(*(BOOK_MODULUS_RANGE if family.kind == "book" else MODULUS_RANGE)))
    colours, textures = {}, {}
    for visual in model.visuals:
        if visual.palette not in colours:
            if visual.palette == "print":
                colours["print"] = (float(rng.uniform(*_PRINT_BRIGHTNESS)),) * 3
            else:
                base = PALETTES[visual.palette][int(rng.integers(len(PALETTES[visual.palette])))]
                jitter = rng.uniform(-0.04, 0.04, 3)
                colours[visual.palette] = tuple(float(c) for c in np.clip(base + jitter, 0, 1))
        if visual.texture is not None and visual.texture not in textures:
            textures[visual.texture] = int(rng.integers(visual.textures))
    return EverydayShape(
        family.name,
        family.kind,
        scale,
        mass,
        friction,
        modulus,
        tuple(colours.items()),
        tuple(textures.items()),
    )


def _mesh_xml(stem: str, scale: float, convex: bool = False) -> str:
    uri = (EVERYDAY_DIR / f"{stem}.obj").as_uri()
    s = sdf_text.fmt(scale)
    return (
        f"<mesh><uri>{uri}</uri><scale>{s} {s} {s}</scale>"
        + ("<drake:declare_convex/>" if convex else "")
        + "</mesh>"
    )


def _geometry_xml(geometry: str, size, mesh: str | None, scale: float) -> str:
    """A visual's or collision's <geometry> content at `scale`."""
    size = tuple(scale * s for s in size)
    if geometry in ("mesh", "convex"):
        return _mesh_xml(mesh, scale, convex=geometry == "convex")
    if geometry == "box":
        return sdf_text.box(size)
    if geometry == "cylinder":
        return sdf_text.cylinder(*size)
    if geometry == "sphere":
        return sdf_text.sphere(*size)
    return sdf_text.ellipsoid(*size)


def _inertial_xml(mass: float, com, inertia) -> str:
    """An <inertial> of `mass` (kg) at `com` (m) with the full rotational inertia (kg m^2)."""
    names = (("ixx", 0, 0), ("ixy", 0, 1), ("ixz", 0, 2), ("iyy", 1, 1), ("iyz", 1, 2))
    names += (("izz", 2, 2),)
    terms = "".join(f"<{n}>{inertia[i, j]:.9e}</{n}>" for n, i, j in names)
    return (
        f"<inertial>{sdf_text.pose(com)}<mass>{sdf_text.fmt(mass)}</mass>"
        f"<inertia>{terms}</inertia></inertial>"
    )


def everyday_link_body(shape: EverydayShape) -> str:
    """The SDF of the object's link in frame O: its inertial, visuals and compliant
    hydroelastic collisions."""
    model, s = shape.model, shape.scale
    colours, textures = dict(shape.colours), dict(shape.textures)
    xml = _inertial_xml(shape.mass, s * model.com, shape.mass * s * s * model.inertia_per_kg)
    for v in model.visuals:
        pose = sdf_text.pose(tuple(s * c for c in v.xyz), v.rpy)
        uri = None
        if v.texture is not None:
            uri = (EVERYDAY_DIR / f"{v.texture}_{textures[v.texture]}.png").as_uri()
        geometry = _geometry_xml(v.geometry, v.size, v.mesh, s)
        xml += sdf_text.visual(v.name, pose, geometry, (*colours[v.palette], 1.0), uri)
    for c in model.collisions:
        props = (
            "<drake:compliant_hydroelastic/>"
            f"<drake:hydroelastic_modulus>{shape.modulus:.6e}</drake:hydroelastic_modulus>"
            "<drake:hunt_crossley_dissipation>5.0</drake:hunt_crossley_dissipation>"
        )
        if c.geometry != "convex":
            margin = sdf_text.fmt(HYDROELASTIC_MARGIN)
            props += f"<drake:hydroelastic_margin>{margin}</drake:hydroelastic_margin>"
        if c.geometry in ("cylinder", "sphere", "ellipsoid"):
            hint = sdf_text.fmt(_RESOLUTION_HINT)
            props += f"<drake:mesh_resolution_hint>{hint}</drake:mesh_resolution_hint>"
        pose = sdf_text.pose(tuple(s * x for x in c.xyz), c.rpy)
        geometry = _geometry_xml(c.geometry, c.size, c.mesh, s)
        xml += sdf_text.collision(c.name, pose, geometry, shape.friction, props)
    return xml
