"""Writing the mock-up vine's SDF from its layout, without randomness (`write_mockup_sdf`; the
scene is described in `rgb2dmp.diagrams.unveil.ivy_scene`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.math import RollPitchYaw

from rgb2dmp.diagrams.station import sdf_text
from rgb2dmp.diagrams.unveil.ivy_layout import (
    BEND_LIMIT,
    BLADE_BOX_THICKNESS,
    BOARD_SIZE_YZ,
    CLAMP_RGBA,
    MODEL_NAME,
    PETIOLE_MASS,
    PETIOLE_RADIUS,
    PETIOLE_RGBA,
    POST_RGBA,
    POST_X,
    SHEET_CENTRE_Z,
    SHEET_X,
    TWIST_LIMIT,
    CaneLayout,
    IvyLeafLayout,
    MockupLayout,
    blade_moments,
    blade_origin_W,
    blade_rotation,
    centroid_B,
    petiole_rotation,
)
from rgb2dmp.diagrams.unveil.ivy_meshes import (
    ivy_leaf_meshes,
    ivy_leaf_width,
    sheet_mesh,
)
from rgb2dmp.diagrams.unveil.vine_parts import (
    BARK_RGBA,
    bunch_link,
    collision_filter_group,
    cylinder_between,
    stem_link,
    weld,
)

# --------------------------------------------------------------------------- writing


def leaf_name(k: int) -> str:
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
        f"{name}_petiole", attach, blade_origin_W(leaf), PETIOLE_RADIUS, PETIOLE_RGBA
    )
    rpy = RollPitchYaw(blade_rotation(leaf)).vector()
    return xml + _mesh_visuals(
        name, leaf.shape, leaf.length, sdf_text.pose(blade_origin_W(leaf), rpy)
    )


def _petiole_link(name: str, leaf: IvyLeafLayout) -> str:
    """The petiole link in frame L (origin at the attachment)."""
    p = leaf.petiole_length
    i = PETIOLE_MASS * p**2 / 12
    body = sdf_text.inertial(PETIOLE_MASS, (0, 0, -p / 2), i, i, PETIOLE_MASS * 1e-6)
    body += cylinder_between("petiole", (0, 0, 0), (0, 0, -p), PETIOLE_RADIUS, PETIOLE_RGBA)
    pose = sdf_text.pose(leaf.attach_W, (leaf.hang, 0.0, 0.0))
    return f'<link name="{name}_petiole">{pose}{body}</link>'


def _blade_link(name: str, leaf: IvyLeafLayout) -> str:
    """The blade link in frame B: inertia at the centroid, meshes and the collision box."""
    centre = centroid_B(leaf.shape, leaf.length)
    body = sdf_text.inertial(leaf.mass, centre, *blade_moments(leaf.shape, leaf.length, leaf.mass))
    body += _mesh_visuals(name, leaf.shape, leaf.length, sdf_text.pose((0, 0, 0)))
    width = ivy_leaf_width(leaf.shape) * leaf.length
    body += sdf_text.collision(
        "blade",
        sdf_text.pose(centre),
        sdf_text.box((BLADE_BOX_THICKNESS, 0.8 * width, 0.95 * leaf.length)),
        leaf.friction,
    )
    pose = sdf_text.pose(blade_origin_W(leaf), RollPitchYaw(blade_rotation(leaf)).vector())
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
    twist_axis = petiole_rotation(leaf.hang).multiply(np.array([0.0, 0.0, 1.0]))
    return [
        _petiole_link(name, leaf),
        _spring_joint(
            f"{name}_bend",
            "base",
            f"{name}_petiole",
            (1.0, 0.0, 0.0),
            BEND_LIMIT,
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
            TWIST_LIMIT,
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
            POST_RGBA,
        )
        for j, z in enumerate((layout.top_bar_z, 0.84)):
            xml += sdf_text.visual(
                f"clamp_{i}_{j}",
                sdf_text.pose((POST_X - 0.01, y, z)),
                sdf_text.box((0.03, 0.05, 0.04)),
                CLAMP_RGBA,
            )
    span = abs(layout.post_ys[0] - layout.post_ys[1]) + 0.06
    xml += sdf_text.visual(
        "top_bar",
        sdf_text.pose((POST_X - 0.005, sum(layout.post_ys) / 2, layout.top_bar_z)),
        sdf_text.box((0.02, span, 0.02)),
        POST_RGBA,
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
        name = leaf_name(k)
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
