"""Refused input of the DMP API, the DMP source, the image-to-plane projection and dmp-demo."""

import numpy as np
import pytest
from helpers import refused_line
from pydrake.math import RigidTransform, RotationMatrix

from rgb2dmp.diagrams.station.viewpoint import viewpoint_pose
from rgb2dmp.system import dmp_path
from rgb2dmp.system.dmp import Dmp
from rgb2dmp.system.dmp_source import DmpTrajectorySource
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.projection import DEFAULT_MAX_DISTANCE, ImageToPlaneProjection

T = np.linspace(0.0, 1.0, 300)


def _demo() -> np.ndarray:
    """A 2-D demo, shape (2, 300), that moves in both DoFs."""
    return np.stack([0.1 + 0.6 * T + 0.05 * np.sin(3 * T), 0.2 + 0.5 * T**2])


def _nearly_closed_demo(drift: float) -> np.ndarray:
    """DoF 0 a loop of extent 0.6 that ends `drift` from its start; DoF 1 moves by 0.5."""
    return np.stack([0.3 * np.sin(2 * np.pi * T) + drift * T, 0.2 + 0.5 * T])


# --- phases ----------------------------------------------------------------------------------


@pytest.mark.parametrize("s", [np.linspace(-0.1, 1.0, 300), np.linspace(0.0, 1.2, 300)])
def test_a_fit_refuses_phases_outside_zero_to_one(s):
    with pytest.raises(InputError, match=r"phase s must lie in \[0, 1\]"):
        dmp_path.fit_weights(_demo(), 10, s)


def test_a_fit_refuses_phases_that_are_all_equal():
    with pytest.raises(InputError, match="phase s must not be all equal"):
        dmp_path.fit_weights(_demo(), 10, np.full(300, 0.5))
    with pytest.raises(InputError, match="phase s must not be all equal"):
        dmp_path.fit_weights(_demo(), 10, np.zeros(300), method="lwr")


def test_generalisation_refuses_phases_outside_zero_to_one_and_takes_one_phase():
    w = dmp_path.fit_weights(_demo(), 10)
    y0, g = np.array([0.0, 0.0]), np.array([1.0, 1.0])
    for s in ([-0.01, 0.5], [0.5, 1.01], 2.0):
        with pytest.raises(InputError, match=r"phase s must lie in \[0, 1\]"):
            dmp_path.generalize(w, s, y0, g)
    # One phase, or a phase repeated (times after the end clamp to s = 1), is a query.
    np.testing.assert_allclose(
        dmp_path.generalize(w, [1.0, 1.0], y0, g), [[1.0, 1.0]] * 2, atol=1e-12
    )
    np.testing.assert_allclose(dmp_path.generalize(w, 0.0, y0, g)[:, 0], y0, atol=1e-12)


# --- the start-goal scale K_s ----------------------------------------------------------------


def test_a_nearly_closed_dof_is_translated_and_sheared_not_scaled_by_a_huge_factor():
    w = dmp_path.fit_weights(_nearly_closed_demo(0.002), 15)
    y0_hat, g_hat = dmp_path.decode(w, [0.0, 1.0]).T
    extent = np.ptp(dmp_path.decode(w, T), axis=1)
    assert 0 < abs(g_hat[0] - y0_hat[0]) < 0.01 * extent[0]  # nearly closed, yet not 1e-6
    y0, g = y0_hat, y0_hat + np.array([-0.2, 0.5])
    k_s, slope, _ = dmp_path.spatial_scaling(w, y0, g)
    assert k_s[0] == 1.0  # Eq. 2 would give (g - y0) / (g_hat - y0_hat) = 138
    np.testing.assert_allclose(slope[0], -0.2 - (g_hat[0] - y0_hat[0]))
    assert k_s[1] == pytest.approx(0.5 / (g_hat[1] - y0_hat[1])) and slope[1] == 0.0
    path = dmp_path.generalize(w, T, y0, g)
    np.testing.assert_allclose(path[:, [0, -1]], np.c_[y0, g], atol=1e-12)
    assert np.ptp(path[0]) < 2 * extent[0]  # the loop keeps its size


def test_the_guard_switches_at_the_documented_fraction_of_the_extent():
    for ratio, degenerate in ((0.95 * dmp_path.DEGENERATE_SPAN_FRACTION, True), (0.2, False)):
        # Solve for the drift that gives the ratio (net displacement / extent) on DoF 0.
        drift = ratio * 0.6
        for _ in range(20):
            w = dmp_path.fit_weights(_nearly_closed_demo(drift), 15)
            y = dmp_path.decode(w, np.linspace(0.0, 1.0, 201))[0]
            drift *= ratio / (abs(y[-1] - y[0]) / np.ptp(y))
        k_s, slope, _ = dmp_path.spatial_scaling(w, [0.0, 0.2], [0.3, 0.7])
        assert (k_s[0] == 1.0 and slope[0] != 0.0) == degenerate, (ratio, k_s, slope)


def test_a_constant_dof_is_degenerate_whatever_its_rounding():
    w = dmp_path.fit_weights(np.stack([np.full(300, 0.37), 0.2 + 0.5 * T]), 10)
    k_s, slope, _ = dmp_path.spatial_scaling(w, [0.0, 0.2], [0.3, 0.7])
    assert k_s[0] == 1.0 and slope[0] == pytest.approx(0.3, abs=1e-9)


# --- durations -------------------------------------------------------------------------------


@pytest.mark.parametrize("tau", [1e-300, 1e-7, 2e6, 1e300])
def test_a_duration_whose_derivatives_overflow_is_refused(tau):
    with pytest.raises(InputError, match=r"tau must be a duration in \[1e-06, 1e\+06\] s"):
        Dmp(dmp_path.fit_weights(_demo(), 10), tau=tau)


