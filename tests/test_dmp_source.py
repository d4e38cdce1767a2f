"""DmpTrajectorySource (system/dmp_source.py) in Diagrams run by Drake's Simulator."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from rgb2dmp.diagrams.commands import cli
from rgb2dmp.system import dmp_path
from rgb2dmp.system.dmp import Dmp
from rgb2dmp.system.dmp_source import DmpTrajectorySource
from rgb2dmp.system.pinhole import project_pixel_to_plane
from rgb2dmp.system.projection import ImageToPlaneProjection

K = 10
STEP = 0.002  # s: the logging period and the coupling update period


def _demo_weights(seed: int = 0, n_kernels: int = K) -> np.ndarray:
    t = np.linspace(0.0, 1.0, 200)
    rng = np.random.default_rng(seed)
    a = rng.uniform(-1.0, 1.0, (2, 2))
    y = np.stack(
        [
            0.2 + 0.5 * t + 0.1 * a[0, 0] * np.sin(np.pi * t) + 0.05 * a[0, 1] * np.sin(3 * t),
            0.7 - 0.4 * t**2 + 0.1 * a[1, 0] * np.sin(2 * np.pi * t) + 0.05 * a[1, 1] * t**3,
        ]
    )
    return dmp_path.fit_weights(y, n_kernels)


def _run(source, weights, t_end, start_time=None, y0=None, g=None, coupling=None):
    """Simulates the source with constant inputs; returns the logs of all four outputs."""
    builder = DiagramBuilder()
    src = builder.AddSystem(source)
    w = builder.AddSystem(ConstantVectorSource(np.asarray(weights).reshape(-1)))
    builder.Connect(w.get_output_port(), src.GetInputPort("weights"))
    for name, value in (("y0", y0), ("g", g), ("coupling_acceleration", coupling)):
        if value is not None:
            v = builder.AddSystem(ConstantVectorSource(np.asarray(value, dtype=float)))
            builder.Connect(v.get_output_port(), src.GetInputPort(name))
    logs = {}
    for name in ("position", "velocity", "acceleration", "phase"):
        port = src.GetOutputPort(name)
        logs[name] = builder.AddSystem(VectorLogSink(port.size(), publish_period=STEP))
        builder.Connect(port, logs[name].get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    if start_time is not None:
        context = src.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        src.GetInputPort("start_time").FixValue(context, [start_time])
    simulator.AdvanceTo(t_end)
    root = simulator.get_context()
    out = {name: log.FindLog(root).data() for name, log in logs.items()}
    out["t"] = logs["position"].FindLog(root).sample_times()
    return out


def _assert_equals_closed_form(out, d, start_time, reverse=False, atol=1e-12):
    t = out["t"] - start_time
    y, yd, ydd = d.closed_form(t, reverse)
    np.testing.assert_allclose(out["position"], y, atol=atol, rtol=0)
    np.testing.assert_allclose(out["velocity"], yd, atol=atol * 10, rtol=0)
    np.testing.assert_allclose(out["acceleration"], ydd, atol=atol * 100, rtol=0)
    np.testing.assert_allclose(out["phase"][0], d.phase(t, reverse), atol=1e-15)


def test_outputs_equal_the_closed_form_and_wait_for_the_start_time():
    w = _demo_weights(0)
    d = Dmp(w, tau=0.8)
    out = _run(DmpTrajectorySource(2, K, 0.8), w, t_end=1.5, start_time=0.3)
    _assert_equals_closed_form(out, d, start_time=0.3)
    before = out["t"] < 0.3
    assert before.sum() > 100
    held = out["position"][:, before]
    np.testing.assert_allclose(held, np.broadcast_to(d.y0[:, None], held.shape), atol=1e-12)
    np.testing.assert_array_equal(out["velocity"][:, before], 0.0)
    np.testing.assert_allclose(out["position"][:, -1], d.g, atol=1e-12)


def test_start_time_defaults_to_zero_when_unconnected():
    w = _demo_weights(1)
    out = _run(DmpTrajectorySource(2, K, 0.5), w, t_end=0.6)
    _assert_equals_closed_form(out, Dmp(w, tau=0.5), start_time=0.0)


def test_start_and_goal_inputs_generalise_and_are_hit_exactly():
    w = _demo_weights(2)
    y0, g = np.array([-0.3, 0.4]), np.array([0.8, 1.2])
    source = DmpTrajectorySource(2, K, 1.0, use_start_goal=True)
    out = _run(source, w, t_end=1.1, y0=y0, g=g)
    d = Dmp(w, tau=1.0, y0=y0, g=g)
    _assert_equals_closed_form(out, d, start_time=0.0)
    np.testing.assert_allclose(out["position"][:, 0], y0, atol=1e-12)
    np.testing.assert_allclose(out["position"][:, -1], g, atol=1e-12)


def test_reverse_run_starts_at_the_goal_and_ends_at_the_start():
    w = _demo_weights(3)
    y0, g = np.array([0.1, 0.9]), np.array([0.6, -0.2])
    source = DmpTrajectorySource(2, K, 0.6, reverse=True, use_start_goal=True)
    out = _run(source, w, t_end=0.9, start_time=0.1, y0=y0, g=g)
    _assert_equals_closed_form(out, Dmp(w, tau=0.6, y0=y0, g=g), 0.1, reverse=True)
    np.testing.assert_allclose(out["position"][:, 0], g, atol=1e-12)
    np.testing.assert_allclose(out["position"][:, -1], y0, atol=1e-12)
    np.testing.assert_allclose(out["phase"][0, [0, -1]], [1.0, 0.0])


@pytest.mark.parametrize("reverse", [False, True])
def test_coupling_run_with_zero_coupling_equals_the_closed_form(reverse):
    w = _demo_weights(4)
    source = DmpTrajectorySource(2, K, 0.7, reverse=reverse, use_coupling=True, time_step=STEP)
    out = _run(source, w, t_end=1.0, start_time=0.2, coupling=[0.0, 0.0])
    _assert_equals_closed_form(out, Dmp(w, tau=0.7), 0.2, reverse=reverse)


def test_constant_coupling_gives_the_exact_solution_of_eq_3():
    """e = y - y_s obeys e'' + D e' + K e = c; critically damped, from rest at t = 0."""
    w = _demo_weights(5)
    stiffness = 400.0
    omega = np.sqrt(stiffness)
    c = np.array([3.0, -1.5])
    source = DmpTrajectorySource(2, K, 1.0, stiffness=stiffness, use_coupling=True, time_step=STEP)
    out = _run(source, w, t_end=1.2, start_time=0.1, coupling=c)
    t = out["t"]
    ref_y, ref_yd, ref_ydd = Dmp(w, tau=1.0).closed_form(t - 0.1)
    # The coupling is sampled at t_k and held, so e(t_k) is the continuous solution delayed by
    # one step (zero-order hold, applied from the first update at t = 0).
    tau_k = np.maximum(t - STEP, 0.0)
    e = (c[:, None] / stiffness) * (1.0 - (1.0 + omega * tau_k) * np.exp(-omega * tau_k))
    ed = (c[:, None] / stiffness) * omega**2 * tau_k * np.exp(-omega * tau_k)
    np.testing.assert_allclose(out["position"], ref_y + e, atol=1e-12, rtol=0)
    np.testing.assert_allclose(out["velocity"], ref_yd + ed, atol=1e-10, rtol=0)
    edd = -2 * omega * ed - stiffness * e + c[:, None]
    np.testing.assert_allclose(out["acceleration"], ref_ydd + edd, atol=1e-8, rtol=0)
    # At steady state the offset is c / K (the paper's coupling acts as a spring bias).
    np.testing.assert_allclose(out["position"][:, -1] - ref_y[:, -1], c / stiffness, rtol=1e-3)


