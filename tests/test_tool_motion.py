"""Approach-then-follow tool motion and the DMP path endpoints."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from rgb2dmp.system.dmp_path import decode, fit_weights
from rgb2dmp.system.tool_motion import (
    ApproachThenFollow,
    PathEndpoints,
    approach_position,
    quintic_blend,
    tool_rotation,
)

N_W = np.array([-1.0, 0.0, 0.0])


def test_quintic_blend_ends_and_rates():
    u = np.linspace(0, 1, 1001)
    b = quintic_blend(u)
    assert b[0] == 0.0 and b[-1] == 1.0
    rate = np.gradient(b, u)
    assert abs(rate[0]) < 1e-2 and abs(rate[-1]) < 1e-2
    assert np.all(np.diff(b) >= 0)


def test_approach_reaches_target_through_standoff():
    p0, p1 = np.array([-0.4, 0.2, 0.9]), np.array([-0.04, 0.0, 1.0])
    args = (p0, p1, N_W, 1.0, 2.0, 0.1)
    assert np.allclose(approach_position(0.5, *args), p0)
    assert np.allclose(approach_position(1.0 + 0.7 * 2.0, *args), p1 + 0.1 * N_W)
    assert np.allclose(approach_position(3.0, *args), p1)
    # The last segment moves along the plane normal only.
    seg = np.array([approach_position(t, *args) for t in np.linspace(2.4, 3.0, 20)])
    assert np.allclose(seg[:, 1:], p1[1:])


def test_tool_rotation_axes():
    R = tool_rotation([1.0, 0, 0], [0, -1.0, 0.5]).matrix()
    assert np.allclose(R.T @ R, np.eye(3))
    assert np.allclose(R[:, 2], [1, 0, 0])
    assert np.allclose(R[:, 1], np.array([0, -1.0, 0.5]) / np.hypot(1, 0.5))
    with pytest.raises(ValueError, match="motion_direction_W"):
        tool_rotation([1.0, 0, 0], [2.0, 0, 0])


def test_path_endpoints_match_decode():
    s = np.linspace(0, 1, 50)
    W = fit_weights(np.vstack([s, s**2 + 0.3]), 10)
    system = PathEndpoints(2, 10)
    context = system.CreateDefaultContext()
    system.get_input_port().FixValue(context, W.reshape(-1))
    ends = decode(W, [0.0, 1.0])
    assert np.allclose(system.GetOutputPort("start").Eval(context), ends[:, 0])
    assert np.allclose(system.GetOutputPort("end").Eval(context), ends[:, 1])
    system.get_input_port().FixValue(context, np.full(20, np.nan))
    with pytest.raises(ValueError, match="non-finite"):
        system.GetOutputPort("start").Eval(context)


def test_approach_then_follow_phases():
    X0 = RigidTransform(RollPitchYaw(0.3, -0.2, 0.1), [-0.4, 0.3, 0.8])
    system = ApproachThenFollow(X0, [1.0, 0, 0], N_W, t_begin=0.5, approach_duration=2.0)
    context = system.CreateDefaultContext()
    start, end, path = [-0.04, 0.05, 1.05], [-0.04, -0.1, 0.9], [-0.04, 0.0, 1.0]
    system.GetInputPort("p_W_start").FixValue(context, start)
    system.GetInputPort("p_W_end").FixValue(context, end)
    system.GetInputPort("p_W_path").FixValue(context, path)
    out = system.GetOutputPort("X_WT")

    context.SetTime(0.2)
    assert out.Eval(context).IsExactlyEqualTo(X0)
    context.SetTime(system.follow_start_time - 1e-9)
    X = out.Eval(context)
    assert np.allclose(X.translation(), start, atol=1e-6)
    R_target = tool_rotation([1.0, 0, 0], np.subtract(end, start))
    assert np.allclose(X.rotation().matrix(), R_target.matrix(), atol=1e-6)
    context.SetTime(3.0)
    X = out.Eval(context)
    assert np.allclose(X.translation(), path)
    assert np.allclose(X.rotation().col(2), [1, 0, 0])
    assert isinstance(X.rotation(), RotationMatrix)


def test_approach_then_follow_turns_with_the_endpoints_of_each_context():
    system = ApproachThenFollow(RigidTransform([-0.4, 0.3, 0.8]), [1.0, 0, 0], N_W)
    out = system.GetOutputPort("X_WT")
    contexts = []
    for end in ([-0.04, -0.1, 0.9], [-0.04, 0.1, 1.1]):
        context = system.CreateDefaultContext()
        system.GetInputPort("p_W_start").FixValue(context, [-0.04, 0.0, 1.0])
        system.GetInputPort("p_W_end").FixValue(context, end)
        system.GetInputPort("p_W_path").FixValue(context, [-0.04, 0.0, 1.0])
        context.SetTime(3.0)
        contexts.append((context, np.subtract(end, [-0.04, 0.0, 1.0])))
    for context, direction in contexts + contexts[::-1]:
        R = out.Eval(context).rotation()
        assert np.allclose(R.matrix(), tool_rotation([1.0, 0, 0], direction).matrix())
    context, _ = contexts[0]
    system.GetInputPort("p_W_end").FixValue(context, [-0.04, 0.0, 0.8])
    assert np.allclose(out.Eval(context).rotation().col(1), [0, 0, -1])


def test_approach_then_follow_rejects_bad_arguments():
    with pytest.raises(ValueError, match="approach_duration"):
        ApproachThenFollow(RigidTransform(), [1, 0, 0], N_W, approach_duration=0.0)
    with pytest.raises(ValueError, match="plane_normal_W"):
        ApproachThenFollow(RigidTransform(), [1, 0, 0], [0, 0, 0])
