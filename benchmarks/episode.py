"""Wall time of one closed-loop episode and its parts, on this CPU.

Runs one episode per seed with a policy and prints, per episode and as the median over the
seeds:
    build        the diagram (scene, station, camera-arm IK),
    capture      the steps up to the capture and the first camera frame,
    perception   the policy's evaluations (unveil: the network's forward pass, 640 x 480 in),
    simulation   the simulation from the capture to the end,
    rendering    the final images (unveil: colour, label and the reference render),
    total        all of the above,
and the real-time factor: simulated time over wall time, with and without the build, and the
CPU time of the process over the episodes (on a shared machine wall time also counts the others'
load; the simulation is one thread).

Tasks (``--task``, from the registry `rgb2dmp.diagrams.tasks`): the task's episodes at the
defaults of its ``rgb2dmp episodes`` options; the default policy, seeds and real-time factor
goal are the task's `EpisodeBenchmark` (its lane module):
    unveil   default viewpoint, white background; policy: the shipped sim Resnet-DMP with its
             side network by default; goal: a real-time factor >= 2 for the whole episode.
    grasp    a target in clutter (`rgb2dmp.diagrams.grasp.task`, target kinds by seed); policy
             ``demonstrator`` (default), ``straight`` or a grasp checkpoint (its segmenter's
             masks); seeds from GRASP_VALIDATION_SEEDS;
             goal: a real-time factor >= 1 on 2 cores.

Usage: .venv/bin/python benchmarks/episode.py [--task unveil|grasp]
       [--policy CKPT_DIR|demonstrator-tool|straight|demonstrator] [--seeds A:B] [--threads 1]
       [--set vine=mockup] [--json]

One torch thread by default: measured on the 2-core machine, the forward pass inside the
episode takes 25 ms with 1 thread and 0.3-0.7 s with 2 (the simulation's thread and torch's pool
contend for the two cores).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
import torch

from rgb2dmp.diagrams.episodes.seeds import parse_seeds
from rgb2dmp.diagrams.tasks import DEFAULT_TASK, Task, get_task, option_defaults, task_names
from rgb2dmp.learned.cpu_info import cpu_description
from rgb2dmp.system.errors import InputError

PARTS = ("build", "capture", "perception", "simulation", "rendering", "total")


def _episode_runner(task: Task, policy_name: str, threads: int, settings: list[str]):
    """seed -> (record's timing, success) of one episode of `task` at its options' defaults,
    those named in `settings` ("name=value", e.g. "vine=mockup") set."""
    episodes, load = task.episodes, task.benchmark.load_policy
    defaults = option_defaults(episodes)
    for setting in settings:
        name, _, value = setting.partition("=")
        if not hasattr(defaults, name) or not value:
            raise InputError(
                f"--set expects NAME=VALUE with NAME one of {sorted(vars(defaults))}; "
                f"got {setting!r}"
            )
        setattr(defaults, name, value)
    episodes.specs(range(0, 1), defaults)  # refuses a bad value before the policy loads
    policy = episodes.load_policy(policy_name) if load is None else load(policy_name, threads)

    def run(seed):
        (spec,) = episodes.specs(range(seed, seed + 1), defaults)
        record, _ = episodes.run_episode(policy, spec)
        return record["timing"], record["success"]

    return run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--task", choices=task_names(), default=DEFAULT_TASK)
    parser.add_argument(
        "--policy",
        default=None,
        help="unveil: a checkpoint or 'demonstrator-tool'; grasp: a grasp checkpoint, "
        "'straight' or 'demonstrator'",
    )
    parser.add_argument("--seeds", default=None, help="scene seeds A:B")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    parser.add_argument("--json", action="store_true", help="last stdout line: a JSON object")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a task option other than the default, e.g. vine=mockup (repeatable)",
    )
    args = parser.parse_args(argv)
    if args.threads < 1:
        parser.error(f"--threads must be >= 1; got {args.threads}")
    task = get_task(args.task)
    defaults = task.benchmark
    policy = defaults.policy if args.policy is None else args.policy
    seeds_text = (
        f"{defaults.seeds.start}:{defaults.seeds.stop}" if args.seeds is None else args.seeds
    )
    seeds = parse_seeds(seeds_text)
    torch.set_num_threads(args.threads)
    try:
        run = _episode_runner(task, policy, args.threads, args.set)
    except InputError as error:
        parser.error(str(error))
    goal = defaults.rtf_goal
    print(
        f"task {args.task}; policy {policy}; {torch.get_num_threads()} torch thread(s); "
        f"seeds {seeds_text}" + "".join(f"; {setting}" for setting in args.set)
    )
    cpu = cpu_description()
    print(f"CPU: {cpu}")
    header = " ".join(f"{p:>11}" for p in PARTS)
    print(f"{'seed':>6} {header} {'simulated':>10} {'RTF':>6} {'RTF+build':>10} success")
    rows = []
    cpu_start = time.process_time()
    for seed in seeds:
        t, success = run(seed)
        rtf_all = t["simulated"] / t["total"]
        rows.append({**t, "seed": seed, "real_time_factor_with_build": rtf_all, "success": success})
        parts = " ".join(f"{t[p]:>10.3f}s" for p in PARTS)
        print(
            f"{seed:>6} {parts} {t['simulated']:>9.2f}s {t['real_time_factor']:>6.2f} "
            f"{rtf_all:>10.2f} {success}",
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
    cpu_s = time.process_time() - cpu_start
    rtf_cpu = sum(r["simulated"] for r in rows) / cpu_s
    verdict = "meets" if median["real_time_factor_with_build"] >= goal else "misses"
    print(
        f"real-time factor of the whole episode {median['real_time_factor_with_build']:.2f} "
        f"({median['real_time_factor']:.2f} without the build; {rtf_cpu:.2f} over the process's "
        f"CPU time): {verdict} the goal >= {goal}"
    )
    if args.json:
        print(
            json.dumps(
                {
                    "task": args.task,
                    "policy": str(policy),
                    "cpu": cpu,
                    "median": median,
                    "real_time_factor_cpu": rtf_cpu,
                    "episodes": rows,
                }
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
