"""The everyday-object library's shape families: the generators' parameter sets.

A shape family is one generator's parameter set (`ShapeFamily`): a mug of given radii, height
and handle, a box of given extents, a lemon of given semi-axes. `FAMILIES` lists them all;
`object_library` builds their models and files and names each generator's parameters.

Families with ``held_out`` set lie in the parameter bands kept out of training
(`everyday_shapes.HELD_OUT_BANDS`).
"""

from __future__ import annotations

from dataclasses import dataclass

from rgb2dmp.system.errors import InputError

__all__ = [
    "FAMILIES",
    "ShapeFamily",
    "family",
]


@dataclass(frozen=True)
class ShapeFamily:
    """A generator and its parameter set.

    Attributes:
        name: Unique name; the library's files start with it.
        kind: The object kind (a target kind, or "bottle", "block", "book", "irregular").
        generator: One of `object_library`'s generators (its module docstring).
        params: (name, value) pairs of the generator's parameters.
        mass: (min, max) mass at scale 1 (kg).
        friction: (min, max) Coulomb friction coefficient of its surface.
        held_out: Whether it lies in a held-out band (the "unseen" shapes).
    """

    name: str
    kind: str
    generator: str
    params: tuple
    mass: tuple[float, float]
    friction: tuple[float, float]
    held_out: bool = False

    def param(self, key: str):
        return dict(self.params)[key]


def _f(name, kind, generator, mass, friction, held_out=False, **params) -> ShapeFamily:
    return ShapeFamily(name, kind, generator, tuple(params.items()), mass, friction, held_out)


