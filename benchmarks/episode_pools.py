"""Wall time of the same episodes in the local spawned pool and as Ray tasks on a local cluster.

Runs the episodes of ``--seeds`` (default 24 unveil scenes with the ground-truth policy
``demonstrator-tool``, which needs no network) with ``rgb2dmp episodes``' runner
(`runner.run_episodes`) in ``--workers`` spawned processes, then as Ray tasks on a new
local cluster of ``--workers`` CPUs, and prints for each backend the wall time of the episodes,
the cluster's start and stop apart, and whether the records (their timing left out) are equal.
The load average is printed before and after: on a shared machine the others' jobs count in
the wall time. Needs the ray extra (``pip install -e ".[ray]"``).

Usage: .venv/bin/python benchmarks/episode_pools.py [--task unveil|grasp]
       [--policy demonstrator-tool] [--seeds 7000:7024] [--workers 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from rgb2dmp.diagrams.episodes.ray_pool import import_ray
from rgb2dmp.diagrams.episodes.runner import run_episodes
from rgb2dmp.diagrams.episodes.seeds import parse_seeds
from rgb2dmp.diagrams.tasks import DEFAULT_TASK, get_task, option_defaults, task_names
from rgb2dmp.learned.cpu_info import cpu_description


def _load() -> str:
    """The 1, 5 and 15 min load averages, as `uptime` prints them."""
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def _without_timing(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "timing"} for r in records]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--task", choices=task_names(), default=DEFAULT_TASK)
    parser.add_argument("--policy", default="demonstrator-tool", help="the task's --policy")
    parser.add_argument("--seeds", default="7000:7024", help="scene seeds A:B")
    parser.add_argument("--workers", type=int, default=2, help="processes, and the cluster's CPUs")
    parser.add_argument("--json", action="store_true", help="last stdout line: a JSON object")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error(f"--workers must be >= 1; got {args.workers}")
    ray = import_ray()
    task, seeds = get_task(args.task).episodes, parse_seeds(args.seeds)
    specs = task.specs(seeds, option_defaults(task))
    print(f"{len(specs)} {args.task} episodes, policy {args.policy}, {args.workers} workers")
    print(f"CPU: {cpu_description()} ({os.cpu_count()} cores); load average {_load()}")

    start = time.perf_counter()
    local, _ = run_episodes(task, args.policy, specs, workers=args.workers, progress=False)
    local_s = time.perf_counter() - start
    print(f"local pool: {local_s:.1f} s ({local_s / len(specs):.2f} s an episode)", flush=True)

    start = time.perf_counter()
    ray.init(address="local", num_cpus=args.workers, include_dashboard=False, log_to_driver=False)
    cluster_s = time.perf_counter() - start
    start = time.perf_counter()
    records, _ = run_episodes(
        task, args.policy, specs, workers=args.workers, progress=False, ray_address="local"
    )
    ray_s = time.perf_counter() - start
    start = time.perf_counter()
    ray.shutdown()
    shutdown_s = time.perf_counter() - start
    equal = _without_timing(records) == _without_timing(local)
    print(
        f"ray, local cluster: {ray_s:.1f} s ({ray_s / len(specs):.2f} s an episode); cluster "
        f"start {cluster_s:.1f} s, stop {shutdown_s:.1f} s; records equal: {equal}"
    )
    print(f"ray / local: {ray_s / local_s:.2f}; load average {_load()}")
    if args.json:
        result = {
            "task": args.task,
            "policy": args.policy,
            "episodes": len(specs),
            "workers": args.workers,
            "cpu": cpu_description(),
            "local_s": local_s,
            "ray_s": ray_s,
            "ray_cluster_start_s": cluster_s,
            "ray_cluster_stop_s": shutdown_s,
            "records_equal": equal,
            "load_average_after": os.getloadavg(),
        }
        print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
