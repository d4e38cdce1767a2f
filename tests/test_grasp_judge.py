"""The grasp judge's strict success: held through the whole hold, and upright where a kind has
an up axis (a target toppled between the fingers is a failure of its own)."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from rgb2dmp.diagrams.episodes.fixed_weights_policy import FixedWeightsPolicy
from rgb2dmp.diagrams.grasp import attempts
from rgb2dmp.diagrams.grasp.diagram import MakeGraspDiagram
from rgb2dmp.diagrams.grasp.judge import DROPPED, TOPPLED_IN_HAND, UPRIGHT_DEG, GraspJudge
from rgb2dmp.diagrams.grasp.options import GraspOptions
from rgb2dmp.diagrams.grasp.results import GraspAttempt
from rgb2dmp.diagrams.station.scenario import load_scenario


def _judge_and_context(kind: str):
    overrides = f"{{scene_seed: 3, scene_config: {{target_kind: {kind}}}}}"
    scenario = load_scenario("clutter", overrides=overrides)
    grasp = MakeGraspDiagram(scenario, FixedWeightsPolicy(np.zeros((3, 10))))
    info = grasp.station.info
    return grasp, GraspJudge(info), grasp.CreateContext()


def _tilt_target(grasp, judge, context, degrees: float) -> None:
    """Sets the target's pose: 20 cm above its place, its body z `degrees` from world z."""
    info = grasp.station.info
    plant = info.plant
    body = plant.GetBodyByName(info.scene.target_name, info.scene_instance)
    p = info.scene.target.pose.translation() + [0.0, 0.0, 0.2]
    X_WO = RigidTransform(RollPitchYaw(np.radians(degrees), 0.0, 0.0), p)
    plant.SetFreeBodyPose(plant.GetMyMutableContextFromRoot(context), body, X_WO)


@pytest.mark.parametrize("kind", ["mug", "ball"])
def test_a_held_target_tilted_past_the_upright_limit_is_toppled_unless_it_is_a_ball(
    kind, monkeypatch
):
    grasp, judge, context = _judge_and_context(kind)
    monkeypatch.setattr(judge, "Held", lambda context, height: True)
    _tilt_target(grasp, judge, context, UPRIGHT_DEG - 5.0)
    assert judge.Tilt(context) == pytest.approx(UPRIGHT_DEG - 5.0, abs=1e-6)
    assert judge.HoldFault(context, 0.05) is None
    _tilt_target(grasp, judge, context, UPRIGHT_DEG + 5.0)
    assert judge.HoldFault(context, 0.05) == (None if kind == "ball" else TOPPLED_IN_HAND)
    monkeypatch.setattr(judge, "Held", lambda context, height: False)
    assert judge.HoldFault(context, 0.05) == DROPPED


class _Clock:
    """A stand-in simulator: its AdvanceTo only sets the time the fake judge reads."""

    def __init__(self):
        self.times = []

    def AdvanceTo(self, t):
        self.times.append(t)


class _FakeJudge:
    """A judge whose target is out of the hand in the window [t_out, t_back) only."""

    def __init__(self, clock, t_out, t_back, failure=None):
        self.clock, self.t_out, self.t_back, self.failure = clock, t_out, t_back, failure

    def InTool(self, context):
        return np.zeros(3)

    def HoldFault(self, context, height):
        t = self.clock.times[-1]
        return DROPPED if self.t_out <= t < self.t_back else None

    def Failure(self, context):
        return self.failure


def _record():
    return GraspAttempt(0.0, np.zeros((3, 10)), None, None, 0.03, True, False, None, None, None)


def test_a_target_out_of_the_hand_mid_hold_fails_though_it_is_back_at_the_end():
    options = GraspOptions()
    start, end = options.hold_start(0.0), options.end_time(0.0)
    clock = _Clock()
    middle = (start + end) / 2
    judge = _FakeJudge(clock, middle - 0.01, middle + 0.06)
    record = _record()
    assert attempts._Hold(judge, clock, None, record, options) == DROPPED
    assert not record.success and clock.times[-1] == end
    clock = _Clock()  # held throughout: checked at every period from the lift's end to the end
    record = _record()
    assert attempts._Hold(_FakeJudge(clock, end + 1, end + 2), clock, None, record, options) is None
    assert record.success and clock.times[0] == start and clock.times[-1] == end
    steps = np.diff(clock.times[:-1])
    assert np.all(steps <= attempts.HOLD_CHECK_PERIOD + 1e-12) and len(clock.times) >= 20


def test_a_hold_failure_names_what_the_targets_pose_shows_at_the_end():
    options = GraspOptions()
    clock = _Clock()
    start = options.hold_start(0.0)
    judge = _FakeJudge(clock, start, start + 10.0, failure="target toppled")
    assert attempts._Hold(judge, clock, None, _record(), options) == "target toppled"
