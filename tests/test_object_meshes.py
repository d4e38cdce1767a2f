"""The everyday-object library of the dense clutter: the mesh building blocks measure what they
bound, the committed library regenerates byte for byte, every family's files are there and
well formed, its footprint holds its geometry, its mass is realistic, and textures and tints
show in a render."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    MakeRenderEngineVtk,
    ReadObjToTriangleSurfaceMesh,
    RenderCameraCore,
    RenderEngineVtkParams,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo

from rgb2dmp.diagrams.grasp import object_library
from rgb2dmp.diagrams.grasp.everyday_shapes import (
    BOOK_MODULUS_RANGE,
    DENSE_KINDS,
    MODULUS_RANGE,
    SCALE_RANGE,
    draw_everyday_shape,
    everyday_link_body,
    families_of,
)
from rgb2dmp.diagrams.grasp.object_library import EVERYDAY_DIR, family_model, library_files
from rgb2dmp.diagrams.grasp.object_meshes import (
    box_mesh,
    convex_hull,
    deformed_sphere,
    hull_mesh,
    lathe,
    mass_properties,
    tube,
)
from rgb2dmp.diagrams.grasp.shape_families import FAMILIES, family
from rgb2dmp.system.errors import InputError


def _outward(mesh) -> float:
    """The share of vertex normals pointing away from the mesh's centroid."""
    centre = mesh.vertices.mean(axis=0)
    return float(np.mean(np.einsum("ij,ij->i", mesh.normals, mesh.vertices - centre) > 0))


def test_closed_meshes_give_the_volume_centre_and_inertia_of_their_solid():
    r, h = 0.04, 0.1
    cylinder = lathe([(0, 0), (r, 0), (r, h), (0, h)], 96, corners=(1, 2))
    volume, com, inertia = mass_properties(cylinder)
    assert volume == pytest.approx(np.pi * r * r * h, rel=2e-3)
    np.testing.assert_allclose(com, [0, 0, h / 2], atol=1e-9)
    np.testing.assert_allclose(
        np.diag(inertia) / volume, [(3 * r * r + h * h) / 12] * 2 + [r * r / 2], rtol=3e-3
    )
    box = box_mesh((0.1, 0.06, 0.2), [(0, 0, 1, 1)] * 6)
    volume, com, inertia = mass_properties(box)
    assert volume == pytest.approx(0.1 * 0.06 * 0.2)
    np.testing.assert_allclose(com, [0, 0, 0.1], atol=1e-12)
    np.testing.assert_allclose(
        np.diag(inertia) / volume,
        np.array([0.06**2 + 0.2**2, 0.1**2 + 0.2**2, 0.1**2 + 0.06**2]) / 12,
    )
    sphere = deformed_sphere(lambda t, p: np.full(np.shape(t), 0.05), 32, 64)
    volume, _, inertia = mass_properties(sphere)
    assert volume == pytest.approx(4 / 3 * np.pi * 0.05**3, rel=5e-3)
    np.testing.assert_allclose(np.diag(inertia) / volume, [0.4 * 0.05**2] * 3, rtol=1e-2)
    handle = tube(np.stack([np.linspace(0, 0.1, 20), np.zeros(20)], 1), 0.01, 0.005, around=48)
    assert mass_properties(handle)[0] == pytest.approx(np.pi * 0.01 * 0.005 * 0.1, rel=5e-3)
    for mesh in (cylinder, box, sphere, handle):
        assert _outward(mesh) > 0.95


def test_the_convex_hull_holds_every_point_and_its_flat_bottom_is_one_face():
    rng = np.random.default_rng(3)
    ring = np.stack(
        [np.cos(a := np.linspace(0, 2 * np.pi, 8, endpoint=False)), np.sin(a), 0 * a], 1
    )
    points = np.vstack([ring, rng.normal(size=(14, 3)) * [1, 1, 0.5] + [0, 0, 1.2]])
    triangles = convex_hull(points, flat=np.arange(8))
    mesh = hull_mesh(points, triangles, lambda p: p[:, :2])
    normals = mesh.normals[::3]
    a = mesh.vertices[::3]
    # Every point lies on or behind every face's plane.
    assert np.all(
        np.einsum("fc,pc->fp", normals, points) - np.einsum("fc,fc->f", normals, a)[:, None] < 1e-9
    )
    assert mass_properties(mesh)[0] > 0
    bottom = [t for t in triangles if set(t) <= set(range(8))]
    assert len(bottom) == 6 and np.all(
        normals[[i for i, t in enumerate(triangles) if set(t) <= set(range(8))]][:, 2] < -0.999
    )


