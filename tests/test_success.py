"""The success metric: visible fraction of the target stem, from the station's camera.

Station contexts are set by hand (leaf hinge angles, tool arm joints); nothing is simulated.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform

from rgb2dmp.diagrams.station.arm_models import SolveArmIk
from rgb2dmp.diagrams.station.scenario import load_scenario
from rgb2dmp.diagrams.station.station import MakeStation
from rgb2dmp.diagrams.station.viewpoint import plane_rotation
from rgb2dmp.diagrams.unveil.success import (
    MeasureStemVisibility,
    label_image_array,
    target_from_image,
    visible_fraction,
)

# Seed 0 has two bunches (target and a neighbour); seed 3 has one.
SEEDS = (0, 3)


@pytest.fixture(scope="module", params=SEEDS)
def station(request):
    return MakeStation(load_scenario("unveil", overrides=f"{{scene_seed: {request.param}}}"))


def _SwingLeavesAside(station, context) -> None:
    """Every leaf at 1.35 rad (near its limit) on the side away from the target stem."""
    info = station.info
    plant_context = info.plant.GetMyMutableContextFromRoot(context)
    target_y = info.scene.target.top_W[1]
    for leaf in info.scene.leaves:
        # A rotation q about +x swings a hanging blade towards +y for q > 0.
        sign = 1.0 if leaf.hinge_W[1] >= target_y else -1.0
        joint = info.plant.GetJointByName(leaf.joint_name, info.scene_instance)
        joint.set_angle(plant_context, 1.35 * sign)


def test_leaves_at_rest_hide_the_stem(station):
    context = station.CreateContext()
    visibility = MeasureStemVisibility(station.diagram, station.info, context)
    assert visibility.unoccluded_pixels > 100  # the stem is in view, ~7 px wide, 4-7 cm long
    assert visibility.visible_stem_fraction < 0.4
    assert not visibility.success


def test_leaves_swung_aside_unveil_the_stem_and_the_context_is_untouched(station):
    context = station.CreateContext()
    _SwingLeavesAside(station, context)
    port = station.diagram.GetOutputPort("camera.label_image")
    before = label_image_array(port.Eval(context)).copy()
    visibility = MeasureStemVisibility(station.diagram, station.info, context)
    assert visibility.visible_stem_fraction > 0.95
    assert visibility.success
    # The reference render ran on a clone: the episode's own images are unchanged.
    np.testing.assert_array_equal(label_image_array(port.Eval(context)), before)
    again = MeasureStemVisibility(station.diagram, station.info, context)
    assert again == visibility
    # The threshold decides: the same view fails a bar just above its fraction.
    fraction = visibility.visible_stem_fraction
    stricter = MeasureStemVisibility(station.diagram, station.info, context, fraction + 0.01)
    assert stricter.visible_stem_fraction == fraction and not stricter.success


def test_the_gripper_in_front_of_the_stem_counts_as_an_occluder(station):
    info = station.info
    context = station.CreateContext()
    _SwingLeavesAside(station, context)
    stem = info.scene.target
    n_W = np.asarray(info.scene.task_plane_normal_W)
    # Finger tips 4 cm in front of the stem's middle, tool axis into the plane.
    p_WT = (stem.top_W + stem.bottom_W) / 2 + 0.04 * n_W
    X_WT = RigidTransform(plane_rotation(n_W), p_WT)
    seeds = [info.q_tool_home, *info.scenario.tool_arm.q_seeds]
    q = SolveArmIk(info.tool_arm_model, X_WT, seeds, "tool in front of the stem")
    info.plant.SetPositions(info.plant.GetMyMutableContextFromRoot(context), info.tool_arm, q)
    visibility = MeasureStemVisibility(station.diagram, info, context)
    assert visibility.unoccluded_pixels > 100  # the gripper is removed in the reference
    assert visibility.visible_stem_fraction < 0.3
    assert not visibility.success


def test_in_place_gives_the_same_figures(station):
    context = station.CreateContext()
    _SwingLeavesAside(station, context)
    cloned = MeasureStemVisibility(station.diagram, station.info, context)
    in_place = MeasureStemVisibility(station.diagram, station.info, context, in_place=True)
    assert in_place == cloned


def test_target_is_the_bunch_nearest_the_image_centre(station):
    visibility = MeasureStemVisibility(station.diagram, station.info, station.CreateContext())
    assert visibility.stem_index == visibility.scene_target_index == station.info.scene.target_index


def test_visible_fraction_and_target_on_synthetic_labels():
    reference = np.zeros((20, 30), dtype=int)
    reference[2:12, 10:12] = 5  # stem: 20 px
    reference[12:18, 8:14] = 6  # its bunch, centroid (10.5, 14.5)
    reference[12:18, 24:28] = 7  # another bunch, centroid (25.5, 14.5)
    label = reference.copy()
    label[2:7, 10:12] = 9  # a leaf over half the stem
    assert visible_fraction(label, reference, 5) == (10, 20, 0.5)
    assert visible_fraction(label, reference, 42) == (0, 0, 0.0)
    assert target_from_image(reference, [6, 7], (12.0, 10.0)) == 0
    assert target_from_image(reference, [6, 7], (24.0, 10.0)) == 1
    assert target_from_image(reference, [8], (12.0, 10.0)) is None
    with pytest.raises(ValueError, match="one shape"):
        visible_fraction(label[:5], reference, 5)


def test_a_station_without_a_vine_is_refused():
    station = MakeStation(load_scenario("unveil", overrides="{scene: false}"))
    with pytest.raises(ValueError, match="vine scene"):
        MeasureStemVisibility(station.diagram, station.info, station.CreateContext())
