"""`rgb2dmp dmp-demo`: fit a DMP to a synthetic 2-D demo and plot what it can do (PNG).

The plot shows the demo and its reproduction, the generalisation to a new goal (Eq. 2) and a
reverse run (phase 1 -> 0) simulated by `DmpTrajectorySource` in a Drake diagram.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from rgb2dmp.system.constant_sources import ConstantVector
from rgb2dmp.system.dmp import Dmp
from rgb2dmp.system.dmp_path import check_n_kernels, check_tau
from rgb2dmp.system.dmp_source import DmpTrajectorySource
from rgb2dmp.system.errors import InputError

__all__ = ["DEMO_POINTS", "add_arguments", "main", "synthetic_demo"]

DEMO_POINTS = 250
"""Samples of the synthetic demo; also the most kernels ``--n-kernels`` takes: more kernels
than points leave the fit underdetermined, and its normal equations take 8 K^2 bytes (74 GiB
at K = 100000)."""


def synthetic_demo(seed: int, n_points: int = DEMO_POINTS) -> np.ndarray:
    """A smooth seeded 2-D demo in pixels, shape (2, n_points): a minimum-jerk stroke with bumps.

    Args:
        seed: seed of numpy.random.default_rng.
        n_points: number of samples, equally spaced in time.
    """
    if n_points < 2:
        raise ValueError(f"n_points must be >= 2; got {n_points}")
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n_points)
    start = rng.uniform([80.0, 300.0], [200.0, 420.0])
    goal = rng.uniform([440.0, 60.0], [560.0, 180.0])
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    bumps = rng.uniform(-60.0, 60.0, (2, 3))
    shape = sum(bumps[:, [k]] * np.sin((k + 1) * np.pi * t) for k in range(3))
    noise = rng.normal(0.0, 0.8, (2, n_points))  # pixel jitter of a hand-drawn demo
    return start[:, None] + (goal - start)[:, None] * s + shape + noise


def _simulate_reverse(d: Dmp, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Runs the DMP backwards in a Drake diagram; returns (t, position (2, n))."""
    builder = DiagramBuilder()
    source = builder.AddSystem(
        DmpTrajectorySource(d.n_dofs, d.n_kernels, d.tau, d.kernel_width_factor, reverse=True)
    )
    weights = builder.AddSystem(ConstantVector(source.WeightsVector(d.weights)))
    builder.Connect(weights.get_output_port(0), source.GetInputPort("weights"))
    log = builder.AddSystem(VectorLogSink(d.n_dofs, publish_period=step))
    builder.Connect(source.GetOutputPort("position"), log.get_input_port())
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(d.tau)
    record = log.FindLog(simulator.get_context())
    return record.sample_times(), record.data()


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out", type=Path, default=Path("out/dmp_demo.png"), help="PNG path (ending in .png)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the synthetic demo")
    parser.add_argument("--n-kernels", type=int, default=10, help="K, kernels per DoF")
    parser.add_argument("--tau", type=float, default=2.0, help="duration of the motion (s)")


def main(args: argparse.Namespace) -> int:
    if args.out.suffix.lower() != ".png":
        raise InputError(
            f"--out {args.out}: the plot is written as PNG; give a path ending in .png"
        )
    n_kernels = check_n_kernels(args.n_kernels)
    if n_kernels > DEMO_POINTS:
        raise InputError(
            f"n_kernels (--n-kernels) must be at most {DEMO_POINTS}, the synthetic demo's "
            f"points; got {n_kernels}"
        )
    tau = check_tau(args.tau)
    if args.seed < 0:
        raise InputError(f"--seed must be an integer >= 0; got {args.seed}")
    demo = synthetic_demo(args.seed)
    t_demo = np.linspace(0.0, tau, demo.shape[1])
    d = Dmp.from_demo(demo, tau=tau, n_kernels=n_kernels)
    repro, repro_v, _ = d.closed_form(t_demo)
    err = np.sqrt(np.mean(np.sum((repro - demo) ** 2, axis=0)))

    rng = np.random.default_rng(args.seed + 1)
    new_goal = d.g + rng.uniform([-120.0, 40.0], [-40.0, 120.0])
    new = Dmp(d.weights, tau=tau, y0=d.y0, g=new_goal)
    gen, _, _ = new.closed_form(t_demo)
    t_rev, rev = _simulate_reverse(d, step=tau / 200)

    fig = Figure(figsize=(12, 5))
    ax_xy, ax_t = fig.subplots(1, 2)
    ax_xy.plot(*demo, ".", ms=3, color="0.6", label="demo")
    ax_xy.plot(*repro, "-", lw=2, label=f"reproduction (RMS {err:.2f} px)")
    ax_xy.plot(*gen, "-", lw=2, label="new goal")
    ax_xy.plot(*rev, "--", lw=1.5, label="reverse run (Drake Simulator)")
    ax_xy.plot(*d.y0, "ko")
    ax_xy.plot(*d.g, "k^")
    ax_xy.plot(*new_goal, "r^", label="new goal g")
    ax_xy.set(xlabel="x (px)", ylabel="y (px)", title=f"DMP, K = {n_kernels}", aspect="equal")
    ax_xy.invert_yaxis()  # image convention: y down
    ax_xy.legend(fontsize=8)
    for i, name in enumerate("xy"):
        ax_t.plot(t_demo, demo[i], ".", ms=2, color="0.6")
        ax_t.plot(t_demo, repro[i], "-", label=f"{name}: forward")
        ax_t.plot(t_rev, rev[i], "--", label=f"{name}: reverse")
    ax_t.set(xlabel="t (s)", ylabel="position (px)", title="position over time")
    ax_t.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(
        f"wrote {args.out}: K = {n_kernels}, reproduction RMS {err:.3f} px, "
        f"new goal reached within {np.abs(gen[:, -1] - new_goal).max():.1e} px, "
        f"reverse run ends {np.abs(rev[:, -1] - d.y0).max():.1e} px from the start"
    )
    return 0
