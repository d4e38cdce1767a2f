"""The path of a Dynamic Movement Primitive (the paper's Section II, Eq. 1 and 2), pure numpy:
kernels, weight fitting, generalisation, and the path's closed form in time.

Weight layout everywhere: ``W`` is an array of shape (n_dofs, n_kernels), one row per DoF;
paths are arrays of shape (n_dofs, n_points), one row per DoF. A transposed array would be read
as another layout without an error, so the entry points refuse the shapes that contradict it
(`check_weights_shape`, `check_path_shape`): a DMP has at least as many kernels as DoFs
(n_dofs <= n_kernels) and a path more points than DoFs (n_dofs < n_points). A square (2, 2)
weight matrix is read as 2 DoFs by 2 kernels; a (2, 2) path is refused.
The phase ``s`` runs from 0 to 1 over the duration ``tau`` (seconds): ds/dt = 1 / tau.
Refused input raises `rgb2dmp.system.errors.InputError` (a ValueError) naming the argument.

Forms:
  * Reparameterised (what the network predicts): y_s(s) = W' phi(s).
  * Generalised (Eq. 2): y_s(s) = K_s (W phi(s) - y0_hat) + y0 with
    K_s = diag((g - y0) / (g_hat - y0_hat)), g_hat = W phi(1), y0_hat = W phi(0).
The dynamical system that follows the path (Eq. 3) is `rgb2dmp.system.dmp`; without coupling
and started on the path it stays on it, so `closed_form_trajectory` is its exact solution.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from rgb2dmp.system.errors import InputError

__all__ = [
    "DEFAULT_KERNEL_WIDTH_FACTOR",
    "DEGENERATE_SPAN_FRACTION",
    "TAU_RANGE",
    "check_n_kernels",
    "check_path_shape",
    "check_point",
    "check_tau",
    "check_weights",
    "check_weights_shape",
    "closed_form_trajectory",
    "decode",
    "fit_weights",
    "generalize",
    "kernel_centers",
    "kernel_matrix",
    "kernel_widths",
    "mirror_about_start",
    "phase",
    "refit",
    "scale_about_start",
    "spatial_scaling",
]

DEFAULT_KERNEL_WIDTH_FACTOR = 1.5

DEGENERATE_SPAN_FRACTION = 0.1
"""Eq. 2 divides by the demo's net displacement g_hat - y0_hat; on a DoF where that is at most
this fraction of the demo's extent there (the range of W phi(s) over s in [0, 1]), the path
nearly returns to its start and `spatial_scaling` translates and shears it instead of scaling.
Eq. 2 makes the generalised path's extent in a DoF |g - y0| times extent / |g_hat - y0_hat|:
at the limit 10 times the new start-goal distance, below it without bound (a loop whose net
displacement is 0.24 % of its 0.6 extent takes K_s = 138 for a new goal 0.2 away: an extent of
83). The real demos move monotonically in x and y (net displacement >= 99.99 % of the extent),
far from the limit."""

TAU_RANGE = (1e-6, 1e6)
"""Durations tau (s) a DMP takes, a microsecond to 11.6 days: every motion here lies within,
and it lies well inside where the time derivatives (divided by tau and tau^2) stay finite in
float64 (tau^2 overflows beyond about 1e154 s, 1 / tau^2 below about 1e-154 s: accelerations
of inf and NaN)."""

_FIXED_PHASES = {"ends": np.array([0.0, 1.0]), "extent": np.linspace(0.0, 1.0, 201)}
"""Phases whose kernels are cached: the path's two ends, and where a DoF's extent is measured
for the guard above (201, equally spaced on [0, 1])."""


def _check_finite(name: str, value: np.ndarray) -> None:
    if not np.all(np.isfinite(value)):
        raise InputError(f"{name} contains non-finite values (NaN or inf)")


def check_weights_shape(n_dofs: int, n_kernels: int, name: str = "weights") -> None:
    """Refuses a weight layout (n_dofs, n_kernels) that contradicts "one row per DoF":
    n_dofs >= 1, n_kernels >= 2 and n_dofs <= n_kernels (more rows than columns is a transposed
    (n_kernels, n_dofs) matrix)."""
    if n_dofs < 1 or n_kernels < 2:
        raise InputError(
            f"{name} must have shape (n_dofs >= 1, n_kernels >= 2); got ({n_dofs}, {n_kernels})"
        )
    if n_dofs > n_kernels:
        raise InputError(
            f"{name} must have shape (n_dofs, n_kernels) with n_dofs <= n_kernels; got "
            f"({n_dofs}, {n_kernels}), more DoFs than kernels: a transposed weight matrix?"
        )


def check_path_shape(shape: tuple[int, ...], name: str = "y") -> None:
    """Refuses a path shape that contradicts (n_dofs, n_points): two dimensions, n_dofs >= 1,
    n_points >= 2 and n_dofs < n_points (a path has more points than DoFs; an (n_points, n_dofs)
    array is a transposed path)."""
    if len(shape) != 2 or shape[0] < 1 or shape[1] < 2:
        raise InputError(f"{name} must have shape (n_dofs, n_points >= 2); got {shape}")
    if shape[0] >= shape[1]:
        raise InputError(
            f"{name} must have shape (n_dofs, n_points) with n_dofs < n_points; got {shape}, "
            "no more points than DoFs: a transposed (n_points, n_dofs) path?"
        )


def check_weights(weights, n_kernels: int | None = None) -> np.ndarray:
    """Validates a weight matrix, shape (n_dofs, n_kernels) with n_dofs <= n_kernels
    (`check_weights_shape`), and returns it as float array."""
    w = np.asarray(weights, dtype=float)
    if w.ndim != 2:
        raise InputError(f"weights must have shape (n_dofs, n_kernels); got shape {w.shape}")
    if n_kernels is not None and w.shape[1] != n_kernels:
        raise InputError(f"weights must have {n_kernels} columns (n_kernels); got {w.shape}")
    check_weights_shape(*w.shape)
    _check_finite("weights", w)
    return w


def check_tau(tau: float) -> float:
    """Validates the duration tau (s), which must lie in TAU_RANGE."""
    tau = float(tau)
    lo, hi = TAU_RANGE
    if not np.isfinite(tau) or not lo <= tau <= hi:
        raise InputError(f"tau must be a duration in [{lo:g}, {hi:g}] s; got {tau}")
    return tau


def check_n_kernels(n_kernels) -> int:
    """Validates the number of kernels K (an integer >= 2) and returns it as int."""
    if isinstance(n_kernels, (bool, np.bool_)) or not isinstance(
        n_kernels, (int, np.integer, float, np.floating)
    ):
        raise InputError(f"n_kernels must be an integer >= 2; got {n_kernels!r}")
    if not np.isfinite(n_kernels) or int(n_kernels) != n_kernels or n_kernels < 2:
        raise InputError(f"n_kernels must be an integer >= 2; got {n_kernels!r}")
    return int(n_kernels)


def kernel_centers(n_kernels: int) -> np.ndarray:
    """Equally spaced kernel centres on [0, 1], shape (n_kernels,)."""
    return np.linspace(0.0, 1.0, check_n_kernels(n_kernels))


def kernel_widths(
    n_kernels: int, kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR
) -> np.ndarray:
    """Inverse widths h_i = 1 / (a_h (c_{i+1} - c_i))^2 with h_N = h_{N-1}, shape (n_kernels,)."""
    if (
        not isinstance(kernel_width_factor, (int, float, np.integer, np.floating))
        or not np.isfinite(kernel_width_factor)
        or kernel_width_factor <= 0
    ):
        raise InputError(
            f"kernel_width_factor must be a finite number > 0; got {kernel_width_factor!r}"
        )
    c = kernel_centers(n_kernels)
    h = 1.0 / (kernel_width_factor * np.diff(c)) ** 2
    return np.append(h, h[-1])  # all equal: the centres are equally spaced


def _phase(s) -> np.ndarray:
    s = np.atleast_1d(np.asarray(s, dtype=float))
    if s.ndim != 1:
        raise InputError(f"phase s must be a scalar or 1-D array; got shape {s.shape}")
    _check_finite("phase s", s)
    return s


def _phase_in_range(s) -> np.ndarray:
    """`_phase`, refusing values outside the motion's phase range [0, 1]."""
    s = _phase(s)
    if s.min() < 0.0 or s.max() > 1.0:
        raise InputError(
            f"phase s must lie in [0, 1] (0 at the start, 1 at the goal); got values in "
            f"[{s.min():g}, {s.max():g}]"
        )
    return s