_CERAMIC, _METAL, _PLASTIC, _CARD = (0.5, 0.7), (0.35, 0.5), (0.4, 0.6), (0.5, 0.65)
FAMILIES = (
    # Mugs; held out: tall ones (height over mean diameter 1.59, 1.67; the others under 1.3).
    _f("mug_classic", "mug", "mug", (0.30, 0.36), _CERAMIC, radius_bottom=0.041,
       radius_top=0.041, height=0.095, reach=0.028, span=(0.22, 0.80), squareness=1.0),
    _f("mug_tapered", "mug", "mug", (0.26, 0.32), _CERAMIC, radius_bottom=0.034,
       radius_top=0.043, height=0.098, reach=0.026, span=(0.25, 0.82), squareness=0.6),
    _f("mug_squat", "mug", "mug", (0.30, 0.38), _CERAMIC, radius_bottom=0.045,
       radius_top=0.045, height=0.078, reach=0.024, span=(0.2, 0.78), squareness=1.0),
    _f("mug_cup", "mug", "mug", (0.18, 0.24), _CERAMIC, radius_bottom=0.033,
       radius_top=0.038, height=0.072, reach=0.022, span=(0.3, 0.85), squareness=0.8),
    _f("mug_narrow_top", "mug", "mug", (0.28, 0.34), _CERAMIC, radius_bottom=0.042,
       radius_top=0.037, height=0.096, reach=0.026, span=(0.2, 0.75), squareness=0.7),
    _f("mug_tall", "mug", "mug", (0.30, 0.36), _CERAMIC, True, radius_bottom=0.037,
       radius_top=0.037, height=0.118, reach=0.027, span=(0.25, 0.8), squareness=1.0),
    _f("mug_tall_tapered", "mug", "mug", (0.28, 0.34), _CERAMIC, True, radius_bottom=0.033,
       radius_top=0.040, height=0.122, reach=0.025, span=(0.3, 0.82), squareness=0.6),
    # Cans; held out: slim ones (radius 26.5-27 mm; the others 33 mm and more).
    _f("can_soda", "can", "can", (0.33, 0.37), _METAL, radius=0.033, height=0.115),
    _f("can_food", "can", "can", (0.40, 0.46), _METAL, radius=0.038, height=0.108),
    _f("can_tall", "can", "can", (0.50, 0.55), _METAL, radius=0.033, height=0.160),
    _f("can_soup", "can", "can", (0.36, 0.42), _METAL, radius=0.0335, height=0.100),
    _f("can_wide", "can", "can", (0.45, 0.50), _METAL, radius=0.042, height=0.095),
    _f("can_slim", "can", "can", (0.26, 0.29), _METAL, True, radius=0.0265, height=0.134),
    _f("can_slim_short", "can", "can", (0.17, 0.20), _METAL, True, radius=0.027, height=0.092),
    # Boxes; held out: footprint aspect 2.07-2.15 (the others up to 1.63 or from 2.6).
    _f("box_cube", "box", "box", (0.15, 0.25), _CARD, size=(0.070, 0.068, 0.072)),
    _f("box_tea", "box", "box", (0.10, 0.20), _CARD, size=(0.080, 0.065, 0.125)),
    _f("box_juice", "box", "box", (0.20, 0.26), _CARD, size=(0.065, 0.040, 0.105)),
    _f("box_flat", "box", "box", (0.15, 0.30), _CARD, size=(0.105, 0.085, 0.060)),
    _f("box_cracker", "box", "box", (0.20, 0.35), _CARD, size=(0.150, 0.055, 0.095)),
    _f("box_cereal", "box", "box", (0.30, 0.45), _CARD, size=(0.130, 0.050, 0.180)),
    _f("box_long", "box", "box", (0.10, 0.20), _CARD, size=(0.175, 0.060, 0.055)),
    _f("box_carton", "box", "box", (0.90, 1.05), _CARD, size=(0.070, 0.070, 0.190)),
    _f("box_aspect2_tall", "box", "box", (0.25, 0.40), _CARD, True, size=(0.120, 0.058, 0.150)),
    _f("box_aspect2_low", "box", "box", (0.20, 0.35), _CARD, True, size=(0.140, 0.065, 0.080)),
    _f("box_aspect2_small", "box", "box", (0.10, 0.18), _CARD, True, size=(0.095, 0.046, 0.100)),
    # Balls and round fruit, their equators 34-48 mm high (the pads span 32-52 mm at the grasp
    # height); held out: the lemon and a large ball.
    _f("ball_tennis", "ball", "ball", (0.056, 0.060), (0.6, 0.8), radius=0.034, style="tennis"),
    _f("ball_toy", "ball", "ball", (0.08, 0.15), (0.6, 0.9), radius=0.040, style="toy"),
    _f("fruit_orange", "ball", "fruit", (0.17, 0.24), (0.5, 0.8), fruit="orange",
       axes=(0.039, 0.039, 0.037)),
    _f("fruit_mandarin", "ball", "fruit", (0.13, 0.18), (0.5, 0.8), fruit="mandarin",
       axes=(0.036, 0.036, 0.034)),
    _f("fruit_apple", "ball", "fruit", (0.15, 0.22), (0.5, 0.8), fruit="apple",
       axes=(0.038, 0.038, 0.036)),
    _f("fruit_lemon", "ball", "fruit", (0.15, 0.21), (0.5, 0.8), True, fruit="lemon",
       axes=(0.044, 0.035, 0.034)),
    _f("ball_large", "ball", "ball", (0.12, 0.20), (0.6, 0.9), True, radius=0.0475, style="toy"),
    # Bottles; held out: tall ones (from 0.26 m; the others up to 0.21 m).
    _f("bottle_water", "bottle", "bottle", (0.45, 0.55), _PLASTIC, radius=0.033, height=0.21,
       shoulder=0.62, neck_radius=0.014, neck_height=0.025, cap_height=0.018),
    _f("bottle_juice", "bottle", "bottle", (0.28, 0.35), _PLASTIC, radius=0.030, height=0.15,
       shoulder=0.7, neck_radius=0.017, neck_height=0.012, cap_height=0.016),
    _f("bottle_soda", "bottle", "bottle", (0.50, 0.58), _PLASTIC, radius=0.035, height=0.20,
       shoulder=0.6, neck_radius=0.013, neck_height=0.03, cap_height=0.017),
    _f("bottle_sauce", "bottle", "bottle", (0.25, 0.35), _PLASTIC, radius=0.027, height=0.165,
       shoulder=0.55, neck_radius=0.010, neck_height=0.035, cap_height=0.02),
    _f("bottle_wine", "bottle", "bottle", (0.90, 1.20), _PLASTIC, True, radius=0.037,
       height=0.29, shoulder=0.6, neck_radius=0.0145, neck_height=0.07, cap_height=0.025),
    _f("bottle_tall_slim", "bottle", "bottle", (0.40, 0.50), _PLASTIC, True, radius=0.029,
       height=0.26, shoulder=0.7, neck_radius=0.012, neck_height=0.03, cap_height=0.02),
    # Blocks; held out: bars (longest over shortest side 2.8 and more; the others to 2.4).
    _f("block_cube45", "block", "block", (0.05, 0.08), (0.4, 0.6), size=(0.045, 0.045, 0.045)),
    _f("block_cube55", "block", "block", (0.08, 0.12), (0.4, 0.6), size=(0.055, 0.055, 0.055)),
    _f("block_brick", "block", "block", (0.05, 0.08), (0.4, 0.6), size=(0.064, 0.032, 0.032)),
    _f("block_slab", "block", "block", (0.05, 0.09), (0.4, 0.6), size=(0.060, 0.060, 0.025)),
    _f("block_bar", "block", "block", (0.05, 0.08), (0.4, 0.6), True, size=(0.090, 0.028, 0.028)),
    _f("block_tower", "block", "block", (0.05, 0.08), (0.4, 0.6), True, size=(0.030, 0.030, 0.085)),
    # Books; held out: thick ones (45 mm; the others to 30 mm).
    _f("book_paperback", "book", "book", (0.20, 0.30), (0.4, 0.6), size=(0.110, 0.178, 0.022)),
    _f("book_notebook", "book", "book", (0.20, 0.30), (0.4, 0.6), size=(0.148, 0.210, 0.012)),
    _f("book_hardcover", "book", "book", (0.55, 0.80), (0.4, 0.6), size=(0.160, 0.235, 0.030)),
    _f("book_small", "book", "book", (0.12, 0.20), (0.4, 0.6), size=(0.105, 0.150, 0.016)),
    _f("book_thick", "book", "book", (0.80, 1.10), (0.4, 0.6), True, size=(0.150, 0.225, 0.045)),
    # Irregular convex shapes; held out: flat ones (height under half the width).
    _f("irregular_a", "irregular", "irregular", (0.05, 0.09), (0.4, 0.8),
       half_size=(0.030, 0.026), height=0.050),
    _f("irregular_b", "irregular", "irregular", (0.05, 0.09), (0.4, 0.8),
       half_size=(0.035, 0.025), height=0.045),
    _f("irregular_c", "irregular", "irregular", (0.06, 0.10), (0.4, 0.8),
       half_size=(0.028, 0.028), height=0.060),
    _f("irregular_d", "irregular", "irregular", (0.08, 0.14), (0.4, 0.8),
       half_size=(0.040, 0.030), height=0.055),
    _f("irregular_flat_a", "irregular", "irregular", (0.05, 0.09), (0.4, 0.8), True,
       half_size=(0.042, 0.034), height=0.030),
    _f("irregular_flat_b", "irregular", "irregular", (0.04, 0.075), (0.4, 0.8), True,
       half_size=(0.038, 0.030), height=0.032),
)  # fmt: skip
"""Every family, in a fixed order."""


def family(name: str) -> ShapeFamily:
    """The family called `name`.

    Raises:
        InputError: an unknown name.
    """
    for f in FAMILIES:
        if f.name == name:
            return f
    raise InputError(f"family: expected one of {[f.name for f in FAMILIES]}, got {name!r}")
