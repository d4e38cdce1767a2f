"""Triangle meshes of everyday objects built with numpy: surfaces of revolution, swept tubes,
boxes with a texture atlas, deformed spheres and convex hulls, their mass properties and their
OBJ text (lengths in m, in the object's frame O: bottom-face centre, z up).

A `TriangleMesh` carries one position, normal and texture coordinate per vertex and
counter-clockwise triangles seen from outside. Texture coordinates follow OBJ's convention
(v = 0 at the image's bottom row). Footprints are convex polygons in the (x, y) plane,
counter-clockwise, shape (k, 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "TriangleMesh",
    "box_mesh",
    "circle_polygon",
    "convex_hull",
    "convex_polygon",
    "deformed_sphere",
    "hull_mesh",
    "lathe",
    "mass_properties",
    "merge_meshes",
    "obj_text",
    "rectangle_polygon",
    "tube",
]


@dataclass(frozen=True)
class TriangleMesh:
    """A mesh: vertices (n, 3) m, unit normals (n, 3), texture coordinates (n, 2) and
    counter-clockwise triangles (m, 3) of vertex indices."""

    vertices: np.ndarray
    normals: np.ndarray
    uv: np.ndarray
    triangles: np.ndarray


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-15)


def _without_slivers(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """The triangles of non-zero area (the poles and repeated rings of a lathe make some)."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    return triangles[np.linalg.norm(np.cross(b - a, c - a), axis=1) > 1e-12]


def _grid_triangles(rows: int, cols: int) -> np.ndarray:
    """Two triangles per cell of a (rows, cols) vertex grid stored row by row, counter-clockwise
    about (column direction) x (row direction)."""
    r, c = np.meshgrid(np.arange(rows - 1), np.arange(cols - 1), indexing="ij")
    a = (r * cols + c).ravel()
    b, d = a + cols, a + 1
    e = b + 1
    return np.concatenate([np.stack([a, d, e], 1), np.stack([a, e, b], 1)])


def lathe(profile, segments: int, v=None, corners=()) -> TriangleMesh:
    """The surface of revolution about z of a profile in the (r, z) half-plane.

    Travelling along the profile, the outside lies to the right (bottom centre outwards, up the
    wall, over the rim and down inside gives outward normals). Each profile point is a ring of
    ``segments + 1`` vertices (the seam repeated for the texture); u = angle / 2 pi from +x
    towards +y.

    Args:
        profile: (r, z) points, shape (p, 2) (m); r >= 0.
        segments: vertices around, >= 3.
        v: texture v of each point, shape (p,); None: arc length over the whole length.
        corners: indices of points where the surface has an edge (normals not averaged).
    """
    profile = np.asarray(profile, dtype=float)
    seg = np.diff(profile, axis=0)
    length = np.linalg.norm(seg, axis=1)
    if v is None:
        v = np.concatenate([[0.0], np.cumsum(length)]) / length.sum()
    seg_normal = _unit(np.stack([seg[:, 1], -seg[:, 0]], axis=1))
    rings, ring_v, ring_n = [], [], []
    for i, point in enumerate(profile):
        sides = [seg_normal[i - 1]] if i > 0 else []
        sides += [seg_normal[i]] if i < len(seg) else []
        if i in corners and len(sides) == 2:
            for normal in sides:  # a sharp edge: the point twice, one normal for each side
                rings.append(point), ring_v.append(v[i]), ring_n.append(normal)
        else:
            rings.append(point), ring_v.append(v[i]), ring_n.append(_unit(sum(sides)))
    theta = np.linspace(0.0, 2 * np.pi, segments + 1)
    cos, sin = np.cos(theta)[None, :], np.sin(theta)[None, :]
    r, z = np.array(rings)[:, :1], np.array(rings)[:, 1:]
    nr, nz = np.array(ring_n)[:, :1], np.array(ring_n)[:, 1:]
    ones = np.ones_like(cos)
    vertices = np.stack([r * cos, r * sin, z * ones], axis=-1).reshape(-1, 3)
    normals = np.stack([nr * cos, nr * sin, nz * ones], axis=-1).reshape(-1, 3)
    uv = np.stack(
        np.broadcast_arrays(theta[None, :] / (2 * np.pi), np.array(ring_v)[:, None]), axis=-1
    ).reshape(-1, 2)
    triangles = _grid_triangles(len(rings), segments + 1)
    return TriangleMesh(vertices, normals, uv, _without_slivers(vertices, triangles))