@lru_cache(maxsize=64)
def _kernel_geometry(n_kernels, kernel_width_factor) -> tuple[np.ndarray, np.ndarray]:
    """Read-only centres and widths as columns, shape (n_kernels, 1) each (validated, cached)."""
    c = kernel_centers(n_kernels)[:, None]
    h = kernel_widths(n_kernels, kernel_width_factor)[:, None]
    c.flags.writeable = False
    h.flags.writeable = False
    return c, h


@lru_cache(maxsize=128)
def _fixed_kernels(which: str, n_kernels, kernel_width_factor) -> np.ndarray:
    """Read-only phi at the phases _FIXED_PHASES[which], shape (n_kernels, n_phases) (cached)."""
    phi = _kernel_stack(_FIXED_PHASES[which], n_kernels, kernel_width_factor, 0)[0]
    phi.flags.writeable = False
    return phi


def _kernels_at(which: str, n_kernels, kernel_width_factor) -> np.ndarray:
    try:
        return _fixed_kernels(which, n_kernels, kernel_width_factor)
    except TypeError:  # unhashable arguments: let the validators name them
        return kernel_matrix(_FIXED_PHASES[which], n_kernels, kernel_width_factor)


def _ends(n_kernels, kernel_width_factor) -> np.ndarray:
    """[phi(0), phi(1)], shape (n_kernels, 2)."""
    return _kernels_at("ends", n_kernels, kernel_width_factor)


