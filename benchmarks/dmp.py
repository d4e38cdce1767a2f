"""DMP speed: vectorised decode vs a per-point loop, batched torch decode, the Drake source.

Run: .venv/bin/python benchmarks/dmp.py
Prints best-of-repeats timings (timeit). Target: vectorised decode >= 50x the per-point loop.
"""

from __future__ import annotations

import timeit

import numpy as np
import torch
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from rgb2dmp.learned.dmp_torch import DmpDecoder
from rgb2dmp.system import dmp_path
from rgb2dmp.system.dmp_source import DmpTrajectorySource

N_POINTS, N_KERNELS, N_DOFS, BATCH = 4000, 10, 2, 32
REPEAT = 7


def best(stmt, number: int) -> float:
    """Best time of one call (s) over REPEAT repeats of `number` calls."""
    return min(timeit.Timer(stmt).repeat(repeat=REPEAT, number=number)) / number


def per_point_loop(weights: np.ndarray, s: np.ndarray) -> np.ndarray:
    """What a per-sample implementation does: one kernel vector and one product per point."""
    c = dmp_path.kernel_centers(weights.shape[1])
    h = dmp_path.kernel_widths(weights.shape[1])
    out = np.empty((weights.shape[0], len(s)))
    for j, s_j in enumerate(s):
        psi = np.exp(-h * (s_j - c) ** 2)
        out[:, j] = weights @ (psi / psi.sum())
    return out


def bench_numpy() -> None:
    rng = np.random.default_rng(0)
    w = rng.normal(size=(N_DOFS, N_KERNELS))
    s = np.linspace(0.0, 1.0, N_POINTS)
    np.testing.assert_allclose(per_point_loop(w, s), dmp_path.decode(w, s), atol=1e-12)
    t_vec = best(lambda: dmp_path.decode(w, s), 200)
    phi = dmp_path.kernel_matrix(s, N_KERNELS)
    t_mat = best(lambda: w @ phi, 2000)
    t_loop = best(lambda: per_point_loop(w, s), 3)
    t_calls = best(lambda: [dmp_path.decode(w, s_j) for s_j in s], 1)
    t_all = best(lambda: dmp_path.closed_form_trajectory(w, s, 1.0), 100)
    print(f"numpy decode, {N_POINTS} points, K = {N_KERNELS}, n = {N_DOFS}:")
    print(f"  vectorised decode (kernels + product)   {t_vec * 1e6:9.1f} us")
    print(f"  product only, kernels precomputed       {t_mat * 1e6:9.1f} us")
    print(f"  per-point loop (numpy per sample)       {t_loop * 1e6:9.1f} us")
    print(f"  per-point decode() calls                {t_calls * 1e6:9.1f} us")
    print(f"  ratio loop / vectorised                 {t_loop / t_vec:9.1f} x  (target >= 50 x)")
    print(f"  ratio decode() calls / vectorised       {t_calls / t_vec:9.1f} x")
    print(f"  closed_form_trajectory (y, yd, ydd, s)  {t_all * 1e6:9.1f} us")


def bench_torch() -> None:
    torch.manual_seed(0)
    decoder = DmpDecoder(N_KERNELS, N_POINTS)
    w = torch.randn(BATCH, N_DOFS, N_KERNELS, requires_grad=True)
    target = torch.randn(BATCH, N_DOFS, N_POINTS)

    def forward():
        with torch.no_grad():
            decoder(w)

    def forward_backward():
        w.grad = None
        torch.nn.functional.smooth_l1_loss(decoder(w), target).backward()

    t_f = best(forward, 200)
    t_fb = best(forward_backward, 100)
    print(
        f"torch DmpDecoder, B = {BATCH}, n = {N_DOFS}, K = {N_KERNELS}, N = {N_POINTS} "
        f"(float32, {torch.get_num_threads()} threads):"
    )
    print(f"  forward                                 {t_f * 1e6:9.1f} us")
    print(f"  forward + smooth-L1 + backward          {t_fb * 1e6:9.1f} us")


def bench_source() -> None:
    w = np.random.default_rng(1).normal(size=(N_DOFS, N_KERNELS))
    print("DmpTrajectorySource in a Simulator, 2 ms steps, position/velocity/acceleration logged:")
    for coupling in (False, True):
        builder = DiagramBuilder()
        src = builder.AddSystem(
            DmpTrajectorySource(N_DOFS, N_KERNELS, 1.0, use_coupling=coupling, time_step=0.002)
        )
        weights = builder.AddSystem(ConstantVectorSource(w.reshape(-1)))
        builder.Connect(weights.get_output_port(), src.GetInputPort("weights"))
        if coupling:
            c = builder.AddSystem(ConstantVectorSource(np.zeros(N_DOFS)))
            builder.Connect(c.get_output_port(), src.GetInputPort("coupling_acceleration"))
        for name in ("position", "velocity", "acceleration"):
            log = builder.AddSystem(VectorLogSink(N_DOFS, publish_period=0.002))
            builder.Connect(src.GetOutputPort(name), log.get_input_port())
        diagram = builder.Build()

        def run(diagram=diagram):
            simulator = Simulator(diagram)
            simulator.AdvanceTo(1.0)  # 500 steps

        t = best(run, 1)
        label = "with coupling (discrete Eq. 3)" if coupling else "closed form"
        print(f"  {label:<38}  {t / 500 * 1e6:9.1f} us per 2 ms step")


def main() -> None:
    bench_numpy()
    bench_torch()
    bench_source()


if __name__ == "__main__":
    main()