def tube(path_xz, half_width_y: float, half_thickness: float, around: int = 12) -> TriangleMesh:
    """A tube of elliptic cross-section along a curve in the plane y = 0, closed at both ends.

    Args:
        path_xz: the centre line, shape (k, 2) (x, z) (m).
        half_width_y: the cross-section's half-axis along y (m).
        half_thickness: its half-axis in the plane y = 0, across the curve (m).
        around: vertices around the cross-section.

    Returns:
        The mesh; u runs along the curve, v around it.
    """
    path = np.asarray(path_xz, dtype=float)
    tangent = _unit(np.gradient(path, axis=0))
    across = np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)  # in-plane, right of travel
    phi = np.linspace(0.0, 2 * np.pi, around + 1)
    c, s = np.cos(phi)[None, :], np.sin(phi)[None, :]
    ax, az = across[:, :1], across[:, 1:]
    x = path[:, :1] + half_thickness * c * ax
    z = path[:, 1:] + half_thickness * c * az
    y = np.broadcast_to(half_width_y * s, x.shape)
    vertices = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    normals = _unit(
        np.stack(
            [c / half_thickness * ax, s / half_width_y * np.ones_like(ax), c / half_thickness * az],
            axis=-1,
        )
    ).reshape(-1, 3)
    u = np.linspace(0.0, 1.0, len(path))
    uv = np.stack(np.broadcast_arrays(u[:, None], phi[None, :] / (2 * np.pi)), -1).reshape(-1, 2)
    rows, cols = len(path), around + 1
    triangles = _grid_triangles(rows, cols)
    # Outward: along the curve x around the cross-section must point out; flip if not.
    a, b, d = (vertices[triangles[0, k]] for k in range(3))
    if np.dot(np.cross(b - a, d - a), normals[triangles[0, 0]]) < 0:
        triangles = triangles[:, ::-1]
    mesh = TriangleMesh(vertices, normals, uv, triangles)
    caps = []
    for end, sign in ((0, -1.0), (rows - 1, 1.0)):
        ring = vertices[end * cols : end * cols + around]
        centre = path[end]
        cap_v = np.vstack([[centre[0], 0.0, centre[1]], ring])
        normal = sign * np.array([tangent[end, 0], 0.0, tangent[end, 1]])
        fan = np.stack(
            [
                np.zeros(around, int),
                np.arange(1, around + 1),
                np.roll(np.arange(1, around + 1), -1),
            ],
            1,
        )
        p0, p1, p2 = (cap_v[fan[0, k]] for k in range(3))
        if np.dot(np.cross(p1 - p0, p2 - p0), normal) < 0:
            fan = fan[:, ::-1]
        caps.append(
            TriangleMesh(
                cap_v, np.tile(normal, (around + 1, 1)), np.full((around + 1, 2), 0.5), fan
            )
        )
    return merge_meshes([mesh, *caps])


def merge_meshes(meshes) -> TriangleMesh:
    """One mesh of several."""
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes])[:-1]
    return TriangleMesh(
        np.vstack([m.vertices for m in meshes]),
        np.vstack([m.normals for m in meshes]),
        np.vstack([m.uv for m in meshes]),
        np.vstack([m.triangles + o for m, o in zip(meshes, offsets, strict=True)]),
    )


BOX_FACES = ("+x", "-x", "+y", "-y", "+z", "-z")
"""The faces of `box_mesh`, in the order of its ``regions``."""


