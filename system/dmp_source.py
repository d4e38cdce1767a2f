"""A DMP as a Drake trajectory source: weights in, position / velocity / acceleration out.

The system evaluates the same functions as `rgb2dmp.system.dmp.Dmp.closed_form`
(`closed_form_trajectory`), so a simulated rollout equals the offline one. With a coupling
acceleration it integrates the paper's Eq. 3 around that closed-form reference.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from rgb2dmp.system.dmp import check_gain, error_dynamics_discretization
from rgb2dmp.system.dmp_path import (
    DEFAULT_KERNEL_WIDTH_FACTOR,
    check_n_kernels,
    check_point,
    check_tau,
    check_weights,
    check_weights_shape,
    closed_form_trajectory,
    kernel_widths,
)
from rgb2dmp.system.errors import InputError

__all__ = ["DmpTrajectorySource"]


class DmpTrajectorySource(LeafSystem):
    """Outputs a DMP trajectory that starts at the time given on its "start_time" input.

    Input ports:
        weights: W flattened row-major, size n_dofs * n_kernels (row i = DoF i), in the units
            of the trajectory (e.g. m or pixels). A flat vector cannot tell W from its
            transpose: flatten a weight matrix with `WeightsVector`, which checks its shape.
        y0, g: start and goal, size n_dofs each (same units); declared only when
            use_start_goal. Without them the path is the reparameterised y_s = W phi(s).
        start_time: size 1, s. The motion starts at that simulation time; before it the source
            holds the path's start at rest. Optional: unconnected means 0 s.
        coupling_acceleration: size n_dofs, units/s^2, added to Eq. 3; declared only when
            use_coupling.

    Output ports:
        position: y, size n_dofs (units).
        velocity: dy/dt, size n_dofs (units/s).
        acceleration: d^2y/dt^2, size n_dofs (units/s^2).
        phase: s, size 1, 0 -> 1 over tau (1 -> 0 when reverse).

    Without coupling the outputs are the closed form y_s(s(t)) (Eq. 2), exact at any time.
    With coupling the deviation e = y - y_s obeys e_dd = -D e_d - K e + c (Eq. 3 minus the
    reference); it is discrete state [e, e_d, c_held] advanced every time_step seconds by the
    exact zero-order-hold discretisation of that linear system (see
    `error_dynamics_discretization`), so zero coupling gives exactly the closed form and any
    gains are stable. At a sample time t_k the state holds e(t_k) for the coupling sampled at
    t_{k-1} and held over the step; between samples position and velocity are held. Eq. 3 acts
    at all times, before the start too (the reference is then at rest at its start).

    Args:
        n_dofs: n, >= 1.
        n_kernels: K, >= 2 and >= n_dofs (`rgb2dmp.system.dmp_path.check_weights_shape`).
        tau: duration of the motion (s), > 0.
        kernel_width_factor: a_h.
        stiffness: K of Eq. 3 (1/s^2), scalar or (n_dofs,), used with coupling only.
        damping: D of Eq. 3 (1/s), scalar or (n_dofs,); None for critical damping 2 sqrt(K).
        reverse: run the phase from 1 to 0 (from g back to y0 along the same path).
        use_coupling: declare "coupling_acceleration" and integrate Eq. 3.
        use_start_goal: declare "y0" and "g" inputs (the generalised form, Eq. 2).
        time_step: period of the discrete update (s), used with coupling only.
    """

    def __init__(
        self,
        n_dofs: int,
        n_kernels: int,
        tau: float,
        kernel_width_factor: float = DEFAULT_KERNEL_WIDTH_FACTOR,
        stiffness: float | np.ndarray = 300.0,
        damping: float | np.ndarray | None = None,
        reverse: bool = False,
        use_coupling: bool = False,
        use_start_goal: bool = False,
        time_step: float = 0.002,
    ):
        super().__init__()
        if isinstance(n_dofs, bool) or not isinstance(n_dofs, (int, np.integer)) or n_dofs < 1:
            raise ValueError(f"n_dofs must be an integer >= 1; got {n_dofs!r}")
        for name, flag in (
            ("reverse", reverse),
            ("use_coupling", use_coupling),
            ("use_start_goal", use_start_goal),
        ):
            if not isinstance(flag, (bool, np.bool_)):
                raise ValueError(f"{name} must be a bool; got {flag!r}")
        self._n = n = int(n_dofs)
        self._k = check_n_kernels(n_kernels)
        check_weights_shape(n, self._k, "the weights (n_dofs, n_kernels)")
        self._tau = check_tau(tau)
        kernel_widths(self._k, kernel_width_factor)  # validates a_h
        self._a_h = float(kernel_width_factor)
        h = float(time_step)
        if not np.isfinite(h) or h <= 0:
            raise ValueError(f"time_step must be a finite duration > 0 s; got {time_step}")
        self._reverse = bool(reverse)
        self._use_coupling = bool(use_coupling)
        self._use_start_goal = bool(use_start_goal)
        self._stiffness = check_gain("stiffness", stiffness, n)
        self._damping = (
            2.0 * np.sqrt(self._stiffness) if damping is None else check_gain("damping", damping, n)
        )

        self._weights_port = self.DeclareVectorInputPort("weights", n * self._k)
        ref_inputs = [self._weights_port]
        self._y0_port = self._g_port = None
        if self._use_start_goal:
            self._y0_port = self.DeclareVectorInputPort("y0", n)
            self._g_port = self.DeclareVectorInputPort("g", n)
            ref_inputs += [self._y0_port, self._g_port]
        self._start_port = self.DeclareVectorInputPort("start_time", 1)
        ref_inputs.append(self._start_port)

        # The reference [y_s, yd_s, ydd_s, s] is evaluated once per context change and shared.
        self._reference = self.DeclareCacheEntry(
            description="closed-form DMP reference [y, yd, ydd, s]",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(3 * n + 1)),
                calc=self._CalcReference,
            ),
            prerequisites_of_calc={self.time_ticket()} | {p.ticket() for p in ref_inputs},
        )
        smooth = {self._reference.ticket()}
        self._coupling_port = None
        if self._use_coupling:
            self._time_step = h
            self._A, self._b = error_dynamics_discretization(self._stiffness, self._damping, h, n)
            self._coupling_port = self.DeclareVectorInputPort("coupling_acceleration", n)
            self._state_index = self.DeclareDiscreteState(np.zeros(3 * n))
            self.DeclarePeriodicDiscreteUpdateEvent(h, 0.0, self._UpdateDeviation)
            smooth.add(self.xd_ticket())

        self.DeclareVectorOutputPort(
            "position", n, self._CalcPosition, prerequisites_of_calc=smooth
        )
        self.DeclareVectorOutputPort(
            "velocity", n, self._CalcVelocity, prerequisites_of_calc=smooth
        )
        accel_deps = set(smooth)
        if self._coupling_port is not None:
            accel_deps.add(self._coupling_port.ticket())
        self.DeclareVectorOutputPort(
            "acceleration", n, self._CalcAcceleration, prerequisites_of_calc=accel_deps
        )
        self.DeclareVectorOutputPort(
            "phase", 1, self._CalcPhase, prerequisites_of_calc={self._reference.ticket()}
        )

    @property
    def n_dofs(self) -> int:
        return self._n

    @property
    def n_kernels(self) -> int:
        return self._k

    @property
    def tau(self) -> float:
        """Duration of the motion (s)."""
        return self._tau

    def WeightsVector(self, weights) -> np.ndarray:
        """The "weights" input's value for W, an array of shape (n_dofs, n_kernels) exactly:
        W flattened row-major, size n_dofs * n_kernels.

        Raises:
            InputError: another shape (naming the expected and the given one; a transposed
                (n_kernels, n_dofs) W has the same size), non-finite values.
        """
        w = np.asarray(weights, dtype=float)
        expected = (self._n, self._k)
        if w.shape != expected:
            transposed = ": a transposed weight matrix?" if w.shape == expected[::-1] else ""
            raise InputError(
                f"weights must have shape (n_dofs, n_kernels) = {expected}; got {w.shape}"
                f"{transposed}"
            )
        return check_weights(w, self._k).reshape(-1)

    def _StartTime(self, context) -> float:
        if not self._start_port.HasValue(context):
            return 0.0
        t0 = float(self._start_port.Eval(context)[0])
        if not np.isfinite(t0):
            raise ValueError(f"start_time must be finite; got {t0}")
        return t0

    def _CalcReference(self, context, value) -> None:
        n = self._n
        w = check_weights(self._weights_port.Eval(context).reshape(n, self._k), self._k)
        y0 = g = None
        if self._use_start_goal:
            y0 = check_point("y0", self._y0_port.Eval(context), n)
            g = check_point("g", self._g_port.Eval(context), n)
        t = context.get_time() - self._StartTime(context)
        y, yd, ydd, s = closed_form_trajectory(w, t, self._tau, y0, g, self._a_h, self._reverse)
        value.set_value(np.concatenate([y[:, 0], yd[:, 0], ydd[:, 0], s]))

    def _Reference(self, context) -> np.ndarray:
        return self._reference.Eval(context)

    def _Deviation(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state_index).get_value()

    def _Coupling(self, context) -> np.ndarray:
        c = np.asarray(self._coupling_port.Eval(context), dtype=float)
        if not np.all(np.isfinite(c)):
            raise ValueError("coupling_acceleration contains non-finite values (NaN or inf)")
        return c

    def _UpdateDeviation(self, context, discrete_state) -> None:
        n = self._n
        x = self._Deviation(context)
        e_ed = np.stack([x[:n], x[n : 2 * n]], axis=1)  # (n, 2)
        new = np.einsum("nij,nj->ni", self._A, e_ed) + self._b * x[2 * n :, None]
        discrete_state.set_value(
            self._state_index, np.concatenate([new[:, 0], new[:, 1], self._Coupling(context)])
        )

    def _CalcPosition(self, context, output: BasicVector) -> None:
        y = self._Reference(context)[: self._n]
        if self._use_coupling:
            y = y + self._Deviation(context)[: self._n]
        output.SetFromVector(y)

    def _CalcVelocity(self, context, output: BasicVector) -> None:
        n = self._n
        yd = self._Reference(context)[n : 2 * n]
        if self._use_coupling:
            yd = yd + self._Deviation(context)[n : 2 * n]
        output.SetFromVector(yd)

    def _CalcAcceleration(self, context, output: BasicVector) -> None:
        n = self._n
        ydd = self._Reference(context)[2 * n : 3 * n]
        if self._use_coupling:
            x = self._Deviation(context)
            # Eq. 3 minus the reference: e_dd = -D e_d - K e + c.
            ydd = (
                ydd
                - self._damping * x[n : 2 * n]
                - self._stiffness * x[:n]
                + self._Coupling(context)
            )
        output.SetFromVector(ydd)

    def _CalcPhase(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._Reference(context)[3 * self._n :])
