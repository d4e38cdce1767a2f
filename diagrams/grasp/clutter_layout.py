"""The drawn clutter table, shared by the sparse (`rgb2dmp.diagrams.grasp.scene`) and the dense
(`rgb2dmp.diagrams.grasp.dense_layout`) scene families: the frozen layout a draw makes and the
table's placement area (world W, z up, metres).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "CLUTTERS",
    "ClutterLayout",
    "DROP",
    "EDGE_MARGIN",
    "OBJECT_GAP",
    "ObjectLayout",
    "TABLE_SIZE_XY",
    "TableLayout",
    "placement_area",
    "rounded_pose",
]

CLUTTERS = ("sparse", "dense")
"""The clutter families (``ClutterSceneConfig.clutter``): the sparse primitives of
`scene`, the dense everyday objects of `dense_layout`."""
TABLE_SIZE_XY = (0.60, 1.00)
"""(depth along x, width along y) of the table top (m)."""
EDGE_MARGIN = 0.04
"""Objects stand at least this far inside the table top's edges (m)."""
OBJECT_GAP = 0.008
"""The least gap between two objects' footprints as placed in a sparse scene (m)."""
DROP = 0.001
"""Height of an object's bottom above what it stands on as placed (m)."""


@dataclass(frozen=True)
class ObjectLayout:
    """One object as drawn: its name, shape and upright pose.

    Attributes:
        name: Body name (also the SDF link name).
        shape: Its shape and material: a sparse scene's `scene.ObjectShape` (a primitive) or a
            dense scene's `everyday_shapes.EverydayShape` (a library shape).
        pose: (x, y, z, yaw) of X_WO (m, rad; world, upright), rounded to 1e-6 as the SDF
            writes it.
    """

    name: str
    shape: object
    pose: tuple[float, float, float, float]


@dataclass(frozen=True)
class TableLayout:
    """The table: its top's upper face is the plane z = ``top_z`` (m), centred at
    (``centre_x``, 0) (m, world), TABLE_SIZE_XY wide, on four legs over a floor at z = 0."""

    centre_x: float
    top_z: float


@dataclass(frozen=True)
class ClutterLayout:
    """Everything a draw makes for one scene; `scene.write_clutter_sdf` writes it.

    Attributes:
        table: The table.
        objects: The objects; ``objects[0]`` is the target.
    """

    table: TableLayout
    objects: tuple[ObjectLayout, ...]

    @property
    def target_kind(self) -> str:
        """The target's kind, one of TARGET_KINDS."""
        return self.objects[0].shape.kind


def placement_area(cx: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """(x range, y range) of the table top centred at x = `cx` less its edge margin (m)."""
    depth, width = TABLE_SIZE_XY
    return (
        (cx - depth / 2 + EDGE_MARGIN, cx + depth / 2 - EDGE_MARGIN),
        (-width / 2 + EDGE_MARGIN, width / 2 - EDGE_MARGIN),
    )


def rounded_pose(x: float, y: float, z: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, yaw) rounded to 1e-6 as the SDF writes them."""
    return tuple(round(float(v), 6) for v in (x, y, z, yaw))