def box_mesh(size, regions) -> TriangleMesh:
    """A box standing on z = 0, centred on the z axis, each face mapped onto its own region of
    one texture.

    Args:
        size: (x, y, z) extents (m).
        regions: for each face of BOX_FACES, (u0, v0, u1, v1) of the texture region it shows;
            a side face's region bottom (v0) is the box's bottom, a side face is seen with z
            up and the top and bottom faces with +x to the image's right.
    """
    a, b, c = (float(s) / 2 for s in size)
    # (centre, right, up) of each face seen from outside.
    frames = {
        "+x": ((a, 0, c), (0, 1, 0), (0, 0, 1)),
        "-x": ((-a, 0, c), (0, -1, 0), (0, 0, 1)),
        "+y": ((0, b, c), (-1, 0, 0), (0, 0, 1)),
        "-y": ((0, -b, c), (1, 0, 0), (0, 0, 1)),
        "+z": ((0, 0, 2 * c), (1, 0, 0), (0, 1, 0)),
        "-z": ((0, 0, 0), (1, 0, 0), (0, -1, 0)),
    }
    half = np.array([a, b, c])
    meshes = []
    for face, (u0, v0, u1, v1) in zip(BOX_FACES, regions, strict=True):
        centre, right, up = (np.array(w, dtype=float) for w in frames[face])
        normal = np.cross(right, up)
        hr, hu = abs(right @ half), abs(up @ half)
        corners = [
            centre + sr * hr * right + su * hu * up
            for sr, su in ((-1, -1), (1, -1), (1, 1), (-1, 1))
        ]
        uv = [(u0, v0), (u1, v0), (u1, v1), (u0, v1)]
        meshes.append(
            TriangleMesh(
                np.array(corners),
                np.tile(normal, (4, 1)),
                np.array(uv, float),
                np.array([[0, 1, 2], [0, 2, 3]]),
            )
        )
    return merge_meshes(meshes)


def deformed_sphere(radius_of, stacks: int = 18, slices: int = 32) -> TriangleMesh:
    """A star-shaped closed surface about the origin: the point in direction d (polar angle
    theta from -z, azimuth phi from +x) lies ``radius_of(theta, phi) * d``.

    Args:
        radius_of: vectorised (theta, phi) -> radius (m), theta in [0, pi] from the bottom
            pole.
        stacks, slices: vertices from pole to pole (less one) and around.

    Returns:
        The mesh; u = phi / 2 pi, v = theta / pi; normals from the surface's tangents.
    """
    theta = np.linspace(0.0, np.pi, stacks + 1)
    phi = np.linspace(0.0, 2 * np.pi, slices + 1)

    def points(t, p):
        d = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), -np.cos(t)], axis=-1)
        return radius_of(t, p)[..., None] * d

    t, p = np.meshgrid(theta, phi, indexing="ij")
    vertices = points(t, p)
    eps = 1e-5
    dt = points(t + eps, p) - points(t - eps, p)
    dp = points(np.clip(t, eps, np.pi - eps), p + eps) - points(
        np.clip(t, eps, np.pi - eps), p - eps
    )
    normals = _unit(np.cross(dp, dt))
    normals[0, :] = (0.0, 0.0, -1.0)
    normals[-1, :] = (0.0, 0.0, 1.0)
    uv = np.stack([p / (2 * np.pi), t / np.pi], axis=-1)
    vertices, normals = vertices.reshape(-1, 3), normals.reshape(-1, 3)
    triangles = _grid_triangles(stacks + 1, slices + 1)
    return TriangleMesh(vertices, normals, uv.reshape(-1, 2), _without_slivers(vertices, triangles))


