"""The dynamical system of a Dynamic Movement Primitive (the paper's Eq. 3), pure numpy.

ydd = ydd_s - D (yd - yd_s) - K (y - y_s) + coupling, around the path y_s of
`rgb2dmp.system.dmp_path` (kernels, weights, their fit and generalisation; `decode`,
`fit_weights` and `generalize` are importable from here too). Without coupling and started on
the path, y(t) = y_s(t), so the closed form (`closed_form_trajectory`) is exact.
Refused input raises `rgb2dmp.system.errors.InputError` (a ValueError) naming the argument.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rgb2dmp.system.dmp_path import (
    DEFAULT_KERNEL_WIDTH_FACTOR,
    check_point,
    check_tau,
    check_weights,
    closed_form_trajectory,
    decode,
    fit_weights,
    generalize,
    phase,
)
from rgb2dmp.system.errors import InputError

__all__ = [
    "Dmp",
    "check_gain",
    "decode",
    "dmp_acceleration",
    "error_dynamics_discretization",
    "fit_weights",
    "generalize",
]


def check_gain(name: str, value, n_dofs: int) -> np.ndarray:
    """Validates a gain called name (scalar or shape (n_dofs,), finite, >= 0); returns (n_dofs,)."""
    v = np.asarray(value, dtype=float)
    v = np.full(n_dofs, float(v)) if v.ndim == 0 else v.reshape(-1)
    if v.shape != (n_dofs,):
        raise InputError(f"{name} must be a scalar or shape ({n_dofs},); got {np.shape(value)}")
    if not np.all(np.isfinite(v)) or np.any(v < 0):
        raise InputError(f"{name} must be finite and >= 0; got {value}")
    return v


def dmp_acceleration(y, yd, y_s, yd_s, ydd_s, stiffness, damping, coupling=None):
    """Eq. 3: ydd = ydd_s - D (yd - yd_s) - K (y - y_s) + coupling, all shape (n_dofs,)."""
    ydd = ydd_s - damping * (yd - yd_s) - stiffness * (y - y_s)
    return ydd if coupling is None else ydd + coupling


def _expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential of a stack of small matrices (..., k, k): scaling and squaring."""
    norm = np.abs(m).sum(axis=-1).max()
    squarings = max(0, int(np.ceil(np.log2(norm))) + 1) if norm > 0 else 0
    a = m / 2.0**squarings
    result = np.broadcast_to(np.eye(m.shape[-1]), m.shape).copy()
    term = result.copy()
    for k in range(1, 20):  # ||a|| <= 1/2: the Taylor remainder is below 1e-20
        term = term @ a / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def error_dynamics_discretization(stiffness, damping, time_step: float, n_dofs: int):
    """Exact zero-order-hold discretisation of Eq. 3 around its closed-form reference.

    With e = y - y_s, Eq. 3 reads e_dd = -D e_d - K e + c per DoF. Holding the coupling c
    constant over a step of time_step seconds, [e, e_d] advances as
    [e, e_d]+ = A [e, e_d] + b c exactly (any gains, any step: no integration error).

    Args:
        stiffness, damping: K (1/s^2) and D (1/s), scalars or shape (n_dofs,), >= 0.
        time_step: h (s), > 0.
        n_dofs: n.

    Returns:
        (A, b): A shape (n_dofs, 2, 2), b shape (n_dofs, 2).
    """
    h = float(time_step)
    if not np.isfinite(h) or h <= 0:
        raise InputError(f"time_step must be a finite duration > 0 s; got {time_step}")
    k = check_gain("stiffness", stiffness, n_dofs)
    d = check_gain("damping", damping, n_dofs)
    m = np.zeros((n_dofs, 3, 3))
    m[:, 0, 1] = 1.0
    m[:, 1, 0] = -k
    m[:, 1, 1] = -d
    m[:, 1, 2] = 1.0
    e = _expm(m * h)
    return e[:, :2, :2], e[:, :2, 2]