def _kernel_stack(s: np.ndarray, n_kernels: int, kernel_width_factor: float, max_derivative: int):
    """phi and its phase derivatives up to max_derivative, a list of (n_kernels, n_points)."""
    try:
        c, h = _kernel_geometry(n_kernels, kernel_width_factor)
    except TypeError:  # unhashable arguments: let the validators name them
        c, h = kernel_centers(n_kernels)[:, None], kernel_widths(n_kernels, kernel_width_factor)
        h = h[:, None]
    d = s[None, :] - c
    # In place where d is not needed again: temporaries of this size cost more than the math.
    e = d * d if max_derivative else np.square(d, out=d)
    e *= -h
    # Subtracting each point's largest exponent keeps the normalisation finite far from [0, 1].
    # The widths are all equal, so the largest is the nearest centre's: O(n_points), no max().
    nearest = np.clip(np.rint(s * (n_kernels - 1)), 0, n_kernels - 1).astype(np.intp)
    e -= e[nearest, np.arange(s.shape[0])]
    phi = np.exp(e, out=e)
    phi *= 1.0 / phi.sum(axis=0)
    out = [phi]
    if max_derivative >= 1:
        # psi' = -2 h d psi; phi' = phi (a - a_bar) with a = psi' / psi, a_bar = sum phi a.
        a = -2.0 * h * d
        a_bar = (phi * a).sum(axis=0, keepdims=True)
        dphi = phi * (a - a_bar)
        out.append(dphi)
        if max_derivative >= 2:
            # a' = -2 h; phi'' = phi' (a - a_bar) + phi (a' - a_bar'),
            # a_bar' = sum (phi' a + phi a').
            da = -2.0 * h
            da_bar = (dphi * a + phi * da).sum(axis=0, keepdims=True)
            out.append(dphi * (a - a_bar) + phi * (da - da_bar))
    return out


def _check_derivative(derivative) -> int:
    if derivative not in (0, 1, 2) or isinstance(derivative, bool):
        raise InputError(f"derivative must be 0, 1 or 2; got {derivative!r}")
    return int(derivative)


def kernel_matrix(
    s, n_kernels: int, kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR, derivative: int = 0
) -> np.ndarray:
    """Normalised Gaussian kernels phi(s) (paper Eq. 1) or their phase derivatives.

    phi_i(s) = psi_i(s) / sum_j psi_j(s), psi_i(s) = exp(-h_i (s - c_i)^2).

    Args:
        s: phase values, shape (n_points,) (or a scalar).
        n_kernels: K.
        kernel_width_factor: a_h.
        derivative: 0 for phi, 1 for d phi / ds, 2 for d^2 phi / ds^2 (analytic).

    Returns:
        Array, shape (n_kernels, n_points).

    Raises:
        InputError: bad n_kernels, kernel_width_factor, derivative or non-finite s.
    """
    derivative = _check_derivative(derivative)
    return _kernel_stack(_phase(s), n_kernels, kernel_width_factor, derivative)[derivative]


