"""Small writers of SDFormat text shared by the generated scenes (lengths in m, angles in rad).

Numbers are written with fixed precision so that the same seed gives byte-identical SDF.
"""

from __future__ import annotations

import numpy as np


def check_seed(seed) -> int:
    """Returns seed as int; raises ValueError unless it is a non-negative integer."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    return int(seed)


def check_value(name: str, value, lo: float, hi: float) -> None:
    """Raises ValueError naming `name` unless value is a number in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
        raise ValueError(f"{name}: expected a number in [{lo}, {hi}], got {value!r}")


def check_range(name: str, value, lo: float, hi: float, integer: bool = False) -> None:
    """Raises ValueError naming `name` unless value is (min, max) with lo <= min <= max <= hi."""
    ok = isinstance(value, (tuple, list)) and len(value) == 2
    if ok:
        ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    if ok and integer:
        ok = all(int(v) == v for v in value)
    if not ok or not (lo <= value[0] <= value[1] <= hi):
        kind = "integers" if integer else "numbers"
        raise ValueError(
            f"{name}: expected (min, max) {kind} with {lo} <= min <= max <= {hi}, got {value!r}"
        )


def fmt(v: float) -> str:
    """A number with six decimals."""
    return f"{float(v):.6f}"


def pose(p, rpy=(0.0, 0.0, 0.0)) -> str:
    """A <pose> of position p (m) and roll-pitch-yaw rpy (rad)."""
    return "<pose>" + " ".join(fmt(v) for v in (*p, *rpy)) + "</pose>"


def rgba(c) -> str:
    return " ".join(fmt(v) for v in c)


def material(color, texture_uri: str | None = None) -> str:
    """A <material> with diffuse = ambient = color, optionally a Drake diffuse map (file:// URI)."""
    out = f"<material><diffuse>{rgba(color)}</diffuse><ambient>{rgba(color)}</ambient>"
    if texture_uri is not None:
        out += f"<drake:diffuse_map>{texture_uri}</drake:diffuse_map>"
    return out + "</material>"


def visual(name: str, pose_xml: str, geometry: str, color, texture_uri: str | None = None) -> str:
    return (
        f'<visual name="{name}">{pose_xml}<geometry>{geometry}</geometry>'
        f"{material(color, texture_uri)}</visual>"
    )


def collision(name: str, pose_xml: str, geometry: str, mu: float, extra_properties="") -> str:
    """A <collision> with friction mu and further <drake:proximity_properties> children."""
    return (
        f'<collision name="{name}">{pose_xml}<geometry>{geometry}</geometry>'
        f"<drake:proximity_properties><drake:mu_dynamic>{fmt(mu)}</drake:mu_dynamic>"
        f"<drake:mu_static>{fmt(mu)}</drake:mu_static>{extra_properties}"
        "</drake:proximity_properties></collision>"
    )


def box(size) -> str:
    return f"<box><size>{' '.join(fmt(s) for s in size)}</size></box>"


def cylinder(radius: float, length: float) -> str:
    return f"<cylinder><radius>{fmt(radius)}</radius><length>{fmt(length)}</length></cylinder>"


def sphere(radius: float) -> str:
    return f"<sphere><radius>{fmt(radius)}</radius></sphere>"


def ellipsoid(a: float, b: float, c: float) -> str:
    return f"<drake:ellipsoid><a>{fmt(a)}</a><b>{fmt(b)}</b><c>{fmt(c)}</c></drake:ellipsoid>"


def inertial(mass: float, p_com, ixx: float, iyy: float, izz: float) -> str:
    """An <inertial> of mass (kg) at p_com with principal moments (kg m^2) along the link axes."""
    return (
        f"<inertial>{pose(p_com)}<mass>{fmt(mass)}</mass><inertia>"
        f"<ixx>{ixx:.9e}</ixx><iyy>{iyy:.9e}</iyy><izz>{izz:.9e}</izz>"
        "<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>"
    )