def test_regenerating_the_library_gives_the_committed_files_byte_for_byte(tmp_path, capsys):
    committed = {path.name: path.read_bytes() for path in EVERYDAY_DIR.iterdir()}
    regenerated = library_files()
    assert sorted(regenerated) == sorted(committed), "stale or missing files"
    differ = sorted(name for name, data in regenerated.items() if committed[name] != data)
    assert not differ, f"{differ} differ: run python -m rgb2dmp.diagrams.grasp.object_library"
    assert sum(len(data) for data in committed.values()) < 4e6
    # The command writes the same files and names each.
    assert object_library.main([str(tmp_path / "again")]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed == [str(tmp_path / "again" / name) for name in sorted(committed)]
    assert all((tmp_path / "again" / n).read_bytes() == committed[n] for n in committed)
    (tmp_path / "file").write_text("")
    with pytest.raises(SystemExit) as exit_info:
        object_library.main([str(tmp_path / "file")])
    assert exit_info.value.code == 2
    assert "folder: expected a folder" in capsys.readouterr().err.splitlines()[-1]
    with pytest.raises(InputError, match="family: expected one of"):
        family("mug_of_tea")


def test_every_kind_has_several_seen_shapes_and_a_held_out_one():
    assert len({f.name for f in FAMILIES}) == len(FAMILIES)
    for kind in DENSE_KINDS:
        assert len(families_of([kind], "seen")) >= 3 + (kind in ("mug", "box", "ball")), kind
        assert len(families_of([kind], "unseen")) >= 1, kind
    generators = {f.generator for f in families_of(["ball"], "seen")}
    assert generators == {"ball", "fruit"}  # spheres and fruit-like shapes
    assert {
        f.param("fruit") for f in families_of(["ball"], "unseen") if f.generator == "fruit"
    } == {"lemon"}


def _part_points(part) -> np.ndarray:
    """Points (k, 3) of a visual's or collision's surface in O at scale 1: a mesh's vertices,
    a primitive's corners or rims."""
    if part.geometry in ("mesh", "convex"):
        return np.array(
            ReadObjToTriangleSurfaceMesh(str(EVERYDAY_DIR / f"{part.mesh}.obj")).vertices()
        )
    size = np.array(part.size, dtype=float)
    if part.geometry == "box":
        unit = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        half = size / 2
    else:
        a = np.linspace(0, 2 * np.pi, 36, endpoint=False)
        unit = np.array([[np.cos(t), np.sin(t), z] for t in a for z in (-1, 0, 1)])
        unit[:, :2] *= np.sqrt(1 - unit[:, 2:] ** 2) if part.geometry != "cylinder" else 1
        if part.geometry == "cylinder":
            half = np.array([size[0], size[0], size[1] / 2])
        else:
            half = np.broadcast_to(size, (3,))  # a sphere's radius, an ellipsoid's axes
    rotation = object_library._rotation(part.rpy)
    return (unit * half) @ rotation.T + np.array(part.xyz)


@pytest.mark.parametrize("name", [f.name for f in FAMILIES])
def test_every_family_s_files_are_there_and_its_footprint_holds_its_geometry(name):
    model = family_model(name)
    points = []
    for part in (*model.visuals, *model.collisions):
        if part.geometry in ("mesh", "convex"):
            text = (EVERYDAY_DIR / f"{part.mesh}.obj").read_text()
            assert "\nvt " in text and "\nvn " in text and "mtllib" not in text
        points.append(_part_points(part))
        for k in range(getattr(part, "textures", 0)):
            assert (EVERYDAY_DIR / f"{part.texture}_{k}.png").is_file()
    points = np.vstack(points)
    assert points[:, 2].min() >= -1e-4 and points[:, 2].max() <= model.height + 1e-3
    # Each point's (x, y) lies in some footprint polygon (1 mm of tolerance).
    inside = np.zeros(len(points), bool)
    for poly in model.footprint:
        edge = np.roll(poly, -1, axis=0) - poly
        rel = points[:, None, :2] - poly[None]
        cross = edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]
        inside |= np.all(cross / np.linalg.norm(edge, axis=1) >= -1e-3, axis=1)
    assert inside.all(), f"{name}: {points[~inside][:3]} outside the footprint"