def fit_weights(
    y,
    n_kernels: int,
    s=None,
    *,
    method: str = "ls",
    constrain_ends: bool = False,
    kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR,
    regularization: float = 1e-8,
) -> np.ndarray:
    """Fits W so that W phi(s) reproduces a demonstrated position path.

    Args:
        y: demonstrated positions, shape (n_dofs, n_points), n_dofs < n_points
            (`check_path_shape`: an (n_points, n_dofs) path is refused).
        n_kernels: K, >= n_dofs.
        s: phase of each point, shape (n_points,), in [0, 1] and not all equal; default
            equally spaced on [0, 1].
        method: "ls" (regularised least squares over all kernels) or "lwr" (locally weighted
            regression: each weight fitted on its own kernel's activation).
        constrain_ends: if True, W phi(0) and W phi(1) equal the demo's first and last point
            exactly (equality-constrained least squares; "ls" only).
        kernel_width_factor: a_h.
        regularization: ridge term on the normal equations (dimensionless).

    Returns:
        W, shape (n_dofs, n_kernels).

    Raises:
        InputError: a shape that contradicts the layouts (`check_path_shape`,
            `check_weights_shape`), non-finite values, a bad s (outside [0, 1], all equal),
            method or regularization.
    """
    y = np.asarray(y, dtype=float)
    check_path_shape(y.shape)
    _check_finite("y", y)
    if s is None:
        s = np.linspace(0.0, 1.0, y.shape[1])
    s = _phase_in_range(s)
    if s.shape[0] != y.shape[1]:
        raise InputError(f"s has {s.shape[0]} points but y has {y.shape[1]}")
    if s.min() == s.max():
        raise InputError(
            f"phase s must not be all equal (all {s[0]:g}): a fit needs points at distinct phases"
        )
    if not np.isfinite(regularization) or regularization < 0:
        raise InputError(f"regularization must be finite and >= 0; got {regularization}")
    n_kernels = check_n_kernels(n_kernels)
    check_weights_shape(y.shape[0], n_kernels, "the fitted weights")
    phi = kernel_matrix(s, n_kernels, kernel_width_factor)  # (K, N)
    if method == "lwr":
        if constrain_ends:
            raise InputError("constrain_ends is supported by method='ls' only")
        psi = np.exp(
            -kernel_widths(n_kernels, kernel_width_factor)[:, None]
            * (s[None, :] - kernel_centers(n_kernels)[:, None]) ** 2
        )
        # Each kernel i minimises sum_j psi_i(s_j) (y_j - w_i)^2: the mean of the targets
        # weighted by its own (unnormalised) activation.
        return (y @ psi.T) / (psi.sum(axis=1)[None, :] + regularization)
    if method != "ls":
        raise InputError(f"method must be 'ls' or 'lwr'; got {method!r}")
    a = phi @ phi.T + regularization * np.eye(n_kernels)
    b = phi @ y.T  # (K, n)
    if not constrain_ends:
        return np.linalg.solve(a, b).T
    ends = kernel_matrix([0.0, 1.0], n_kernels, kernel_width_factor)  # (K, 2)
    kkt = np.block([[a, ends], [ends.T, np.zeros((2, 2))]])
    rhs = np.vstack([b, y[:, [0, -1]].T])
    return np.linalg.solve(kkt, rhs)[:n_kernels].T


def decode(weights, s, kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR, derivative=0):
    """Reparameterised path y_s = W' phi(s) (or its phase derivative), shape (n_dofs, n_points)."""
    w = check_weights(weights)
    return w @ kernel_matrix(s, w.shape[1], kernel_width_factor, derivative)


def refit(
    weights,
    n_kernels: int,
    kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR,
    n_points: int = 200,
) -> np.ndarray:
    """Refits a weight matrix to another number of kernels, keeping start and end exactly."""
    s = np.linspace(0.0, 1.0, n_points)
    y = decode(weights, s, kernel_width_factor)
    return fit_weights(
        y, n_kernels, s, constrain_ends=True, kernel_width_factor=kernel_width_factor
    )


