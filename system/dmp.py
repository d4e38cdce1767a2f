"""Dynamic Movement Primitive math (the paper's Section II), pure numpy.

Weight layout everywhere: ``W`` is an array of shape (n_dofs, n_kernels), one row per DoF.
The phase ``s`` runs from 0 to 1 over the duration ``tau`` (seconds): ds/dt = 1 / tau.

Forms:
  * Reparameterised (what the network predicts): y_s(s) = W' phi(s).
  * Generalised (Eq. 2): y_s(s) = K_s (W phi(s) - y0_hat) + y0 with
    K_s = diag((g - y0) / (g_hat - y0_hat)), g_hat = W phi(1), y0_hat = W phi(0).
  * Dynamical system (Eq. 3): ydd = ydd_s - D (yd - yd_s) - K (y - y_s) + coupling.
Without coupling and started on the path, y(t) = y_s(t), so the closed form is exact.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

DEFAULT_KERNEL_WIDTH_FACTOR = 1.5
# On a DoF where |g_hat - y0_hat| is below this, spatial scaling is ill-conditioned: see
# `spatial_scaling`.
SCALING_EPS = 1e-6


def _check_finite(name: str, value: np.ndarray) -> None:
    if not np.all(np.isfinite(value)):
        raise ValueError(f"{name} contains non-finite values (NaN or inf)")


def check_weights(weights, n_kernels: int | None = None) -> np.ndarray:
    """Validates a weight matrix, shape (n_dofs, n_kernels), and returns it as float array."""
    w = np.asarray(weights, dtype=float)
    if w.ndim != 2:
        raise ValueError(f"weights must have shape (n_dofs, n_kernels); got shape {w.shape}")
    if w.shape[1] < 2:
        raise ValueError(f"weights need n_kernels >= 2 columns; got shape {w.shape}")
    if n_kernels is not None and w.shape[1] != n_kernels:
        raise ValueError(f"weights must have {n_kernels} columns (n_kernels); got {w.shape}")
    _check_finite("weights", w)
    return w


def check_tau(tau: float) -> float:
    """Validates the duration tau (s), which must be finite and > 0."""
    tau = float(tau)
    if not np.isfinite(tau) or tau <= 0.0:
        raise ValueError(f"tau must be a finite duration > 0 s; got {tau}")
    return tau


def kernel_centers(n_kernels: int) -> np.ndarray:
    """Equally spaced kernel centres on [0, 1], shape (n_kernels,)."""
    if int(n_kernels) != n_kernels or n_kernels < 2:
        raise ValueError(f"n_kernels must be an integer >= 2; got {n_kernels}")
    return np.linspace(0.0, 1.0, int(n_kernels))


def kernel_widths(
    n_kernels: int, kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR
) -> np.ndarray:
    """Inverse widths h_i = 1 / (a_h (c_{i+1} - c_i))^2 with h_N = h_{N-1}, shape (n_kernels,)."""
    if not np.isfinite(kernel_width_factor) or kernel_width_factor <= 0:
        raise ValueError(f"kernel_width_factor must be > 0; got {kernel_width_factor}")
    c = kernel_centers(n_kernels)
    h = 1.0 / (kernel_width_factor * np.diff(c)) ** 2
    return np.append(h, h[-1])


def _phase(s) -> np.ndarray:
    s = np.atleast_1d(np.asarray(s, dtype=float))
    if s.ndim != 1:
        raise ValueError(f"phase s must be a scalar or 1-D array; got shape {s.shape}")
    _check_finite("phase s", s)
    return s


def kernel_matrix(
    s, n_kernels: int, kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR, derivative: int = 0
) -> np.ndarray:
    """Normalised Gaussian kernels phi(s) or their phase derivatives.

    Args:
        s: phase values, shape (n_points,) (or a scalar).
        n_kernels: K.
        kernel_width_factor: a_h.
        derivative: 0 for phi, 1 for d phi / ds, 2 for d^2 phi / ds^2.

    Returns:
        Array, shape (n_kernels, n_points).
    """
    s = _phase(s)
    c = kernel_centers(n_kernels)[:, None]
    h = kernel_widths(n_kernels, kernel_width_factor)[:, None]
    d = s[None, :] - c
    # Subtracting the per-point maximum exponent keeps the normalisation finite far from [0, 1].
    e = -h * d**2
    psi = np.exp(e - e.max(axis=0, keepdims=True))
    total = psi.sum(axis=0, keepdims=True)
    phi = psi / total
    if derivative == 0:
        return phi
    # psi' = -2 h d psi; phi' = phi (a - sum phi a) with a = psi'/psi.
    a = -2.0 * h * d
    a_bar = (phi * a).sum(axis=0, keepdims=True)
    dphi = phi * (a - a_bar)
    if derivative == 1:
        return dphi
    if derivative == 2:
        # a' = -2 h; phi'' = phi' (a - a_bar) + phi (a' - a_bar').
        da = -2.0 * h
        da_bar = (dphi * a + phi * da).sum(axis=0, keepdims=True)
        return dphi * (a - a_bar) + phi * (da - da_bar)
    raise ValueError(f"derivative must be 0, 1 or 2; got {derivative}")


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
        y: demonstrated positions, shape (n_dofs, n_points).
        n_kernels: K.
        s: phase of each point, shape (n_points,); default equally spaced on [0, 1].
        method: "ls" (regularised least squares over all kernels) or "lwr" (locally weighted
            regression: each weight fitted on its own kernel's activation).
        constrain_ends: if True, W phi(0) and W phi(1) equal the demo's first and last point
            exactly (equality-constrained least squares; "ls" only).
        kernel_width_factor: a_h.
        regularization: ridge term on the normal equations (dimensionless).

    Returns:
        W, shape (n_dofs, n_kernels).
    """
    y = np.asarray(y, dtype=float)
    if y.ndim != 2 or y.shape[1] < 2:
        raise ValueError(f"y must have shape (n_dofs, n_points >= 2); got {y.shape}")
    _check_finite("y", y)
    if s is None:
        s = np.linspace(0.0, 1.0, y.shape[1])
    s = _phase(s)
    if s.shape[0] != y.shape[1]:
        raise ValueError(f"s has {s.shape[0]} points but y has {y.shape[1]}")
    phi = kernel_matrix(s, n_kernels, kernel_width_factor)  # (K, N)
    if method == "lwr":
        if constrain_ends:
            raise ValueError("constrain_ends is supported by method='ls' only")
        psi = np.exp(
            -kernel_widths(n_kernels, kernel_width_factor)[:, None]
            * (s[None, :] - kernel_centers(n_kernels)[:, None]) ** 2
        )
        # Each kernel i minimises sum_j psi_i(s_j) (y_j - w_i)^2: the mean of the targets
        # weighted by its own (unnormalised) activation.
        return (y @ psi.T) / (psi.sum(axis=1)[None, :] + regularization)
    if method != "ls":
        raise ValueError(f"method must be 'ls' or 'lwr'; got {method!r}")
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

    On a DoF where |g_hat - y0_hat| < SCALING_EPS (the demo ends where it started) the ratio
    (g - y0) / (g_hat - y0_hat) is undefined; there K_s = 1 and the path is translated to y0 and
    sheared linearly in phase by (g - y0) - (g_hat - y0_hat), so that start and goal are still
    reached exactly. Elsewhere offset_slope = 0 and this is the paper's Eq. 2.
    """
    w = check_weights(weights)
    n = w.shape[0]
    y0 = np.asarray(y0, dtype=float).reshape(-1)
    g = np.asarray(g, dtype=float).reshape(-1)
    for name, v in (("y0", y0), ("g", g)):
        if v.shape != (n,):
            raise ValueError(f"{name} must have shape ({n},) to match weights; got {v.shape}")
        _check_finite(name, v)
    ends = w @ kernel_matrix([0.0, 1.0], w.shape[1], kernel_width_factor)
    y0_hat, g_hat = ends[:, 0], ends[:, 1]
    span_hat = g_hat - y0_hat
    degenerate = np.abs(span_hat) < SCALING_EPS
    k_s = np.where(degenerate, 1.0, (g - y0) / np.where(degenerate, 1.0, span_hat))
    slope = np.where(degenerate, (g - y0) - span_hat, 0.0)
    return k_s, slope, y0_hat


def generalize(weights, s, y0, g, kernel_width_factor=DEFAULT_KERNEL_WIDTH_FACTOR, derivative=0):
    """Generalised path y_s(s) for a new start y0 and goal g (Eq. 2), shape (n_dofs, n_points).

    derivative selects d^k y_s / ds^k (k = 0, 1, 2); divide by tau^k for time derivatives.
    """
    k_s, slope, y0_hat = spatial_scaling(weights, y0, g, kernel_width_factor)
    s_arr = _phase(s)
    y = k_s[:, None] * decode(weights, s_arr, kernel_width_factor, derivative)
    if derivative == 0:
        return y + (y0 - k_s * y0_hat)[:, None] + slope[:, None] * s_arr[None, :]
    if derivative == 1:
        return y + slope[:, None]
    return y


def dmp_acceleration(y, yd, y_s, yd_s, ydd_s, stiffness, damping, coupling=None):
    """Eq. 3: ydd = ydd_s - D (yd - yd_s) - K (y - y_s) + coupling, all shape (n_dofs,)."""
    ydd = ydd_s - damping * (yd - yd_s) - stiffness * (y - y_s)
    return ydd if coupling is None else ydd + coupling


@dataclass
class Dmp:
    """A DMP for n DoFs: weights, duration and the gains of its dynamical system.

    Attributes:
        weights: W, shape (n_dofs, n_kernels).
        tau: duration of the motion in s (phase rate 1 / tau).
        y0, g: start and goal, shape (n_dofs,); None means those of W (y0_hat, g_hat), i.e.
            the reparameterised form y_s = W phi(s).
        stiffness, damping: K (1/s^2) and D (1/s) of Eq. 3, scalars or shape (n_dofs,).
        kernel_width_factor: a_h.
    """

    weights: np.ndarray
    tau: float = 1.0
    y0: np.ndarray | None = None
    g: np.ndarray | None = None
    stiffness: float | np.ndarray = 300.0
    damping: float | np.ndarray = field(default=None)
    kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR

    def __post_init__(self):
        self.weights = check_weights(self.weights)
        self.tau = check_tau(self.tau)
        ends = decode(self.weights, [0.0, 1.0], self.kernel_width_factor)
        self.y0 = ends[:, 0].copy() if self.y0 is None else np.asarray(self.y0, dtype=float)
        self.g = ends[:, 1].copy() if self.g is None else np.asarray(self.g, dtype=float)
        spatial_scaling(self.weights, self.y0, self.g, self.kernel_width_factor)  # validates
        if self.damping is None:
            self.damping = 2.0 * np.sqrt(self.stiffness)  # critical damping

    @classmethod
    def from_demo(cls, y, tau: float, n_kernels: int, **kwargs) -> Dmp:
        """Fits a DMP to a demo sampled equally in time, y shape (n_dofs, n_points)."""
        fit_keys = {"method", "constrain_ends", "regularization"}
        fit_kwargs = {k: kwargs.pop(k) for k in list(kwargs) if k in fit_keys}
        a_h = kwargs.get("kernel_width_factor", DEFAULT_KERNEL_WIDTH_FACTOR)
        w = fit_weights(y, n_kernels, kernel_width_factor=a_h, **fit_kwargs)
        return cls(weights=w, tau=tau, **kwargs)

    @property
    def n_dofs(self) -> int:
        return self.weights.shape[0]

    def phase(self, t, reverse: bool = False) -> np.ndarray:
        """Phase at times t (s) after the start, clamped to [0, 1]; 1 -> 0 when reverse."""
        s = np.clip(np.asarray(t, dtype=float) / self.tau, 0.0, 1.0)
        return 1.0 - s if reverse else s

    def closed_form(self, t, reverse: bool = False):
        """Position, velocity, acceleration of y_s at times t (s), each (n_dofs, n_points).

        Velocity and acceleration are zero before the start and after the end (s clamped).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s = self.phase(t, reverse)
        moving = ((t >= 0.0) & (t < self.tau)).astype(float)[None, :]
        sign = -1.0 if reverse else 1.0
        args = (self.weights, s, self.y0, self.g, self.kernel_width_factor)
        y = generalize(*args)
        yd = sign * generalize(*args, derivative=1) / self.tau * moving
        ydd = generalize(*args, derivative=2) / self.tau**2 * moving
        return y, yd, ydd

    def rollout(self, dt: float, y_init=None, yd_init=None, coupling=None, reverse=False):
        """Integrates Eq. 3 with semi-implicit Euler from t = 0 to tau.

        Args:
            dt: time step (s).
            y_init, yd_init: initial state, default the path's start and its velocity there.
            coupling: optional callable (t, y, yd) -> acceleration, shape (n_dofs,).
            reverse: run the phase from 1 to 0 (retract along the same path).

        Returns:
            (t, y, yd), t shape (n_steps,), y and yd shape (n_dofs, n_steps).
        """
        n_steps = int(round(self.tau / dt)) + 1
        t = np.arange(n_steps) * dt
        ref_y, ref_yd, ref_ydd = self.closed_form(t, reverse)
        y = ref_y[:, 0].copy() if y_init is None else np.asarray(y_init, dtype=float).copy()
        yd = ref_yd[:, 0].copy() if yd_init is None else np.asarray(yd_init, float).copy()
        ys, yds = np.empty((self.n_dofs, n_steps)), np.empty((self.n_dofs, n_steps))
        for k in range(n_steps):
            ys[:, k], yds[:, k] = y, yd
            c = None if coupling is None else np.asarray(coupling(t[k], y, yd), dtype=float)
            ydd = dmp_acceleration(
                y, yd, ref_y[:, k], ref_yd[:, k], ref_ydd[:, k], self.stiffness, self.damping, c
            )
            yd = yd + dt * ydd
            y = y + dt * yd
        return t, ys, yds