def test_the_durations_at_the_range_ends_give_finite_derivatives():
    w = dmp_path.fit_weights(_demo(), 10)
    for tau in dmp_path.TAU_RANGE:
        y, yd, ydd = Dmp(w, tau=tau).closed_form(np.linspace(0.0, tau, 7))
        assert np.isfinite(y).all() and np.isfinite(yd).all() and np.isfinite(ydd).all()


# --- DmpTrajectorySource ---------------------------------------------------------------------


def test_the_source_flattens_weights_of_its_exact_shape_only():
    source = DmpTrajectorySource(2, 10, 1.0)
    w = dmp_path.fit_weights(_demo(), 10)
    np.testing.assert_array_equal(source.WeightsVector(w), w.reshape(-1))
    with pytest.raises(InputError, match=r"= \(2, 10\); got \(10, 2\): a transposed"):
        source.WeightsVector(w.T)
    for bad in (w.reshape(-1), w[:, :9], np.zeros((3, 10))):
        with pytest.raises(InputError, match=r"weights must have shape .* = \(2, 10\); got"):
            source.WeightsVector(bad)
    w[0, 3] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        source.WeightsVector(w)


def test_the_source_fed_through_weights_vector_equals_the_closed_form():
    w = dmp_path.fit_weights(_demo(), 10)
    source = DmpTrajectorySource(2, 10, 1.0)
    context = source.CreateDefaultContext()
    source.GetInputPort("weights").FixValue(context, source.WeightsVector(w))
    context.SetTime(0.4)
    expected = Dmp(w, tau=1.0).closed_form([0.4])[0][:, 0]
    np.testing.assert_allclose(source.GetOutputPort("position").Eval(context), expected)


# --- ImageToPlaneProjection ------------------------------------------------------------------

R_WC = RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
X_WC = RigidTransform(R_WC, [-0.68, 0.0, 1.0])  # looks along +x at the plane x = 0.03
INTR = (615.0, 615.0, 320.0, 240.0)


def _project(system, pixel, X=None):
    context = system.CreateDefaultContext()
    system.GetInputPort("pixel_xy").FixValue(context, pixel)
    if X is not None:
        system.GetInputPort("X_WC").FixValue(context, X)
    return system.GetOutputPort("p_W").Eval(context)


def test_a_grazing_ray_is_refused_naming_the_pixel_and_the_distance():
    # The floor z = 0.999 seen by a camera at z = 1: the principal row grazes it.
    floor = ImageToPlaneProjection(*INTR, [0.0, 0.0, 0.999], [0.0, 0.0, 1.0], X_WC=X_WC)
    with pytest.raises(InputError, match=r"pixel_xy \(320\.0, 240\.0\).*max_distance 10 m"):
        _project(floor, [320.0, 240.0 + 1e-4])  # would be ~6e3 m away
    # A steeper ray of the same plane is output: 0.1 px down is ~6 m away.
    p = _project(floor, [320.0, 240.1])
    assert p[2] == pytest.approx(0.999) and np.linalg.norm(p - X_WC.translation()) < 10.0


def test_the_distance_limit_holds_with_an_input_pose_and_is_configurable():
    system = ImageToPlaneProjection(*INTR, [0.03, 0.0, 1.0], [-1.0, 0.0, 0.0], max_distance=0.5)
    with pytest.raises(InputError, match=r"0\.71 m from the camera, beyond max_distance 0\.5 m"):
        _project(system, [320.0, 240.0], X_WC)
    near = RigidTransform(R_WC, [-0.3, 0.0, 1.0])
    np.testing.assert_allclose(_project(system, [320.0, 240.0], near), [0.03, 0.0, 1.0])
    for bad in (0.0, -1.0, np.inf, "10"):
        with pytest.raises(InputError, match="max_distance"):
            ImageToPlaneProjection(*INTR, [0.03, 0.0, 1.0], [-1.0, 0.0, 0.0], max_distance=bad)


def test_the_default_limit_takes_every_pixel_of_the_path_margin_at_the_farthest_view():
    """The stations' farthest camera (1.0 m, both tilts 10 degrees): the path margin's outer
    corners meet the plane within 2.43 m, inside the default limit."""
    corners = [(-320.0, -240.0), (960.0, -240.0), (-320.0, 720.0), (960.0, 720.0)]
    for yaw in (-10.0, 10.0):
        for pitch in (-10.0, 10.0):
            X = viewpoint_pose(1.0, yaw, pitch, [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0])
            system = ImageToPlaneProjection(*INTR, [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], X_WC=X)
            for corner in corners:
                distance = np.linalg.norm(_project(system, corner) - X.translation())
                assert distance < 2.5 < DEFAULT_MAX_DISTANCE


# --- rgb2dmp dmp-demo ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--n-kernels", "100000"], "n_kernels (--n-kernels) must be at most 250"),
        (["--n-kernels", "251"], "got 251"),
        (["--tau", "1e300"], "tau must be a duration in"),
        (["--tau", "1e-300"], "tau must be a duration in"),
        (["--seed", "-1"], "--seed must be an integer >= 0"),
    ],
)
def test_dmp_demo_refuses_sizes_it_cannot_plot_in_one_line(capsys, tmp_path, flags, message):
    line = refused_line(capsys, ["dmp-demo", "--out", str(tmp_path / "d.png"), *flags])
    assert line.startswith("rgb2dmp dmp-demo: error: ") and message in line
    assert not (tmp_path / "d.png").exists()