def spatial_scaling(weights, y0, g, kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR):
    """Returns (K_s, offset_slope, y0_hat) of the generalisation to new start y0 and goal g.

    y_s(s) = K_s (W phi(s) - y0_hat) + y0 + s * offset_slope.

    On a DoF where |g_hat - y0_hat| <= DEGENERATE_SPAN_FRACTION times the demo's extent there
    (the demo ends near where it started; a span within rounding of the weights' magnitude, a
    constant DoF included, counts as zero) the ratio (g - y0) / (g_hat - y0_hat) is undefined or
    blows the path's shape up; there K_s = 1 and the path is translated to y0 and sheared
    linearly in phase by (g - y0) - (g_hat - y0_hat), so that start and goal are still reached
    exactly. Elsewhere offset_slope = 0 and this is the paper's Eq. 2.

    Args:
        weights: W, shape (n_dofs, n_kernels).
        y0: new start, shape (n_dofs,).
        g: new goal, shape (n_dofs,).
        kernel_width_factor: a_h.

    Returns:
        (K_s, offset_slope, y0_hat), each shape (n_dofs,).
    """
    w = check_weights(weights)
    y0 = check_point("y0", y0, w.shape[0])
    g = check_point("g", g, w.shape[0])
    ends = w @ _ends(w.shape[1], kernel_width_factor)
    y0_hat, g_hat = ends[:, 0], ends[:, 1]
    span_hat = g_hat - y0_hat
    profile = w @ _kernels_at("extent", w.shape[1], kernel_width_factor)
    rounding = 64.0 * np.finfo(float).eps * np.abs(w).max(axis=1)
    limit = np.maximum(DEGENERATE_SPAN_FRACTION * np.ptp(profile, axis=1), rounding)
    degenerate = np.abs(span_hat) <= limit
    k_s = np.where(degenerate, 1.0, (g - y0) / np.where(degenerate, 1.0, span_hat))
    slope = np.where(degenerate, (g - y0) - span_hat, 0.0)
    return k_s, slope, y0_hat


def scale_about_start(weights, scale, kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR):
    """Weights of the path scaled about its start: Eq. 2 with g = y0_hat + scale (g_hat - y0_hat).

    The start is kept (y0 = y0_hat) and K_s = diag(scale); the kernels sum to one, so the
    generalised path is again a reparameterised one, W' = K_s W + (I - K_s) y0_hat 1^T.

    Args:
        weights: W, shape (n_dofs, n_kernels).
        scale: per-DoF factor on the path's extent, shape (n_dofs,) or a scalar; finite, > 0.
        kernel_width_factor: a_h.

    Returns:
        W', shape (n_dofs, n_kernels): W' phi(s) = y0_hat + K_s (W phi(s) - y0_hat).
    """
    w = check_weights(weights)
    k_s = np.broadcast_to(np.asarray(scale, dtype=float), (w.shape[0],))
    if not np.all(np.isfinite(k_s)) or np.any(k_s <= 0):
        raise InputError(f"scale must be finite and > 0 per DoF; got {scale!r}")
    return _about_start(w, k_s, kernel_width_factor)


def mirror_about_start(
    weights, dofs, kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR
) -> np.ndarray:
    """Weights of the path mirrored about its start in the DoFs ``dofs``: y' = 2 y0_hat - y
    there (`scale_about_start` with a factor of -1), the other DoFs unchanged.

    Args:
        weights: W, shape (n_dofs, n_kernels).
        dofs: indices of the mirrored rows.
        kernel_width_factor: a_h.
    """
    w = check_weights(weights)
    k_s = np.ones(w.shape[0])
    k_s[np.asarray(dofs, dtype=int)] = -1.0
    return _about_start(w, k_s, kernel_width_factor)


def _about_start(w: np.ndarray, k_s: np.ndarray, kernel_width_factor: float) -> np.ndarray:
    y0_hat = w @ _ends(w.shape[1], kernel_width_factor)[:, 0]
    return k_s[:, None] * w + ((1.0 - k_s) * y0_hat)[:, None]


def check_point(name: str, value, n_dofs: int) -> np.ndarray:
    """Validates a finite point of shape (n_dofs,) called name; returns it as float array."""
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (n_dofs,):
        raise InputError(f"{name} must have shape ({n_dofs},) to match weights; got {v.shape}")
    _check_finite(name, v)
    return v


