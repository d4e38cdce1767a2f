"""The typed interface between the attempt loop and the grasp motion: an AttemptStart parameter
in, the pads' position out."""

import dataclasses

import numpy as np
import pytest
from helpers import fixed_grasp_motion

from rgb2dmp.diagrams.grasp.motion import AttemptStart
from rgb2dmp.diagrams.grasp.options import Retract
from rgb2dmp.diagrams.station.grippers import PAD_SETBACK


def _Tool(motion, context, t):
    context.SetTime(t)
    return motion.GetOutputPort("X_WT").Eval(context).translation()


def test_the_attempt_start_is_a_per_context_parameter_that_times_the_dmps():
    motion, context, _, o = fixed_grasp_motion()
    assert motion.Attempt(context) == AttemptStart(o.capture_time)
    other = context.Clone()
    motion.SetAttempt(context, AttemptStart(5.0))
    follow = motion.GetOutputPort("follow_start_time")
    reverse = motion.GetOutputPort("reverse_start_time")
    assert follow.Eval(context)[0] == pytest.approx(o.follow_start(5.0))
    assert reverse.Eval(context)[0] == pytest.approx(o.reverse_start(5.0))
    assert follow.Eval(other)[0] == pytest.approx(o.follow_start(o.capture_time))


def test_an_attempt_start_with_retract_empty_follows_the_reversed_path():
    motion, context, _, o = fixed_grasp_motion()
    t = o.reverse_start(0.0) + 0.1
    held = _Tool(motion, context, t)  # not retracting: lifting at the path's end
    np.testing.assert_allclose(held[:2], [0.1, 0.0])
    assert held[2] > 0.72 + o.grasp_height + 0.01
    motion.SetAttempt(context, AttemptStart(0.0, Retract.EMPTY))
    np.testing.assert_allclose(_Tool(motion, context, t), [0.0, 0.05, 0.72 + o.grasp_height])
    motion.SetAttempt(context, AttemptStart(0.0))
    np.testing.assert_allclose(_Tool(motion, context, t), held)


def test_an_attempt_start_with_retract_look_lets_go_with_the_pads_over_its_aside_spot():
    motion, context, _, o = fixed_grasp_motion()
    motion.SetAttempt(context, AttemptStart(0.0, Retract.LOOK, (-0.05, 0.25)))
    p = _Tool(motion, context, o.release_time(0.0, Retract.LOOK))
    np.testing.assert_allclose(motion.PadsXY(context, p), [-0.05, 0.25], atol=1e-12)
    assert p[2] == pytest.approx(0.72 + o.place_height)


def test_the_pads_are_read_from_the_motion_behind_the_dmps_point():
    motion, context, _, o = fixed_grasp_motion()
    context.SetTime(o.judge_time(0.0))  # the DMP's point (0.1, 0, 0.72) at yaw 0.3 rad
    closed = motion.GetOutputPort("pads_xy").Eval(context)
    np.testing.assert_allclose(
        closed, [0.1, 0.0] - PAD_SETBACK * np.array([np.cos(0.3), np.sin(0.3)])
    )
    tool = motion.GetOutputPort("X_WT").Eval(context).translation()
    np.testing.assert_allclose(motion.PadsXY(context, tool), closed, atol=1e-12)


def test_an_attempt_start_is_a_frozen_checked_value():
    start = AttemptStart(np.float64(1.5), Retract.LOOK, np.array([0.1, -0.2]))
    assert start.aside_xy == (0.1, -0.2) and type(start.t0) is float
    with pytest.raises(dataclasses.FrozenInstanceError):
        start.t0 = 2.0
    with pytest.raises(ValueError, match="t0 must be a finite time"):
        AttemptStart(float("nan"))
    with pytest.raises(ValueError, match="retract must be one of"):
        AttemptStart(0.0, "empty")
