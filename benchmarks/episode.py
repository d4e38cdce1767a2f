"""Wall time of one closed-loop unveil episode and its parts, on this CPU.

Runs one episode per seed (default viewpoint, white background) with a policy (the shipped sim
Resnet-DMP with its side network by default) and prints, per episode and as the median over the
seeds:
    build        MakeUnveilDiagram (scene, station, camera-arm IK, the diagram),
    capture      the steps up to the capture and the first camera frame,
    perception   the policy's one evaluation (network forward pass, 640 x 480 in),
    simulation   the simulation from the capture to the end (approach, DMP, hold),
    rendering    the final colour and label images and the reference render (success metric),
    total        all of the above,
and the real-time factor: simulated time over wall time, with and without the build
(goal: >= 2 for the whole episode).

Usage: .venv/bin/python benchmarks/episode.py [--policy CKPT_DIR|demonstrator-tool]
       [--seeds 7000:7003] [--threads 1] [--json]

One torch thread by default: measured on the 2-core machine, the forward pass inside the
episode takes 25 ms with 1 thread and 0.3-0.7 s with 2 (the simulation's thread and torch's pool
contend for the two cores).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from rgb2dmp.diagrams.seeds import ParseSeeds
from rgb2dmp.diagrams.unveil_task import LoadUnveilPolicy, RunUnveilSpec, UnveilSpec
from rgb2dmp.learned.cpu_info import cpu_description

ROOT = Path(__file__).resolve().parents[1]
CHECKPOINT = ROOT / "learned" / "checkpoints" / "unveil_sim_side_net"
RTF_GOAL = 2.0
PARTS = ("build", "capture", "perception", "simulation", "rendering", "total")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--policy", default=str(CHECKPOINT), help="checkpoint or 'demonstrator-tool'"
    )
    parser.add_argument("--seeds", default="7000:7003", help="scene seeds A:B")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument("--json", action="store_true", help="last stdout line: a JSON object")
    args = parser.parse_args(argv)
    if args.threads < 1:
        raise ValueError(f"--threads must be >= 1; got {args.threads}")
    seeds = ParseSeeds(args.seeds)
    torch.set_num_threads(args.threads)
    policy = LoadUnveilPolicy(args.policy, threads=args.threads)
    print(f"policy {args.policy}; {torch.get_num_threads()} torch thread(s); seeds {args.seeds}")
    cpu = cpu_description()
    print(f"CPU: {cpu}")
    header = " ".join(f"{p:>11}" for p in PARTS)
    print(f"{'seed':>6} {header} {'simulated':>10} {'RTF':>6} {'RTF+build':>10} success")
    rows = []
    for seed in seeds:
        record, _ = RunUnveilSpec(policy, UnveilSpec(seed))
        t = record["timing"]
        rtf_all = t["simulated"] / t["total"]
        rows.append({**t, "real_time_factor_with_build": rtf_all, "success": record["success"]})
        parts = " ".join(f"{t[p]:>10.3f}s" for p in PARTS)
        print(
            f"{seed:>6} {parts} {t['simulated']:>9.2f}s {t['real_time_factor']:>6.2f} "
            f"{rtf_all:>10.2f} {record['success']}",
            flush=True,
        )
    median = {k: float(np.median([r[k] for r in rows])) for k in (*PARTS, "simulated")}
    median["real_time_factor"] = float(np.median([r["real_time_factor"] for r in rows]))
    median["real_time_factor_with_build"] = float(
        np.median([r["real_time_factor_with_build"] for r in rows])
    )
    parts = " ".join(f"{median[p]:>10.3f}s" for p in PARTS)
    print(
        f"{'median':>6} {parts} {median['simulated']:>9.2f}s {median['real_time_factor']:>6.2f} "
        f"{median['real_time_factor_with_build']:>10.2f}"
    )
    verdict = "meets" if median["real_time_factor_with_build"] >= RTF_GOAL else "misses"
    print(
        f"real-time factor of the whole episode {median['real_time_factor_with_build']:.2f} "
        f"({median['real_time_factor']:.2f} without the build): {verdict} the goal >= {RTF_GOAL}"
    )
    if args.json:
        print(
            json.dumps({"policy": str(args.policy), "cpu": cpu, "median": median, "episodes": rows})
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