def _generalized(w, phi_k, s, y0, k_s, slope, y0_hat, derivative):
    """d^k y_s / ds^k of Eq. 2 (with the degenerate fallback) from phi's k-th derivative."""
    y = k_s[:, None] * (w @ phi_k)
    if derivative == 0:
        return y + (y0 - k_s * y0_hat)[:, None] + slope[:, None] * s[None, :]
    if derivative == 1:
        return y + slope[:, None]
    return y


def generalize(weights, s, y0, g, kernel_width_factor=DEFAULT_KERNEL_WIDTH_FACTOR, derivative=0):
    """Generalised path y_s(s) for a new start y0 and goal g (Eq. 2), shape (n_dofs, n_points).

    s: phases in [0, 1] (a scalar or shape (n_points,)); Eq. 2 runs from y0 at s = 0 to g at
    s = 1 and is not extrapolated. derivative selects d^k y_s / ds^k (k = 0, 1, 2); divide by
    tau^k for time derivatives. y_s(0) = y0 and y_s(1) = g exactly (to rounding), also in the
    degenerate case documented in `spatial_scaling`.

    Raises:
        InputError: bad weights, y0, g or derivative; a phase outside [0, 1] or non-finite.
    """
    derivative = _check_derivative(derivative)
    w = check_weights(weights)
    k_s, slope, y0_hat = spatial_scaling(w, y0, g, kernel_width_factor)
    y0 = check_point("y0", y0, w.shape[0])
    s_arr = _phase_in_range(s)
    phi_k = _kernel_stack(s_arr, w.shape[1], kernel_width_factor, derivative)[derivative]
    return _generalized(w, phi_k, s_arr, y0, k_s, slope, y0_hat, derivative)


def phase(t, tau: float, reverse: bool = False) -> np.ndarray:
    """Phase s at times t (s) after the start: t / tau clamped to [0, 1]; 1 - that if reverse.

    Args:
        t: times since the start of the motion (s), scalar or shape (n_points,).
        tau: duration (s), > 0.
        reverse: run the phase from 1 to 0 (retract along the same path).

    Returns:
        Array, shape (n_points,).
    """
    tau = check_tau(tau)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    _check_finite("t", t)
    s = np.clip(t / tau, 0.0, 1.0)
    return 1.0 - s if reverse else s


def closed_form_trajectory(
    weights,
    t,
    tau: float,
    y0=None,
    g=None,
    kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR,
    reverse: bool = False,
):
    """Position, velocity and acceleration of y_s(s(t)) and the phase, at times t after the start.

    This is the solution of Eq. 3 without coupling, started on the path. Before the start
    (t < 0) and from the end on (t >= tau) the phase is clamped, the position held and
    velocity and acceleration are zero.

    Args:
        weights: W, shape (n_dofs, n_kernels).
        t: times since the start of the motion (s), scalar or shape (n_points,).
        tau: duration (s), > 0.
        y0, g: start and goal, shape (n_dofs,); None for those of W (the reparameterised form).
        kernel_width_factor: a_h.
        reverse: run the phase from 1 to 0: start at g, end at y0, along the same path.

    Returns:
        (y, yd, ydd, s): y in the units of W, yd in those per s, ydd per s^2, each shape
        (n_dofs, n_points); s shape (n_points,).
    """
    w = check_weights(weights)
    tau = check_tau(tau)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    s = phase(t, tau, reverse)
    phis = _kernel_stack(s, w.shape[1], kernel_width_factor, 2)
    if y0 is None and g is None:  # the reparameterised form: Eq. 2 with K_s = I
        y0 = y0_hat = w @ _ends(w.shape[1], kernel_width_factor)[:, 0]
        k_s, slope = np.ones(w.shape[0]), np.zeros(w.shape[0])
    else:
        ends = w @ _ends(w.shape[1], kernel_width_factor)
        y0 = ends[:, 0] if y0 is None else y0
        g = ends[:, 1] if g is None else g
        k_s, slope, y0_hat = spatial_scaling(w, y0, g, kernel_width_factor)
        y0 = check_point("y0", y0, w.shape[0])
    moving = ((t >= 0.0) & (t < tau)).astype(float)[None, :]
    sign = -1.0 if reverse else 1.0
    y, dy, ddy = (_generalized(w, phis[k], s, y0, k_s, slope, y0_hat, k) for k in range(3))
    return y, sign * dy / tau * moving, ddy / tau**2 * moving, s