@pytest.mark.parametrize("name", [f.name for f in FAMILIES])
def test_masses_frictions_and_densities_are_realistic(name):
    f, model = family(name), family_model(name)
    rng = np.random.default_rng(0)
    for _ in range(5):
        shape = draw_everyday_shape(rng, f)
        assert SCALE_RANGE[0] <= shape.scale <= SCALE_RANGE[1]
        assert f.mass[0] * shape.scale**3 <= shape.mass <= f.mass[1] * shape.scale**3
        assert 0.03 <= shape.mass <= 1.3 and 0.3 <= shape.friction <= 0.9
        low, high = BOOK_MODULUS_RANGE if f.kind == "book" else MODULUS_RANGE
        assert low <= shape.modulus <= high
    # Of the collision solid: card and hollow ceramic to fruit, full cartons and stone.
    assert 150 <= np.mean(f.mass) / model.volume <= 3000, np.mean(f.mass) / model.volume
    np.testing.assert_allclose(model.inertia_per_kg, model.inertia_per_kg.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(model.inertia_per_kg) > 0)
    assert 0 < model.com[2] < model.height


def _sdf(links: list[str]) -> str:
    return (
        '<?xml version="1.0"?><sdf version="1.9" xmlns:drake="http://drake.mit.edu">'
        '<model name="shapes">' + "".join(links) + "</model></sdf>"
    )


def _render_from_side(sdf: str) -> np.ndarray:
    """A 160 x 120 colour render of `sdf`'s free bodies at their poses from (-0.5, 0, 0.05),
    looking along +x (image right = -y)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
    Parser(plant).AddModelsFromString(sdf, "sdf")
    plant.Finalize()
    context = builder.Build().CreateDefaultContext()
    camera = ColorRenderCamera(
        RenderCameraCore(
            "vtk", CameraInfo(160, 120, 0.5), ClippingRange(0.01, 5.0), RigidTransform()
        )
    )
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    R_WC = RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
    X_WC = RigidTransform(R_WC, [-0.5, 0.0, 0.05])
    return (
        query.RenderColorImage(camera, scene_graph.world_frame_id(), X_WC).data[..., :3].astype(int)
    )


def test_a_printed_box_shows_its_print_and_a_glazed_mug_its_drawn_colour():
    rng = np.random.default_rng(1)
    box = draw_everyday_shape(rng, family("box_tea"))
    mug = draw_everyday_shape(rng, family("mug_classic"))
    red = dataclasses.replace(mug, colours=(("glaze", (0.8, 0.1, 0.1)),))
    blue = dataclasses.replace(mug, colours=(("glaze", (0.1, 0.2, 0.8)),))
    links = [
        f'<link name="{n}"><pose>0 {y} 0 0 0 {yaw}</pose>{everyday_link_body(s)}</link>'
        for n, s, y, yaw in (
            ("box", box, 0.09, 0.0),
            ("red", red, 0.0, 3.0),
            ("blue", blue, -0.09, 3.0),
        )
    ]
    image = _render_from_side(_sdf(links))
    # Image columns: the box on the left (world +y), the blue mug on the right.
    thirds = [image[40:100, c : c + 30].reshape(-1, 3) for c in (20, 65, 110)]
    box_pixels, red_pixels, blue_pixels = thirds
    assert len({tuple(p // 16) for p in box_pixels}) > 12 and box_pixels.std(axis=0).max() > 25
    assert red_pixels.mean(0)[0] > 2 * red_pixels.mean(0)[2]
    assert blue_pixels.mean(0)[2] > 2 * blue_pixels.mean(0)[0]
