"""The sparse clutter's objects: primitive shapes of seven kinds and the SDF of their links.

An object's body frame O sits at the centre of its footprint on its bottom face, z up.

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
dissipation 5 s/m); friction coefficients 0.4-0.8. `solid` and `collision` write the table's
rigid pieces too (`scene`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rgb2dmp.diagrams.station import sdf_text

__all__ = [
    "DISTRACTOR_KINDS",
    "ObjectShape",
    "collision",
    "dims",
    "draw_shape",
    "footprint_radius",
    "height",
    "link_body",
    "solid",
]

DISTRACTOR_KINDS = ("mug", "can", "box", "ball", "bottle", "block", "book")
"""Kinds the other objects are drawn from (all but the target's)."""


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


def collision(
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


def solid(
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
    return sdf_text.visual(name, pose_xml, geometry, rgba) + collision(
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


def draw_shape(rng: np.random.Generator, kind: str) -> ObjectShape:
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


def footprint_radius(shape: ObjectShape) -> float:
    """Radius of the circle in the table plane, centred at O, that contains the object (m)."""
    if shape.kind in _BOX_KINDS:
        return math.hypot(shape.size[0], shape.size[1]) / 2
    if shape.kind == "mug":
        return shape.size[0] + _HANDLE_REACH - 0.004
    return shape.size[0]


def height(shape: ObjectShape) -> float:
    """Height of the object above its bottom face (m)."""
    if shape.kind in _BOX_KINDS:
        return shape.size[2]
    if shape.kind == "ball":
        return 2 * shape.size[0]
    return shape.size[1]


def dims(shape: ObjectShape) -> dict:
    """`scene.ClutterObject.dims` of the shape."""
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
    xml = solid(
        "body", (0.0, 0.0, body_h / 2), sdf_text.cylinder(r, body_h), rgba, mu, modulus, 0.03
    )
    if shape.kind == "mug":
        # A C-shaped handle on the +x side: two arms and an upright.
        t, reach = _HANDLE_THICKNESS, _HANDLE_REACH
        arm = sdf_text.box((reach, 0.012, t))
        for z, tag in ((0.78 * h, "top"), (0.25 * h, "bottom")):
            p = (r + reach / 2 - 0.004, 0.0, z)
            xml += solid(f"handle_{tag}", p, arm, rgba, mu, modulus)
        upright = sdf_text.box((t, 0.012, 0.53 * h + t))
        p = (r + reach - 0.004 - t / 2, 0.0, 0.515 * h)
        xml += solid("handle_upright", p, upright, rgba, mu, modulus)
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
        xml += solid("neck", p, sdf_text.cylinder(neck_r, neck_h), rgba, mu, modulus, 0.03)
    return xml


def link_body(shape: ObjectShape) -> str:
    """The SDF of the object's link in frame O: its inertial, visuals and collisions."""
    rgba, mu, modulus, m = shape.rgba, shape.friction, shape.modulus, shape.mass
    if shape.kind in _CYLINDER_KINDS:
        r, h = shape.size
        xml = _cylinder_kind_xml(shape)
        inertia = _cylinder_inertia(m, r, h)
        com = (0.0, 0.0, h / 2)
    elif shape.kind in _BOX_KINDS:
        com = (0.0, 0.0, shape.size[2] / 2)
        xml = solid("body", com, sdf_text.box(shape.size), rgba, mu, modulus)
        inertia = _box_inertia(m, shape.size)
    else:
        (r,) = shape.size
        com = (0.0, 0.0, r)
        xml = solid("body", com, sdf_text.sphere(r), rgba, mu, modulus, 0.03)
        i = 2 * m * r * r / 3  # a hollow ball (tennis, toy)
        inertia = (i, i, i)
    return sdf_text.inertial(m, com, *inertia) + xml
