"""``rgb2dmp episodes``: closed-loop episodes of a task on new scenes and their success rate.

    rgb2dmp episodes --task unveil --policy CKPT_DIR|demonstrator-tool|-camera|-neighbours
        --seeds A:B [--viewpoint default|random] [--background white|busy|shapes]
        [--workers N] [--ray ADDRESS] [--out DIR] [--json] [--no-progress]
    rgb2dmp episodes --task grasp --policy straight|demonstrator --seeds A:B [--target KIND]
        [--workers N] [--ray ADDRESS] [--out DIR] [--json] [--no-progress]

One episode per scene seed in [A, B) (`rgb2dmp.diagrams.episodes.seeds` says which seeds serve
what), run by the task's `EpisodeTask` (``--task``, from the registry `rgb2dmp.diagrams.tasks`;
`rgb2dmp.diagrams.unveil.task` and `rgb2dmp.diagrams.grasp.task` say what an episode is and
which policies and options each task takes; an option of another task is refused) in
``--workers`` processes (`runner.run_episodes`), or
with ``--ray ADDRESS`` one Ray task a scene on that cluster
(`rgb2dmp.diagrams.episodes.ray_pool`; "local": a new local cluster of ``--workers`` CPUs). Either
backend gives the same records but for their ``timing``, and the same contact sheet.

Output: a tqdm progress bar on stderr, one line per episode and a summary on stdout; with
``--json`` the last stdout line is one JSON object (`runner.run_summary`): the settings,
``success_rate``, ``n``, ``successes``, the task's figures (unveil: ``visible_stem_fraction``,
seed -> fraction, its mean and the mean timing; grasp: ``successes_first_attempt``,
``successes_second_attempt``, ``per_kind`` counts, ``failures`` by reason), ``episodes`` (the
per-seed records) and the paths written. ``--out DIR`` (new or empty; checked writable before
any episode runs) receives ``DIR/episodes.jsonl`` (each record as its episode finishes, one JSON
object a line: what a run stopped by an error or an interrupt keeps), then
``DIR/episodes.json`` (the same object as the last line) and ``DIR/contact_sheet.png`` (the final
camera frame of each episode framed green for success, red for failure, labelled by the task).
An episode that raises stops the run with an `EpisodeError` naming its seed.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2

from rgb2dmp.diagrams.episodes.contact_sheet import contact_sheet
from rgb2dmp.diagrams.episodes.ray_pool import add_ray_argument, ray_settings
from rgb2dmp.diagrams.episodes.runner import check_out_folder, run_episodes, run_summary
from rgb2dmp.diagrams.episodes.seeds import parse_seeds
from rgb2dmp.diagrams.tasks import add_task_options, chosen_task, get_task, task_names
from rgb2dmp.system.atomic_files import output_folder
from rgb2dmp.system.errors import InputError

__all__ = ["add_arguments", "main"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    policies = sorted(p for name in task_names() for p in get_task(name).episodes.policies)
    parser.add_argument(
        "--policy", required=True, help=f"checkpoint folder or one of {policies} (ground truth)"
    )
    parser.add_argument("--seeds", required=True, help="scene seeds A:B (B exclusive)")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    add_ray_argument(parser)
    parser.add_argument("--out", type=Path, default=None, help="new folder for sheet and records")
    parser.add_argument("--json", action="store_true", help="last stdout line: a JSON object")
    parser.add_argument("--no-progress", action="store_true", help="no tqdm bar")
    add_task_options(parser, "episodes")


def _write(path: Path, data: bytes) -> None:
    """Writes a new file (never overwrites one)."""
    with open(path, "xb") as f:
        f.write(data)


def main(args: argparse.Namespace) -> int:
    with output_folder(args.out, "--out"):  # a run refused later leaves no folder it made
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    task = chosen_task(args, "episodes").episodes
    seeds = parse_seeds(args.seeds)
    if args.workers < 1:
        raise InputError(f"--workers must be >= 1; got {args.workers}")
    ray_setting = ray_settings(args.ray)
    notes = task.check_policy(args.policy, seeds)
    specs = task.specs(seeds, args)
    out = None if args.out is None else check_out_folder(args.out)
    settings = {
        "task": task.name,
        "policy": str(args.policy),
        "seeds": [seeds.start, seeds.stop],
        **task.settings(args),
        "workers": args.workers,
        **ray_setting,
    }
    for note in notes:
        print(f"note: {note}", flush=True)
    described = ", ".join(f"{k} {v}" for k, v in settings.items() if k not in ("task", "seeds"))
    print(
        f"episodes: {task.name}, seeds {seeds.start}:{seeds.stop} ({len(seeds)}), {described}",
        flush=True,
    )

    finished = None if out is None else out / "episodes.jsonl"

    def report(record: dict) -> None:
        outcome = "success" if record["success"] else "failure"
        print(f"seed {record['seed']}: {outcome}, {task.describe(record)}", flush=True)
        if finished is not None:  # the folder was new or empty: this run's lines only
            with open(finished, "a", encoding="utf-8") as f:
                f.write(json.dumps(record) + "\n")

    start = time.perf_counter()
    records, thumbnails = run_episodes(
        task,
        args.policy,
        specs,
        workers=args.workers,
        progress=not args.no_progress,
        on_record=report,
        ray_address=args.ray,
    )
    wall = time.perf_counter() - start
    summary = run_summary(
        records, {**settings, "wall_time_s": round(wall, 2)}, task.summary_extras(records)
    )
    if out is not None:
        sheet_path, records_path = out / "contact_sheet.png", out / "episodes.json"
        sheet = contact_sheet(
            [task.label(r) for r in records], [r["success"] for r in records], thumbnails
        )
        _write(
            sheet_path, cv2.imencode(".png", cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))[1].tobytes()
        )
        summary["contact_sheet"] = str(sheet_path)
        summary["records"] = str(records_path)
        summary["finished_records"] = str(finished)
        _write(records_path, json.dumps(summary, indent=1).encode("utf-8"))
        print(f"wrote {sheet_path} and {records_path}", flush=True)
    print(
        f"success rate {summary['success_rate']:.1%} ({summary['successes']}/{summary['n']}); "
        f"{wall:.1f} s",
        flush=True,
    )
    if args.json:
        print(json.dumps(summary), flush=True)
    return 0
