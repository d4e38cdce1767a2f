"""DMP math of system/dmp_path.py and system/dmp.py: fitting, generalisation, derivatives,
dynamics, bad input."""

import numpy as np
import pytest

from rgb2dmp.system import dmp, dmp_path
from rgb2dmp.system.dmp import Dmp
from rgb2dmp.system.errors import InputError

N_POINTS = 300
T = np.linspace(0.0, 1.0, N_POINTS)


def smooth_demo(seed: int = 0) -> np.ndarray:
    """A 2-D demo, shape (2, N_POINTS): a minimum-jerk move plus seeded sinusoidal bumps."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(-1.0, 1.0, (2, 3))
    base = np.array([[0.1], [0.2]]) + np.array([[0.6], [0.5]]) * (10 * T**3 - 15 * T**4 + 6 * T**5)
    bumps = sum(a[:, [k]] * np.sin((k + 1) * np.pi * T) for k in range(3))
    return base + 0.05 * bumps


def loop_demo() -> np.ndarray:
    """DoF 0 returns to where it started (g_hat - y0_hat = 0); DoF 1 moves."""
    return np.stack([0.3 * np.sin(2 * np.pi * T), 0.2 + 0.5 * T])


# --- fitting ---------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_least_squares_fit_reproduces_the_demo_within_1e_3(seed):
    y = smooth_demo(seed)
    w = dmp_path.fit_weights(y, 20)
    assert w.shape == (2, 20)
    # Tolerance: 1e-3 in the demo's units (~0.2 % of its 0.6 range), max over all points.
    assert np.abs(dmp_path.decode(w, T) - y).max() < 1e-3


def test_dmp_from_demo_reproduces_it_in_time():
    y = smooth_demo(3)
    d = Dmp.from_demo(y, tau=2.0, n_kernels=20)
    pos, _, _ = d.closed_form(2.0 * T)
    assert np.abs(pos - y).max() < 1e-3


def test_lwr_fit_follows_the_demo_and_improves_with_more_kernels():
    y = smooth_demo(0)
    errors = [
        np.abs(dmp_path.decode(dmp_path.fit_weights(y, k, method="lwr"), T) - y).max()
        for k in (10, 20, 30)
    ]
    # LWR fits each kernel to a local weighted mean: it smooths, so its tolerance is looser
    # (3 % of the 0.6 range at K = 30) and it must improve with K.
    assert errors[2] < 0.03
    assert errors[0] > errors[1] > errors[2]


def test_constrained_fit_hits_the_demo_ends_exactly():
    y = smooth_demo(4)
    w = dmp_path.fit_weights(y, 8, constrain_ends=True)
    ends = dmp_path.decode(w, [0.0, 1.0])
    np.testing.assert_allclose(ends, y[:, [0, -1]], atol=1e-12, rtol=0)
    assert np.abs(dmp_path.decode(w, T) - y).max() < 5e-3


def test_refit_to_another_number_of_kernels_keeps_the_path_and_ends():
    y = smooth_demo(5)
    w20 = dmp_path.fit_weights(y, 20)
    for k in (12, 30):
        wk = dmp_path.refit(w20, k)
        assert wk.shape == (2, k)
        np.testing.assert_allclose(
            dmp_path.decode(wk, [0.0, 1.0]), dmp_path.decode(w20, [0.0, 1.0]), atol=1e-12, rtol=0
        )
        assert np.abs(dmp_path.decode(wk, T) - dmp_path.decode(w20, T)).max() < 2e-3


# --- generalisation --------------------------------------------------------------------------


def test_generalisation_hits_new_start_and_goal_exactly():
    w = dmp_path.fit_weights(smooth_demo(6), 15)
    y0, g = np.array([-0.4, 1.3]), np.array([0.9, -0.7])
    path = dmp_path.generalize(w, T, y0, g)
    np.testing.assert_allclose(path[:, 0], y0, atol=1e-12, rtol=0)
    np.testing.assert_allclose(path[:, -1], g, atol=1e-12, rtol=0)
    # Eq. 2: the path is the demo's, scaled per DoF about its start.
    k_s, slope, y0_hat = dmp_path.spatial_scaling(w, y0, g)
    np.testing.assert_array_equal(slope, 0.0)
    np.testing.assert_allclose(
        path - y0[:, None], k_s[:, None] * (dmp_path.decode(w, T) - y0_hat[:, None]), atol=1e-12
    )


def test_scaling_about_the_start_is_eq2_with_the_goal_moved_and_keeps_the_start():
    w = dmp_path.fit_weights(smooth_demo(8), 10)
    scale = np.array([1.3, 0.8])
    scaled = dmp_path.scale_about_start(w, scale)
    ends = dmp_path.decode(w, [0.0, 1.0])
    goal = ends[:, 0] + scale * (ends[:, 1] - ends[:, 0])
    np.testing.assert_allclose(
        dmp_path.decode(scaled, T), dmp_path.generalize(w, T, ends[:, 0], goal), atol=1e-12, rtol=0
    )
    np.testing.assert_allclose(dmp_path.decode(scaled, [0.0])[:, 0], ends[:, 0], atol=1e-12, rtol=0)
    np.testing.assert_allclose(dmp_path.scale_about_start(w, 1.0), w, atol=1e-15, rtol=0)
    # A DoF whose path returns to its start is scaled too (no division by g_hat - y0_hat).
    loop = dmp_path.fit_weights(loop_demo(), 12)
    y = dmp_path.decode(loop, T)
    np.testing.assert_allclose(
        dmp_path.decode(dmp_path.scale_about_start(loop, 2.0), T) - y[:, [0]],
        2.0 * (y - y[:, [0]]),
        atol=1e-12,
    )
    for bad in (0.0, -1.0, np.nan, [1.0, np.inf]):
        with pytest.raises(ValueError, match="scale must be finite and > 0"):
            dmp_path.scale_about_start(w, bad)
    with pytest.raises(ValueError):
        dmp_path.scale_about_start(w, [1.0, 1.0, 1.0])


def test_generalisation_to_the_own_ends_is_the_reparameterised_path():
    w = dmp_path.fit_weights(smooth_demo(7), 15)
    ends = dmp_path.decode(w, [0.0, 1.0])
    np.testing.assert_allclose(
        dmp_path.generalize(w, T, ends[:, 0], ends[:, 1]), dmp_path.decode(w, T), atol=1e-13, rtol=0
    )


def test_degenerate_dof_falls_back_to_translation_plus_shear_and_still_hits_the_ends():
    y = loop_demo()
    w = dmp_path.fit_weights(y, 15, constrain_ends=True)
    y0_hat, g_hat = dmp_path.decode(w, [0.0, 1.0]).T
    extent = np.ptp(dmp_path.decode(w, T)[0])
    assert (
        abs(g_hat[0] - y0_hat[0]) < dmp_path.DEGENERATE_SPAN_FRACTION * extent
    )  # DoF 0 is degenerate
    y0, g = np.array([1.0, 0.0]), np.array([1.5, 2.0])
    k_s, slope, _ = dmp_path.spatial_scaling(w, y0, g)
    assert k_s[0] == 1.0 and np.isfinite(k_s).all()
    np.testing.assert_allclose(slope, [(g[0] - y0[0]) - (g_hat[0] - y0_hat[0]), 0.0])
    path = dmp_path.generalize(w, T, y0, g)
    assert np.isfinite(path).all()
    np.testing.assert_allclose(path[:, 0], y0, atol=1e-12, rtol=0)
    np.testing.assert_allclose(path[:, -1], g, atol=1e-12, rtol=0)
    # DoF 0: the demo's shape, translated to y0 and sheared linearly in phase.
    expected = dmp_path.decode(w, T)[0] - y0_hat[0] + y0[0] + slope[0] * T
    np.testing.assert_allclose(path[0], expected, atol=1e-12)
    # A pure translation (same displacement) leaves the shape unchanged.
    same = dmp_path.generalize(w, T, y0, y0 + (g_hat - y0_hat))
    np.testing.assert_allclose(same[0] - y0[0], dmp_path.decode(w, T)[0] - y0_hat[0], atol=1e-12)


# --- derivatives -----------------------------------------------------------------------------


def test_analytic_kernel_derivatives_match_finite_differences():
    s = np.linspace(-0.1, 1.1, 57)
    eps = 1e-5
    for k in (2, 7, 25):
        phi = lambda x, d=0, k=k: dmp_path.kernel_matrix(x, k, derivative=d)  # noqa: E731
        np.testing.assert_allclose(phi(s).sum(axis=0), 1.0, atol=1e-14)
        fd1 = (phi(s + eps) - phi(s - eps)) / (2 * eps)
        fd2 = (phi(s + eps, 1) - phi(s - eps, 1)) / (2 * eps)
        scale1, scale2 = np.abs(phi(s, 1)).max(), np.abs(phi(s, 2)).max()
        np.testing.assert_allclose(phi(s, 1), fd1, atol=1e-7 * scale1)
        np.testing.assert_allclose(phi(s, 2), fd2, atol=1e-7 * scale2)


def test_closed_form_velocity_and_acceleration_match_finite_differences_in_time():
    w = dmp_path.fit_weights(smooth_demo(8), 12)
    for reverse in (False, True):
        d = Dmp(w, tau=1.7, y0=[0.5, -0.2], g=[-0.3, 0.8])
        t = np.linspace(0.05, 1.65, 41)
        eps = 1e-6
        y, yd, ydd = d.closed_form(t, reverse)
        y_p, yd_p, _ = d.closed_form(t + eps, reverse)
        y_m, yd_m, _ = d.closed_form(t - eps, reverse)
        np.testing.assert_allclose(yd, (y_p - y_m) / (2 * eps), atol=1e-6 * np.abs(yd).max())
        np.testing.assert_allclose(ydd, (yd_p - yd_m) / (2 * eps), atol=1e-5 * np.abs(ydd).max())


def test_closed_form_is_at_rest_before_the_start_and_after_the_end():
    d = Dmp(dmp_path.fit_weights(smooth_demo(9), 10), tau=0.8)
    y, yd, ydd = d.closed_form([-1.0, -0.1, 0.8, 2.0])
    np.testing.assert_array_equal(yd, 0.0)
    np.testing.assert_array_equal(ydd, 0.0)
    np.testing.assert_allclose(y[:, 0], d.y0, atol=1e-12)
    np.testing.assert_allclose(y[:, 3], d.g, atol=1e-12)


# --- dynamics --------------------------------------------------------------------------------


def _rk4_eq3(d: Dmp, dt: float, reverse: bool = False):
    """Integrates Eq. 3 in (y, yd) with classical RK4; reference from the closed form."""
    n_steps = int(round(d.tau / dt))
    y, yd, _ = (a[:, 0] for a in d.closed_form([0.0], reverse))

    def f(t, state):
        ref_y, ref_yd, ref_ydd = (a[:, 0] for a in d.closed_form([t], reverse))
        pos, vel = state[: d.n_dofs], state[d.n_dofs :]
        acc = dmp.dmp_acceleration(pos, vel, ref_y, ref_yd, ref_ydd, d.stiffness, d.damping)
        return np.concatenate([vel, acc])

    x = np.concatenate([y, yd])
    for k in range(n_steps):
        t = k * dt
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x[: d.n_dofs]


@pytest.mark.parametrize("reverse", [False, True])
def test_closed_form_equals_the_integrated_dynamics_without_coupling(reverse):
    d = Dmp(dmp_path.fit_weights(smooth_demo(10), 10), tau=1.0, y0=[0.0, 1.0], g=[1.0, 0.5])
    # RK4 of Eq. 3 ends on the closed form to 1e-8 (the error of RK4 at dt = 2 ms).
    end = _rk4_eq3(d, 0.002, reverse)
    target = d.y0 if reverse else d.g
    np.testing.assert_allclose(end, target, atol=1e-8, rtol=0)
    # Dmp.rollout (semi-implicit Euler) converges to the closed form at first order.
    errors = []
    for dt in (1e-3, 1e-4):
        t, y, _ = d.rollout(dt, reverse=reverse)
        errors.append(np.abs(y - d.closed_form(t, reverse)[0]).max())
    assert errors[1] < 2e-4
    assert 5 < errors[0] / errors[1] < 20


def test_reverse_execution_retracts_along_the_same_path_and_ends_at_the_start():
    d = Dmp(dmp_path.fit_weights(smooth_demo(11), 10), tau=1.5, y0=[0.2, 0.3], g=[0.9, -0.4])
    t = np.linspace(0.0, d.tau, 61)
    fwd, fwd_v, _ = d.closed_form(t)
    rev, rev_v, _ = d.closed_form(d.tau - t, reverse=True)
    np.testing.assert_allclose(rev, fwd, atol=1e-12)
    np.testing.assert_allclose(rev_v[:, 1:-1], -fwd_v[:, 1:-1], atol=1e-12)
    np.testing.assert_allclose(d.closed_form([d.tau], reverse=True)[0][:, 0], d.y0, atol=1e-12)
    np.testing.assert_allclose(d.closed_form([0.0], reverse=True)[0][:, 0], d.g, atol=1e-12)
    np.testing.assert_allclose(d.phase([0.0, d.tau], reverse=True), [1.0, 0.0])
    _, y, _ = d.rollout(1e-3, reverse=True)
    np.testing.assert_allclose(y[:, -1], d.y0, atol=1e-3)


def test_coupling_acceleration_moves_the_rollout_by_c_over_k_at_steady_state():
    d = Dmp(dmp_path.fit_weights(smooth_demo(12), 10), tau=3.0, stiffness=400.0)
    c = np.array([2.0, -4.0])
    t, y, _ = d.rollout(1e-4, coupling=lambda t, y, yd: c)
    ref = d.closed_form(t)[0]
    np.testing.assert_allclose(y[:, -1] - ref[:, -1], c / 400.0, rtol=2e-3)


def test_error_dynamics_discretisation_matches_the_critically_damped_solution():
    k = 300.0
    omega = np.sqrt(k)
    h = 0.01
    a, b = dmp.error_dynamics_discretization(k, 2 * omega, h, 2)
    assert a.shape == (2, 2, 2) and b.shape == (2, 2)
    np.testing.assert_allclose(a[0, 0, 0], (1 + omega * h) * np.exp(-omega * h), rtol=1e-13)
    np.testing.assert_allclose(b[0, 0], (1 - (1 + omega * h) * np.exp(-omega * h)) / k, rtol=1e-10)


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "weights",
    [np.zeros(10), np.zeros((2, 1)), np.zeros((2, 3, 4)), [[0.0, np.nan]], [[np.inf, 0.0]]],
)
def test_bad_weights_are_rejected_naming_weights(weights):
    with pytest.raises(ValueError, match="weights"):
        dmp_path.decode(weights, T)
    with pytest.raises(ValueError, match="weights"):
        Dmp(weights)


def test_weights_with_the_wrong_number_of_kernels_are_rejected():
    with pytest.raises(ValueError, match="weights"):
        dmp_path.check_weights(np.zeros((2, 5)), n_kernels=6)


@pytest.mark.parametrize("k", [1, 0, -3, 2.5, np.nan, "10", True])
def test_fewer_than_two_kernels_or_non_integers_are_rejected(k):
    with pytest.raises(ValueError, match="n_kernels"):
        dmp_path.kernel_matrix(T, k)
    with pytest.raises(ValueError, match="n_kernels"):
        dmp_path.fit_weights(smooth_demo(), k)
    with pytest.raises(ValueError, match="n_kernels"):
        dmp_path.refit(np.zeros((2, 5)), k)


@pytest.mark.parametrize("tau", [0.0, -1.0, np.nan, np.inf])
def test_non_positive_or_non_finite_tau_is_rejected(tau):
    with pytest.raises(ValueError, match="tau"):
        Dmp(np.zeros((2, 5)), tau=tau)
    with pytest.raises(ValueError, match="tau"):
        dmp_path.closed_form_trajectory(np.zeros((2, 5)), T, tau)
    with pytest.raises(ValueError, match="tau"):
        Dmp.from_demo(smooth_demo(), tau=tau, n_kernels=5)


def test_non_finite_values_are_rejected_naming_the_argument():
    w = np.zeros((2, 5))
    y = smooth_demo()
    y[1, 7] = np.nan
    with pytest.raises(ValueError, match="y contains non-finite"):
        dmp_path.fit_weights(y, 5)
    with pytest.raises(ValueError, match="phase s"):
        dmp_path.decode(w, [0.0, np.inf])
    with pytest.raises(ValueError, match="y0"):
        dmp_path.generalize(w, T, [np.nan, 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="g contains"):
        dmp_path.generalize(w, T, [0.0, 0.0], [1.0, np.inf])
    with pytest.raises(ValueError, match="t contains"):
        Dmp(w).closed_form([0.0, np.nan])
    with pytest.raises(ValueError, match="stiffness"):
        Dmp(w, stiffness=np.nan)
    with pytest.raises(ValueError, match="damping"):
        Dmp(w, damping=-1.0)


def test_other_bad_arguments_are_rejected_naming_them():
    w = np.zeros((2, 5))
    with pytest.raises(ValueError, match="y0"):
        dmp_path.generalize(w, T, [0.0, 0.0, 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="g must have shape"):
        Dmp(w, g=[1.0])
    with pytest.raises(ValueError, match="y must have shape"):
        dmp_path.fit_weights(np.zeros(10), 5)
    with pytest.raises(ValueError, match="method"):
        dmp_path.fit_weights(smooth_demo(), 5, method="gp")
    with pytest.raises(ValueError, match="constrain_ends"):
        dmp_path.fit_weights(smooth_demo(), 5, method="lwr", constrain_ends=True)
    with pytest.raises(ValueError, match="kernel_width_factor"):
        dmp_path.kernel_matrix(T, 5, kernel_width_factor=0.0)
    with pytest.raises(ValueError, match="derivative"):
        dmp_path.kernel_matrix(T, 5, derivative=3)
    with pytest.raises(ValueError, match="dt"):
        Dmp(w).rollout(0.0)
    with pytest.raises(ValueError, match="time_step"):
        dmp.error_dynamics_discretization(300.0, 30.0, -0.1, 2)


def test_start_and_goal_given_as_column_vectors_are_accepted():
    w = dmp_path.fit_weights(smooth_demo(), 10)
    d = Dmp(w, y0=[[0.0], [1.0]], g=[[1.0], [0.0]])
    y, _, _ = d.closed_form([0.0, d.tau])
    np.testing.assert_allclose(y, [[0.0, 1.0], [1.0, 0.0]], atol=1e-12)


def test_kernels_stay_normalised_far_outside_the_phase_range():
    s = np.array([-50.0, -3.0, 0.5, 4.0, 80.0])
    for k in (2, 10, 60):
        phi = dmp_path.kernel_matrix(s, k)
        assert np.isfinite(phi).all()
        np.testing.assert_allclose(phi.sum(axis=0), 1.0, atol=1e-14)
        # Far outside, the nearest kernel takes all the weight.
        assert phi[0, 0] > 0.999 and phi[-1, -1] > 0.999


def test_mirror_about_start_reflects_the_chosen_dofs_through_their_start():
    s = np.linspace(0, 1, 50)
    w = dmp_path.fit_weights(np.vstack([0.2 + 0.5 * s, np.sin(3 * s), s**2]), 10)
    m = dmp_path.mirror_about_start(w, [0, 2])
    y, ym = dmp_path.decode(w, s), dmp_path.decode(m, s)
    np.testing.assert_allclose(ym[[0, 2]], 2 * y[[0, 2], :1] - y[[0, 2]], atol=1e-12)
    np.testing.assert_allclose(ym[1], y[1], atol=1e-15)
    np.testing.assert_allclose(dmp_path.mirror_about_start(m, [0, 2]), w, atol=1e-12)


def test_shapes_that_contradict_the_layout_are_refused():
    """Paths are (n_dofs, n_points) with n_dofs < n_points; weights (n_dofs, K), n_dofs <= K."""
    y = smooth_demo()  # (2, N)
    assert dmp_path.fit_weights(y, 10).shape == (2, 10)
    with pytest.raises(InputError, match=r"n_dofs < n_points.*transposed"):
        dmp_path.fit_weights(y.T, 10)  # (N, 2): would be N DoFs of 2 points
    for shape in ((2, 2), (5, 5), (1, 1)):
        with pytest.raises(InputError, match="y must have shape"):
            dmp_path.fit_weights(np.zeros(shape), 4)
    assert dmp_path.fit_weights(np.zeros((2, 3)), 4).shape == (2, 4)
    with pytest.raises(InputError, match="n_dofs <= n_kernels"):
        dmp_path.fit_weights(np.zeros((3, 50)), 2)
    w = dmp_path.fit_weights(y, 10)
    with pytest.raises(InputError, match=r"n_dofs <= n_kernels; got \(10, 2\)"):
        dmp_path.decode(w.T, T)
    with pytest.raises(InputError, match="n_dofs <= n_kernels"):
        Dmp(w.T)
    assert dmp_path.decode(np.eye(2), T).shape == (2, len(T))  # square: 2 DoFs, 2 kernels
