"""Perception and training speed of Resnet-DMP (and VIMEDNet) on this CPU.

Prints:
  * image -> weights latency of the perception LeafSystem (batch 1, 640 x 480 RGBA in,
    centre crop + resize + forward pass), median and p90 in ms. Goal: <= 25 ms at 2 threads.
  * the bare network forward pass at batch 1, for comparison.
  * training throughput (Adam step, batch 32, channels-last) in images/s.
With --bfloat16 everything runs with the networks' trunks under bfloat16 autocast
(`rgb2dmp.learned.network_base`, `rgb2dmp train --bfloat16`) and the path error that this
adds to the weights' float32 path is printed (px, 640 x 480). With --inference folded or
folded-bfloat16 the perception system runs the network's inference copy
(`DmpPerception(inference=...)`: BatchNorm folded into the convolutions, channels-last,
float32 or the bfloat16 trunk), with its path error. A side checkpoint
(`rgb2dmp train-side`) is timed with its side network choosing the path network's side, run as
--side-inference says (`DmpPerception(side_inference=...)`).

Usage: .venv/bin/python benchmarks/perception.py [--checkpoint DIR] [--threads 2]
       [--sizes 224,160,128] [--repeats 30] [--train-steps 5] [--model resnet18_dmp]
       [--bfloat16 | --inference folded|folded-bfloat16] [--side-inference MODE]
Without --checkpoint, freshly initialised networks are timed (same cost as trained ones).
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np
import torch
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.sensors import ImageRgba8U

from rgb2dmp.learned.checkpoint import (
    build_model,
    config_view_features,
    model_config,
)
from rgb2dmp.learned.cpu_info import cpu_description
from rgb2dmp.learned.dmp_torch import DmpDecoder
from rgb2dmp.learned.losses import dmp_loss
from rgb2dmp.learned.network_base import INFERENCE_MODES
from rgb2dmp.learned.perception import DmpPerception, load_perception_parts
from rgb2dmp.learned.view_head import VIEW_FEATURE_MEAN
from rgb2dmp.system.viewpoint import view_features

LATENCY_GOAL_MS = 25.0


def _percentiles(times_s: list[float]) -> tuple[float, float]:
    t = np.asarray(times_s) * 1e3
    return float(np.median(t)), float(np.percentile(t, 90))


def perception_latency(
    model, config, repeats: int, inference: str = "exact", **side
) -> tuple[float, float, float, float]:
    """(system median, p90, forward median, p90) in ms for new 640x480 images, the network
    run as `inference` says (INFERENCE_MODES), with a side network (`side`: ``side_net`` and
    ``side_probability`` of `load_perception_parts`) choosing its side if given."""
    system = DmpPerception(model, config, inference=inference, **side)
    model = system.network
    context = system.CreateDefaultContext()
    port = system.get_color_image_input_port()
    view_args = ()
    if system.HasInputPort("X_WC"):  # a view-conditioned checkpoint: the default camera
        R_WC = RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
        X_WC, intrinsics = RigidTransform(R_WC, [-0.73, 0, 1]), [615, 615, 319.5, 239.5]
        plane_point, plane_normal = [-0.05, 0, 1], [-1, 0, 0]
        system.get_X_WC_input_port().FixValue(context, X_WC)
        system.get_camera_intrinsics_input_port().FixValue(context, intrinsics)
        system.get_task_plane_input_port().FixValue(context, plane_point + plane_normal)
        view = view_features(X_WC, intrinsics, (640, 480), plane_point, plane_normal)
        view_args = (torch.tensor(view, dtype=torch.float32)[None],)
    rng = np.random.default_rng(0)
    images = []
    for _ in range(repeats + 3):
        image = ImageRgba8U(640, 480)
        image.mutable_data[:] = rng.integers(0, 256, (480, 640, 4), dtype=np.uint8)
        images.append(image)
    out = system.GetOutputPort("weights")
    times = []
    for i, image in enumerate(images):
        port.FixValue(context, image)
        t0 = time.perf_counter()
        out.Eval(context)
        if i >= 3:  # warm-up
            times.append(time.perf_counter() - t0)
    size = config["input_size"]
    x = torch.randint(0, 256, (1, config["in_channels"], size, size), dtype=torch.uint8)
    forward = []
    with torch.no_grad():
        for i in range(repeats + 3):
            t0 = time.perf_counter()
            model(x, *view_args)
            if i >= 3:
                forward.append(time.perf_counter() - t0)
    return (*_percentiles(times), *_percentiles(forward))


@torch.no_grad()
def path_error_px(model, other, config, n_images: int = 8) -> float:
    """Largest distance (px, 640 x 480) between the paths of a float32 network and of a faster
    twin (bfloat16 trunk, inference copy), over random images (and the default view for a
    two-sided one)."""
    size = config["input_size"]
    gen = torch.Generator().manual_seed(0)
    x = torch.randint(0, 256, (n_images, config["in_channels"], size, size), generator=gen)
    args = (x.to(torch.uint8),)
    if config_view_features(config):
        args += (torch.tensor([VIEW_FEATURE_MEAN] * n_images),)
    decoder = DmpDecoder(config["n_kernels"], config["n_points"])
    ref, fast = decoder(model(*args)), decoder(other(*args))
    scale = torch.tensor([640.0, 480.0]).view(1, 2, 1)
    return float(((ref[:, :2] - fast[:, :2]) * scale).norm(dim=1).max())


def training_throughput(
    architecture: str, size: int, steps: int, batch: int = 32, bfloat16: bool = False
) -> float:
    """Images/s of Adam steps (forward + DMP decode + smooth-L1 + backward), channels-last."""
    config = model_config(architecture, input_size=size)
    torch.manual_seed(0)
    model = build_model(config).use_channels_last().use_bfloat16_trunk(bfloat16).train()
    decoder = DmpDecoder(config["n_kernels"], config["n_points"])
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    x = torch.randint(0, 256, (batch, config["in_channels"], size, size), dtype=torch.uint8)
    y = torch.rand(batch, 2, config["n_points"])
    times = []
    for i in range(steps + 1):
        t0 = time.perf_counter()
        loss = dmp_loss(model(x), y, decoder)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if i >= 1:
            times.append(time.perf_counter() - t0)
    return batch / float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--model", default="resnet18_dmp", choices=("resnet18_dmp", "vimednet"))
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--sizes", default="224,160,128", help="input sizes to time, px")
    parser.add_argument("--repeats", type=int, default=30, help="timed images (>= 1)")
    parser.add_argument(
        "--train-steps", type=int, default=5, help="timed training steps (0: no training figure)"
    )
    speed = parser.add_mutually_exclusive_group()
    speed.add_argument("--bfloat16", action="store_true", help="trunks in bfloat16 autocast")
    speed.add_argument(
        "--inference",
        choices=INFERENCE_MODES,
        default="exact",
        help="how the perception system runs the network (folded: BatchNorm folded)",
    )
    parser.add_argument(
        "--side-inference",
        choices=INFERENCE_MODES,
        default="exact",
        help="how a side checkpoint's side network runs (folded-bfloat16: the fast one)",
    )
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1; got {args.repeats}")
    if args.train_steps < 0:
        parser.error(f"--train-steps must be >= 0; got {args.train_steps}")
    torch.set_num_threads(args.threads)
    precision = "bfloat16 trunk" if args.bfloat16 else "float32"
    precision = precision if args.inference == "exact" else f"inference {args.inference}"
    print(f"torch {torch.__version__}, {args.threads} threads, {precision}; {cpu_description()}")
    side = {}
    if args.checkpoint:
        side = load_perception_parts(args.checkpoint)
        model, config = side.pop("model"), side.pop("config")
        if "side_net" in side:
            side["side_inference"] = args.side_inference
            print(f"side network: inference {args.side_inference}")
        setups = [(f"{args.checkpoint}", model, config)]
    else:
        setups = []
        for size in (int(s) for s in args.sizes.split(",")):
            config = dict(model_config(args.model, input_size=size))
            setups.append((f"{args.model} {size} px", build_model(config).eval(), config))
    print("perception latency, 640x480 image -> weights, batch 1 (median / p90, ms):")
    for name, model, config in setups:
        if args.bfloat16 or args.inference != "exact":
            if args.bfloat16:
                twin = copy.deepcopy(model).use_bfloat16_trunk()
            else:
                twin = model.for_inference(args.inference)
            error = path_error_px(model, twin, config)
            print(f"  {name:<28} path error against float32, largest: {error:.2f} px")
        model.use_bfloat16_trunk(args.bfloat16)
        sys_med, sys_p90, fwd_med, fwd_p90 = perception_latency(
            model, config, args.repeats, inference=args.inference, **side
        )
        goal = "meets" if sys_med <= LATENCY_GOAL_MS else "misses"
        print(
            f"  {name:<28} system {sys_med:6.1f} / {sys_p90:6.1f}   "
            f"forward {fwd_med:6.1f} / {fwd_p90:6.1f}   ({goal} the {LATENCY_GOAL_MS:.0f} ms goal)"
        )
    if args.train_steps == 0:
        return
    print("training throughput, batch 32, Adam, channels-last (images/s):")
    for name, _, config in setups:
        rate = training_throughput(
            config["architecture"], config["input_size"], args.train_steps, bfloat16=args.bfloat16
        )
        print(f"  {name:<28} {rate:6.1f}")


if __name__ == "__main__":
    main()
