"""The mock-up vine: dense artificial ivy over grape bunches, canes and wires, a folded sheet.

Modelled on the paper's mock-up (the real set's images): dozens of ivy leaves of several sizes
and shades over the whole view, 1-4 bunches hanging from a cane, woody canes and wires across
the frame, aluminium frame posts at the sides and a white sheet with folds behind. World W, z
up, metres; the default camera at (-0.68, 0, 1.0) looks along +x (image x = world -y).

Depths (x, towards the sheet): the tool's task plane at ``task_plane_x`` (-0.05); the leaves the
tool can reach hang there, 1 mm apart (the target's occluders nearest it); the cane the
bunches hang from at x = -0.005, the stems and bunches at x = 0; further canes and wires behind
the stems (x 0.012-0.04); the posts at x = 0.045; the sheet's mean plane at x = 0.085.

Leaves come in two kinds:

- ``leaf_<k>``: a leaf in the tool's reach (its blade within REACH_RADIUS of the target stem,
  at the task plane): a blade on a springy petiole, two bodies: ``leaf_<k>_petiole`` on the
  revolute joint ``leaf_<k>_bend`` (axis world +x at the attachment, bending in the task
  plane) and the blade ``leaf_<k>`` on ``leaf_<k>_twist`` (axis along the petiole, turning the
  blade out of the plane). Both joints carry springs whose references balance gravity at the
  pose written (q = 0), damping and limits; the blade has a 24 mm collision box across the
  plane. A chain of rigid bodies rather than a deformable leaf: on these cores one coarse FEM
  leaf alone runs at about real time, where a dozen such chains beside the arms cost a few
  per cent of a step (../VINE.md figures; `benchmarks/episode.py` measures the scene).
- every other leaf is visual geometry of ``base`` (no joint, no collision): out of reach it
  never moves, and it costs only its triangles to render. Such leaves stay out of the reach
  disc in front of the stems, so nothing the tool cannot move hides the target stem.

Every vine body is in the collision filter group ``vine`` that ignores itself. A scene's
lights (a camera headlight and a world key light, drawn from the seed) go to the camera's
renderer through ``VineScene.lights``.

Generation is two steps as for the sparse vine: `draw_mockup_layout` makes every random choice
into a frozen `MockupLayout` (`ivy_drawing`; the dataclasses, constants and leaf geometry in
`ivy_layout`); `write_mockup_sdf` writes it (`ivy_sdf`). `make_mockup_scene` composes them.
"""

from __future__ import annotations

import numpy as np

from rgb2dmp.diagrams.station import sdf_text
from rgb2dmp.diagrams.unveil.ivy_drawing import (
    draw_mockup_layout,
)
from rgb2dmp.diagrams.unveil.ivy_layout import (
    CHAIN_SPACING,
    MAX_CHAIN_LEAVES,
    MODEL_NAME,
    PETIOLE_MASS,
    REACH_RADIUS,
    CaneLayout,
    IvyLeafLayout,
    LightLayout,
    MockupLayout,
    blade_centre_W,
)
from rgb2dmp.diagrams.unveil.ivy_meshes import (
    ivy_leaf_width,
)
from rgb2dmp.diagrams.unveil.ivy_sdf import (
    leaf_name,
    write_mockup_sdf,
)
from rgb2dmp.diagrams.unveil.vine_config import (
    Leaf,
    VineScene,
    VineSceneConfig,
    checked_config,
    stem_record,
)

__all__ = [
    "CHAIN_SPACING",
    "MAX_CHAIN_LEAVES",
    "REACH_RADIUS",
    "blade_centre_W",
    "CaneLayout",
    "IvyLeafLayout",
    "LightLayout",
    "MockupLayout",
    "draw_mockup_layout",
    "make_mockup_scene",
    "write_mockup_sdf",
]


# --------------------------------------------------------------------------- the scene


def _leaf(k: int, leaf: IvyLeafLayout) -> Leaf:
    name = leaf_name(k)
    return Leaf(
        body_name=name,
        joint_name=f"{name}_bend",
        hinge_W=np.array(leaf.attach_W),
        length=leaf.length + leaf.petiole_length,
        width=ivy_leaf_width(leaf.shape) * leaf.length,
        rest_tilt=leaf.hang,
        mass=leaf.mass + PETIOLE_MASS,
        stiffness=leaf.bend_stiffness,
        damping=leaf.bend_damping,
        spring_reference=leaf.bend_reference,
        blade_centre_W=blade_centre_W(leaf),
        occludes=leaf.occludes,
        body_names=(f"{name}_petiole", name),
        joint_names=(f"{name}_bend", f"{name}_twist"),
    )


def make_mockup_scene(seed: int, config: VineSceneConfig | None = None) -> VineScene:
    """Generates a mock-up vine scene: `draw_mockup_layout`, then `write_mockup_sdf`.

    Returns:
        The scene; its ``leaves`` are the leaves on chains (the ones the tool can move),
        ``branch_points_W`` the bunches' cane, ``lights`` the renderer's lights.

    Raises:
        ValueError: a bad seed or config field (the message names it).
    """
    seed = sdf_text.check_seed(seed)
    config = checked_config(config)
    layout = draw_mockup_layout(seed, config)
    chains = [leaf for leaf in layout.leaves if leaf.chain]
    return VineScene(
        seed=seed,
        config=config,
        sdf=write_mockup_sdf(layout),
        model_name=MODEL_NAME,
        task_plane_point_W=np.array([config.task_plane_x, 0.0, 1.0]),
        task_plane_normal_W=np.array([-1.0, 0.0, 0.0]),
        stems=[stem_record(i, bunch) for i, bunch in enumerate(layout.bunches)],
        leaves=[_leaf(k, leaf) for k, leaf in enumerate(chains)],
        target_index=layout.target_index,
        background=config.background,
        texture_path=layout.texture_path,
        branch_points_W=np.array(layout.cane.points_W),
        lights=tuple(light.parameter() for light in layout.lights),
    )