def test_coupling_run_agrees_with_the_offline_rollout():
    w = _demo_weights(6)
    c = np.array([-2.0, 2.5])
    source = DmpTrajectorySource(2, K, 1.0, use_coupling=True, time_step=STEP)
    out = _run(source, w, t_end=1.0, coupling=c)
    t, y, _ = Dmp(w, tau=1.0).rollout(1e-4, coupling=lambda t, y, yd: c)
    # Semi-implicit Euler at 0.1 ms against the exact discretisation: within 2e-5.
    np.testing.assert_allclose(out["position"][:, -1], y[:, -1], atol=2e-5)


def test_position_and_velocity_do_not_feed_through_the_coupling():
    source = DmpTrajectorySource(2, K, 1.0, use_coupling=True)
    c = source.GetInputPort("coupling_acceleration").get_index()
    for name, feeds in (("position", False), ("velocity", False), ("acceleration", True)):
        assert source.HasDirectFeedthrough(c, source.GetOutputPort(name).get_index()) == feeds
    assert not source.HasInputPort("y0") and not source.HasInputPort("g")
    assert not DmpTrajectorySource(2, K, 1.0).HasInputPort("coupling_acceleration")


def test_port_sizes():
    source = DmpTrajectorySource(3, 7, 1.0, use_coupling=True, use_start_goal=True)
    sizes = {
        source.get_input_port(i).get_name(): source.get_input_port(i).size()
        for i in range(source.num_input_ports())
    }
    assert sizes == {"weights": 21, "y0": 3, "g": 3, "start_time": 1, "coupling_acceleration": 3}
    for name, size in (("position", 3), ("velocity", 3), ("acceleration", 3), ("phase", 1)):
        assert source.GetOutputPort(name).size() == size


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"n_dofs": 0}, "n_dofs"),
        ({"n_dofs": 2.5}, "n_dofs"),
        ({"n_kernels": 1}, "n_kernels"),
        ({"tau": 0.0}, "tau"),
        ({"tau": -1.0}, "tau"),
        ({"tau": np.nan}, "tau"),
        ({"kernel_width_factor": -1.0}, "kernel_width_factor"),
        ({"stiffness": -5.0}, "stiffness"),
        ({"stiffness": [1.0, 2.0, 3.0]}, "stiffness"),
        ({"damping": np.inf}, "damping"),
        ({"time_step": 0.0}, "time_step"),
        ({"reverse": "yes"}, "reverse"),
        ({"n_dofs": 3, "n_kernels": 2}, r"n_dofs <= n_kernels; got \(3, 2\)"),
    ],
)
def test_bad_constructor_arguments_are_value_errors_naming_them(kwargs, name):
    args = {"n_dofs": 2, "n_kernels": K, "tau": 1.0, "use_coupling": True}
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        DmpTrajectorySource(**args)


