"""The grasp demonstrator's approach: no neighbour between the open fingers on the way in, the
wider turn where none is free, the most clearance where every approach scoops one."""

import dataclasses

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from rgb2dmp.diagrams.clutter_scene import ClutterSceneConfig, MakeClutterScene
from rgb2dmp.diagrams.grasp_policies import (
    FINGER_REACH,
    JAW_HALF_OPENING,
    MAX_YAW_DEG,
    PUSH_RUN,
    WIDE_YAW_DEG,
    DemonstratorGrasp,
)
from rgb2dmp.diagrams.grasp_task import GraspScenario, GraspSpec, TargetKind

BASE_XY = np.array([-0.55, 0.0])
"""The tool arm's base (scenarios/clutter.yaml): the arm's direction to the target is world +x."""

TARGET_XY = np.array([0.05, 0.0])


def _Scene(kind: str, neighbour_angles_deg, distance: float = 0.10, target_yaw: float = 0.0):
    """Seed 120007's objects (8): a target of `kind` at TARGET_XY and neighbours at `distance`
    (m) from it in the given directions (deg from world +x), the rest 0.3 m out."""
    scene = MakeClutterScene(120007, ClutterSceneConfig(num_objects=(8, 8), target_kind=kind))
    z = scene.table_top_z
    others = [o for o in scene.objects if o.name != scene.target_name]
    assert len(others) >= len(neighbour_angles_deg)
    objects = [
        dataclasses.replace(
            scene.target, pose=RigidTransform(RollPitchYaw(0, 0, target_yaw), [*TARGET_XY, z])
        )
    ]
    far = [(0.05 + 0.3 * np.cos(a), 0.3 * np.sin(a)) for a in np.linspace(0, 2 * np.pi, 13)[:-1]]
    for i, item in enumerate(others):
        if i < len(neighbour_angles_deg):
            a = np.deg2rad(neighbour_angles_deg[i])
            xy = TARGET_XY + distance * np.array([np.cos(a), np.sin(a)])
        else:
            xy = far[i]
        objects.append(dataclasses.replace(item, pose=RigidTransform([*xy, z])))
    return dataclasses.replace(scene, objects=objects)


def _Scooped(scene, yaw: float) -> list[str]:
    """Names of the objects whose centres lie between the open fingers on the way in."""
    a = np.array([np.cos(yaw), np.sin(yaw)])
    n = np.array([-a[1], a[0]])
    start = scene.target.footprint_radius + PUSH_RUN
    c = scene.target.pose.translation()[:2]
    names = []
    for item in scene.objects:
        d = item.pose.translation()[:2] - c
        if item.name != scene.target_name and -start - FINGER_REACH < d @ a < 0:
            if abs(d @ n) < JAW_HALF_OPENING:
                names.append(item.name)
    return names


def _Yaw(scene) -> float:
    path, yaws = DemonstratorGrasp(scene, BASE_XY)
    assert np.all(yaws == yaws[0])
    a = np.array([np.cos(yaws[0]), np.sin(yaws[0])])
    c = scene.target.pose.translation()[:2]
    # The straight path ends with the target between the pads, along its yaw.
    np.testing.assert_allclose(
        (path[-1, :2] - path[0, :2]) @ a, np.linalg.norm(path[-1, :2] - path[0, :2])
    )
    assert np.linalg.norm(path[-1, :2] - c) == pytest.approx(0.0425, abs=1e-9)
    return float(np.degrees(np.angle(np.exp(1j * yaws[0]))))


@pytest.mark.parametrize("seed", [120009, 120047])
def test_the_approach_carries_no_neighbour_into_the_jaws_where_one_can(seed):
    # Demo scenes (a can, a ball) whose most-clearance approach within 70 degrees would carry a
    # neighbour into the jaws while another approach in that range carries none.
    scenario = GraspScenario(GraspSpec(seed, TargetKind(seed, None)))
    scene = MakeClutterScene(scenario.scene_seed, scenario.clutter_scene)
    assert scenario.tool_arm.X_WB.GetDeterministicValue().translation()[:2] == pytest.approx(
        BASE_XY
    )
    assert any(_Scooped(scene, np.deg2rad(y)) for y in np.arange(-70.0, 70.1, 10.0))
    yaw = _Yaw(scene)
    assert not _Scooped(scene, np.deg2rad(yaw))
    d = scene.target.pose.translation()[:2] - BASE_XY
    assert abs(yaw - np.degrees(np.arctan2(d[1], d[0]))) <= MAX_YAW_DEG + 1e-9


def test_it_turns_wider_only_where_no_nearer_approach_is_free():
    # Neighbours behind the target at 130, 180 and 230 degrees block every approach within 70
    # degrees of the arm's (each the fingers' 110 mm at 0.1 m: +-33 degrees).
    scene = _Scene("can", [130.0, 180.0, 230.0])
    assert all(_Scooped(scene, np.deg2rad(y)) for y in np.arange(-70.0, 70.1, 10.0))
    yaw = _Yaw(scene)
    assert MAX_YAW_DEG < abs(yaw) <= WIDE_YAW_DEG
    assert not _Scooped(scene, np.deg2rad(yaw))


def test_where_every_approach_scoops_it_keeps_the_most_clearance_within_the_near_range():
    scene = _Scene("can", [130.0, 180.0, 230.0, 90.0, -90.0])
    wide = np.arange(-WIDE_YAW_DEG, WIDE_YAW_DEG + 0.1, 10.0)
    assert all(_Scooped(scene, np.deg2rad(y)) for y in wide)
    yaw = _Yaw(scene)
    assert abs(yaw) <= MAX_YAW_DEG
    assert yaw % 10.0 == pytest.approx(0.0, abs=1e-9) or yaw % 10.0 == pytest.approx(10.0)


@pytest.mark.parametrize("box_yaw_deg", [0.0, 35.0, 80.0])
def test_a_box_is_approached_along_one_of_its_axes(box_yaw_deg):
    scene = _Scene("box", [180.0], target_yaw=np.deg2rad(box_yaw_deg))
    yaw = _Yaw(scene)
    off = (yaw - box_yaw_deg) % 90.0
    assert min(off, 90.0 - off) == pytest.approx(0.0, abs=1e-6)
    assert not _Scooped(scene, np.deg2rad(yaw))