@dataclass
class Dmp:
    """A DMP for n DoFs: weights, duration and the gains of its dynamical system.

    Attributes:
        weights: W, shape (n_dofs, n_kernels).
        tau: duration of the motion in s (phase rate 1 / tau).
        y0, g: start and goal, shape (n_dofs,); None means those of W (y0_hat, g_hat), i.e.
            the reparameterised form y_s = W phi(s).
        stiffness, damping: K (1/s^2) and D (1/s) of Eq. 3, scalars or shape (n_dofs,);
            damping None means critical damping 2 sqrt(K).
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
        n = self.weights.shape[0]
        ends = decode(self.weights, [0.0, 1.0], self.kernel_width_factor)
        self.y0 = ends[:, 0].copy() if self.y0 is None else check_point("y0", self.y0, n)
        self.g = ends[:, 1].copy() if self.g is None else check_point("g", self.g, n)
        self.stiffness = check_gain("stiffness", self.stiffness, n)
        if self.damping is None:
            self.damping = 2.0 * np.sqrt(self.stiffness)  # critical damping
        self.damping = check_gain("damping", self.damping, n)

    @classmethod
    def from_demo(cls, y, tau: float, n_kernels: int, **kwargs) -> Dmp:
        """Fits a DMP to a demo sampled equally in time, y shape (n_dofs, n_points).

        Keyword arguments method, constrain_ends and regularization go to `fit_weights`, the
        rest to the constructor.
        """
        fit_keys = {"method", "constrain_ends", "regularization"}
        fit_kwargs = {k: kwargs.pop(k) for k in list(kwargs) if k in fit_keys}
        a_h = kwargs.get("kernel_width_factor", DEFAULT_KERNEL_WIDTH_FACTOR)
        w = fit_weights(y, n_kernels, kernel_width_factor=a_h, **fit_kwargs)
        return cls(weights=w, tau=tau, **kwargs)

    @property
    def n_dofs(self) -> int:
        return self.weights.shape[0]

    @property
    def n_kernels(self) -> int:
        return self.weights.shape[1]

    def phase(self, t, reverse: bool = False) -> np.ndarray:
        """Phase at times t (s) after the start, clamped to [0, 1]; 1 -> 0 when reverse."""
        return phase(t, self.tau, reverse)

    def closed_form(self, t, reverse: bool = False):
        """Position, velocity, acceleration of y_s at times t (s), each (n_dofs, n_points).

        Velocity and acceleration are zero before the start and after the end (s clamped).
        See `closed_form_trajectory`.
        """
        y, yd, ydd, _ = closed_form_trajectory(
            self.weights, t, self.tau, self.y0, self.g, self.kernel_width_factor, reverse
        )
        return y, yd, ydd

    def rollout(self, dt: float, y_init=None, yd_init=None, coupling=None, reverse=False):
        """Integrates Eq. 3 directly in (y, yd) with semi-implicit Euler from t = 0 to tau.

        The reference (y_s, yd_s, ydd_s) is the closed form; the integration error is O(dt).

        Args:
            dt: time step (s), > 0 and <= tau.
            y_init, yd_init: initial state, shape (n_dofs,), default the path's start and its
                velocity there.
            coupling: optional callable (t, y, yd) -> acceleration, shape (n_dofs,).
            reverse: run the phase from 1 to 0 (retract along the same path).

        Returns:
            (t, y, yd), t shape (n_steps,), y and yd shape (n_dofs, n_steps).
        """
        dt = float(dt)
        if not np.isfinite(dt) or dt <= 0 or dt > self.tau:
            raise InputError(f"dt must be a time step in (0, tau = {self.tau}] s; got {dt}")
        n_steps = int(round(self.tau / dt)) + 1
        t = np.arange(n_steps) * dt
        ref_y, ref_yd, ref_ydd = self.closed_form(t, reverse)
        n = self.n_dofs
        y = ref_y[:, 0].copy() if y_init is None else check_point("y_init", y_init, n).copy()
        yd = ref_yd[:, 0].copy() if yd_init is None else check_point("yd_init", yd_init, n)
        ys, yds = np.empty((n, n_steps)), np.empty((n, n_steps))
        for k in range(n_steps):
            ys[:, k], yds[:, k] = y, yd
            c = None if coupling is None else np.asarray(coupling(t[k], y, yd), dtype=float)
            ydd = dmp_acceleration(
                y, yd, ref_y[:, k], ref_yd[:, k], ref_ydd[:, k], self.stiffness, self.damping, c
            )
            yd = yd + dt * ydd
            y = y + dt * yd
        return t, ys, yds