def test_non_finite_inputs_are_value_errors_naming_the_port():
    source = DmpTrajectorySource(2, K, 1.0, use_start_goal=True)
    context = source.CreateDefaultContext()
    w = _demo_weights(7)
    source.GetInputPort("y0").FixValue(context, [0.0, 0.0])
    source.GetInputPort("g").FixValue(context, [1.0, 1.0])
    bad = w.copy()
    bad[1, 3] = np.nan
    source.GetInputPort("weights").FixValue(context, bad.reshape(-1))
    with pytest.raises(ValueError, match="weights"):
        source.GetOutputPort("position").Eval(context)
    source.GetInputPort("weights").FixValue(context, w.reshape(-1))
    source.GetInputPort("g").FixValue(context, [1.0, np.inf])
    with pytest.raises(ValueError, match="g contains"):
        source.GetOutputPort("position").Eval(context)
    source.GetInputPort("g").FixValue(context, [1.0, 1.0])
    source.GetInputPort("start_time").FixValue(context, [np.nan])
    with pytest.raises(ValueError, match="start_time"):
        source.GetOutputPort("velocity").Eval(context)


def test_dmp_in_pixels_projected_to_the_task_plane_in_one_diagram():
    """DmpTrajectorySource (image path) -> ImageToPlaneProjection -> the world path."""
    t = np.linspace(0.0, 1.0, 200)
    pixels = np.stack([200.0 + 250.0 * t, 150.0 + 180.0 * np.sin(np.pi * t) + 60 * t])
    w = dmp_path.fit_weights(pixels, K)
    intrinsics = (600.0, 600.0, 320.0, 240.0)
    R_WC = RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
    X_WC = RigidTransform(R_WC @ RotationMatrix.MakeXRotation(0.2), [-0.68, 0.05, 1.1])
    plane_point, plane_normal = np.array([0.03, 0.0, 1.0]), np.array([-0.9, 0.1, 0.3])

    builder = DiagramBuilder()
    src = builder.AddSystem(DmpTrajectorySource(2, K, 1.5))
    proj = builder.AddSystem(
        ImageToPlaneProjection(*intrinsics, plane_point, plane_normal, X_WC=X_WC)
    )
    weights = builder.AddSystem(ConstantVectorSource(w.reshape(-1)))
    builder.Connect(weights.get_output_port(), src.GetInputPort("weights"))
    builder.Connect(src.GetOutputPort("position"), proj.GetInputPort("pixel_xy"))
    log = builder.AddSystem(VectorLogSink(3, publish_period=0.01))
    builder.Connect(proj.GetOutputPort("p_W"), log.get_input_port())
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(1.6)
    record = log.FindLog(simulator.get_context())
    p_W = record.data().T
    path_px, _, _ = Dmp(w, tau=1.5).closed_form(record.sample_times())
    expected = project_pixel_to_plane(path_px.T, *intrinsics, X_WC, plane_point, plane_normal)
    np.testing.assert_allclose(p_W, expected, atol=1e-12, rtol=0)
    # On the plane, and it moves: tens of centimetres across the vine.
    n = plane_normal / np.linalg.norm(plane_normal)
    np.testing.assert_allclose((p_W - plane_point) @ n, 0.0, atol=1e-12)
    assert np.linalg.norm(p_W[-1] - p_W[0]) > 0.2


def test_dmp_demo_subcommand_writes_a_png(tmp_path, capsys):
    out = tmp_path / "plots" / "demo.png"
    assert cli.main(["dmp-demo", "--out", str(out), "--seed", "3"]) == 0
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    printed = capsys.readouterr().out
    assert str(out) in printed and "reproduction RMS" in printed
    again = tmp_path / "again.png"
    cli.main(["dmp-demo", "--out", str(again), "--seed", "3"])
    assert again.read_bytes() == data  # seeded: same seed, same plot
    capsys.readouterr()
    assert cli.main(["dmp-demo", "--out", str(out), "--n-kernels", "1"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("rgb2dmp dmp-demo: error: n_kernels")