def convex_hull(points, flat: np.ndarray | None = None) -> np.ndarray:
    """The triangles (m, 3) of the convex hull of `points` (n, 3), outward, by trying every
    triple (for the few tens of points of a shape; the points must be in general position but
    for those of `flat`).

    Args:
        points: shape (n, 3).
        flat: indices of points that lie in one plane and form a convex polygon in the order
            given (e.g. a flat bottom): their face is triangulated as a fan, and no other face
            is made of three of them.
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    flat_set = set() if flat is None else {int(i) for i in flat}
    i, j, k = np.array(
        [(i, j, k) for i in range(n) for j in range(i + 1, n) for k in range(j + 1, n)]
    ).T
    normal = np.cross(p[j] - p[i], p[k] - p[i])
    side = np.einsum("tc,nc->tn", normal, p) - np.einsum("tc,tc->t", normal, p[i])[:, None]
    scale = np.linalg.norm(normal, axis=1)[:, None] * np.ptp(p, axis=0).max()
    tol = 1e-9 * scale
    below, above = np.all(side <= tol, axis=1), np.all(side >= -tol, axis=1)
    keep = (below | above) & (scale[:, 0] > 0)
    if flat_set:
        keep &= ~(
            np.isin(i, list(flat_set)) & np.isin(j, list(flat_set)) & np.isin(k, list(flat_set))
        )
    tris = np.stack([i, j, k], 1)[keep]
    tris[above[keep] & ~below[keep]] = tris[above[keep] & ~below[keep]][:, [0, 2, 1]]
    if flat_set:
        ring = np.asarray(flat, dtype=int)
        fan = np.stack([np.full(len(ring) - 2, ring[0]), ring[1:-1], ring[2:]], 1)
        centre = p.mean(axis=0)
        a, b, c = p[fan[0, 0]], p[fan[0, 1]], p[fan[0, 2]]
        if np.dot(np.cross(b - a, c - a), a - centre) < 0:
            fan = fan[:, ::-1]
        tris = np.vstack([tris, fan])
    return tris


def hull_mesh(points, triangles, uv_of) -> TriangleMesh:
    """A flat-shaded mesh of hull faces: each triangle its own three vertices and face normal.

    Args:
        points: shape (n, 3).
        triangles: outward triangles (m, 3), e.g. from `convex_hull`.
        uv_of: (k, 3) positions -> (k, 2) texture coordinates.
    """
    p = np.asarray(points, dtype=float)[np.asarray(triangles).ravel()]
    a, b, c = p[0::3], p[1::3], p[2::3]
    normals = np.repeat(_unit(np.cross(b - a, c - a)), 3, axis=0)
    return TriangleMesh(p, normals, uv_of(p), np.arange(len(p)).reshape(-1, 3))


def mass_properties(mesh: TriangleMesh) -> tuple[float, np.ndarray, np.ndarray]:
    """(volume m^3, centre of mass (3,), inertia (3, 3) about it at unit density, kg m^2 per
    kg/m^3) of the solid a closed outward mesh bounds (the divergence theorem over tetrahedra
    from the origin)."""
    v = mesh.vertices[mesh.triangles]
    a, b, c = v[:, 0], v[:, 1], v[:, 2]
    det = np.einsum("ij,ij->i", a, np.cross(b, c))
    volume = det.sum() / 6.0
    com = (det[:, None] * (a + b + c)).sum(axis=0) / (24.0 * volume)
    s = a + b + c
    second = (
        np.einsum("t,ti,tj->ij", det, a, a)
        + np.einsum("t,ti,tj->ij", det, b, b)
        + np.einsum("t,ti,tj->ij", det, c, c)
        + np.einsum("t,ti,tj->ij", det, s, s)
    ) / 120.0
    inertia_o = np.trace(second) * np.eye(3) - second
    inertia = inertia_o - volume * (com @ com * np.eye(3) - np.outer(com, com))
    return float(volume), com, inertia


def circle_polygon(radius: float, centre=(0.0, 0.0), sides: int = 24) -> np.ndarray:
    """A regular polygon that contains the circle (its edges touch it), shape (sides, 2)."""
    a = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    r = radius / np.cos(np.pi / sides)
    return np.stack([centre[0] + r * np.cos(a), centre[1] + r * np.sin(a)], axis=1)


def _turn(o, a, b) -> float:
    """(a - o) x (b - o): > 0 where o -> a -> b turns counter-clockwise."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convex_polygon(points) -> np.ndarray:
    """The convex hull of (x, y) points (m, taken to 1 nm), counter-clockwise, shape (k, 2)
    (monotone chain)."""
    p = sorted({(float(x), float(y)) for x, y in np.round(np.asarray(points, dtype=float), 9)})

    def half(points):
        chain = []
        for q in points:
            while len(chain) >= 2 and _turn(chain[-2], chain[-1], q) <= 0:
                chain.pop()
            chain.append(q)
        return chain[:-1]

    return np.array(half(p) + half(p[::-1]))


def rectangle_polygon(x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    """The rectangle [x0, x1] x [y0, y1], shape (4, 2)."""
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def _numbers(rows: np.ndarray, decimals: int) -> list[str]:
    rows = np.round(rows, decimals) + 0.0  # + 0.0: no negative zeros
    return [" ".join(f"{x:.{decimals}f}" for x in row) for row in rows]


def obj_text(name: str, mesh: TriangleMesh) -> str:
    """Wavefront OBJ text of `mesh` as object `name`, without a material library (the SDF gives
    the texture and its tint): positions to 0.1 mm, texture coordinates, normals."""
    lines = [
        "# generated by rgb2dmp.diagrams.grasp.everyday_shapes",
        f"o {name}",
        *(f"v {row}" for row in _numbers(mesh.vertices, 4)),
        *(f"vt {row}" for row in _numbers(mesh.uv, 4)),
        *(f"vn {row}" for row in _numbers(mesh.normals, 3)),
        *("f " + " ".join(f"{i}/{i}/{i}" for i in tri + 1) for tri in mesh.triangles),
    ]
    return "\n".join(lines) + "\n"
