"""``rgb2dmp generate-demos``: simulated demonstrations collected by a task's demonstrator.

    rgb2dmp generate-demos --task unveil --n N --seed S --out DIR [--workers W]
        [--split 93,25,25] [--max-tries 8] [--viewpoint default|random]
        [--background white|foliage|shapes|mixed] [--first-side tool|camera|neighbours]
    rgb2dmp generate-demos --task grasp --n N --seed S --out DIR [--workers W] [--split a,b,c]

Sample slot i (0 <= i < N) goes to ``DIR/<split>/sim_<i:05d>/`` (``system.samples`` format);
the slots are split train/dev/test in order (the scenes are i.i.d., so that is a random split).
Slot i tries the scenes ``S + i + j N`` for j = 0, 1, ... (disjoint across slots and from any
seed outside [S, S + N * max_scenes), which must lie in the task's demo seeds,
`rgb2dmp.diagrams.episodes.seeds`) until the task's demonstrator accepts one, at most
``--max-scenes`` of them; the demonstrator's variations are seeded by (S, i, j). The task
(``--task``, from the registry `rgb2dmp.diagrams.tasks`) adds its own options and collects
each scene (its `DemoTask`: `rgb2dmp.diagrams.unveil.demos` for the unveil task's vine scenes,
viewpoints, backgrounds and first-side rules, `rgb2dmp.diagrams.grasp.demos` for the grasp
task's clutter tables); an option of another task is refused.

The slots run in ``--workers`` spawned processes, each replaced after ``--tasks-per-worker``
slots (a built station holds memory that Python cannot free), or with ``--ray ADDRESS`` as one
Ray task a slot on that cluster (`rgb2dmp.diagrams.episodes.ray_pool`; "local": a new local cluster
of ``--workers`` CPUs; ``DIR`` must be a folder every node writes to). Either backend writes the
same sample files, byte for byte; a slot whose worker dies is rerun and written once.
Resumable: a slot whose directory holds a complete sample (``demo.json`` + ``rgb.png`` that
load) is skipped; ``write_sample`` writes atomically, so an interrupted run leaves no partial
sample. A slot that stayed empty is recorded in ``DIR/slots_failed.json`` (with the run's
settings) as soon as it fails, and a resumed run of the same settings skips it (its scenes are
seeded, so it would fail again) unless ``--retry-failed``. The settings the samples are
generated with (task, n, seed, split counts, max scenes and the task's own, e.g. the unveil
task's max tries, viewpoint, background and first side) go to ``DIR/generation_settings.json``
before the first sample; a ``DIR`` holding samples is only resumed with the same settings: other
settings (each named), samples without that record (a set not generated here, such as the real
demos) or samples outside the run's slots are refused. The run's figures (acceptance rate, time
per accepted demo) are printed and written to ``DIR/generation.json`` at the end.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from tqdm import tqdm

from rgb2dmp.diagrams.episodes.ray_pool import add_ray_argument, ray_settings
from rgb2dmp.diagrams.episodes.worker_pool import worker_results
from rgb2dmp.diagrams.tasks import add_task_options, chosen_task
from rgb2dmp.system.arguments import check_at_least
from rgb2dmp.system.atomic_files import check_output_folder, output_folder, write_text_atomic
from rgb2dmp.system.errors import InputError
from rgb2dmp.system.sample_sets import SPLITS, list_samples
from rgb2dmp.system.samples import is_complete_sample, write_sample

if TYPE_CHECKING:
    from rgb2dmp.diagrams.episodes.demos import DemoTask

__all__ = [
    "collect_slot",
    "slot_seeds",
    "split_counts",
    "add_arguments",
    "main",
]

SETTINGS_FILE = "generation_settings.json"
"""The settings of a set's samples (`_generation_settings`), written before the first sample."""
SUMMARY_FILE = "generation.json"
"""A finished run's settings and figures."""
FAILED_FILE = "slots_failed.json"
"""The slots left empty so far, with the settings they failed under."""


def split_counts(n: int, spec: str) -> list[int]:
    """Samples per split (train, dev, test) for `n` samples.

    Args:
        n: total number of samples, >= 1.
        spec: three comma-separated numbers: counts when they are integers summing to `n`,
            otherwise proportions (e.g. "93,25,25" for n = 143 is counts; for n = 30 it is
            proportions, giving 20/5/5). Remainders go to the largest fractional parts.

    Raises:
        InputError: a malformed spec, negative numbers or a zero sum.
    """
    try:
        parts = [float(p) for p in spec.split(",")]
    except ValueError:
        raise InputError(f"--split must be three numbers like 93,25,25; got {spec!r}") from None
    if len(parts) != 3 or any(not np.isfinite(p) or p < 0 for p in parts) or sum(parts) <= 0:
        raise InputError(f"--split must be three non-negative numbers like 93,25,25; got {spec!r}")
    if all(p == int(p) for p in parts) and int(sum(parts)) == n:
        return [int(p) for p in parts]
    exact = np.asarray(parts) / sum(parts) * n
    counts = np.floor(exact).astype(int)
    for k in np.argsort(-(exact - counts), kind="stable")[: n - counts.sum()]:
        counts[k] += 1
    return counts.tolist()


def slot_seeds(seed: int, n: int, slot: int, scene_try: int) -> tuple[int, int]:
    """(scene seed, demonstrator seed) of a slot's `scene_try`-th scene."""
    scene_seed = int(seed) + int(slot) + int(scene_try) * int(n)
    variation = int(
        np.random.SeedSequence([int(seed), int(slot), int(scene_try)]).generate_state(1)[0]
    )
    return scene_seed, variation


def _slot_dir(out: Path, counts: list[int], slot: int) -> Path:
    bounds = np.cumsum(counts)
    split = SPLITS[int(np.searchsorted(bounds, slot, side="right"))]
    return out / split / f"sim_{slot:05d}"


def collect_slot(job: dict) -> dict:
    """Collects one slot's demonstration and writes it; runs in a worker process.

    Args:
        job: {"demos" (the task's `DemoTask`), "settings" (the run's, `DemoTask.settings`
            among them), "slot", "seed", "n", "sample_dir", "max_scenes"}.

    Returns:
        {"slot", "accepted", "tries" (all proposals), "scenes", "scene_seed", "wall_time",
         "episode": {timing of the last episode}}.
    """
    start = time.perf_counter()
    tries = 0
    scene_seeds = []
    demo = None
    for j in range(job["max_scenes"]):
        scene_seed, variation = slot_seeds(job["seed"], job["n"], job["slot"], j)
        scene_seeds.append(scene_seed)
        demo = job["demos"].collect_scene(job["settings"], job["slot"], scene_seed, variation)
        tries += demo.tries
        if demo.sample is not None:
            break
    wall = time.perf_counter() - start
    timing = demo.timing
    accepted = demo.sample is not None
    record = {
        "slot": job["slot"],
        "accepted": accepted,
        "tries": tries,
        "scenes": len(scene_seeds),
        "scene_seed": scene_seeds[-1],
        "wall_time": wall,
        "episode": {
            "capture": timing.capture,
            "perception": timing.perception,
            "simulation": timing.simulation,
            "rendering": timing.rendering,
            "total": timing.total,
            "simulated": timing.simulated,
        },
    }
    if accepted:
        image, path_px, meta, target_mask = demo.sample
        meta = dict(meta)
        meta["scenes_rejected"] = scene_seeds[:-1]
        meta["slot"] = job["slot"]
        write_sample(
            Path(job["sample_dir"]),
            image,
            path_px,
            10,
            meta,
            overwrite=True,
            target_mask=target_mask,
        )
    return record


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n", type=int, required=True, help="number of samples")
    parser.add_argument("--seed", type=int, required=True, help="base seed S")
    parser.add_argument("--out", type=Path, required=True, help="dataset directory")
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    add_ray_argument(parser)
    parser.add_argument(
        "--split", default="93,25,25", help="train,dev,test counts or proportions (93,25,25)"
    )
    parser.add_argument(
        "--max-scenes", type=int, default=3, help="scenes per slot before it stays empty"
    )
    parser.add_argument(
        "--tasks-per-worker",
        type=int,
        default=10,
        help="slots a worker process collects before it is replaced (bounds its memory)",
    )
    parser.add_argument(
        "--retry-failed",
        action="store_true",
        help=f"collect again the slots a run of the same settings left empty ({FAILED_FILE})",
    )
    add_task_options(parser, "demos")


def _generation_settings(args: argparse.Namespace, counts: list[int], own: dict) -> dict:
    """The settings that make a run's samples (the backend, workers and Ray, do not), the
    task's `own` (`DemoTask.settings`) among them."""
    return {
        "task": args.task,
        "n": args.n,
        "seed": args.seed,
        "split_counts": dict(zip(SPLITS, counts, strict=True)),
        "max_scenes": args.max_scenes,
        **own,
    }


def _samples(out: Path) -> list[str]:
    """The sample folders (``<split>/<name>``) of `out`'s splits, sorted."""
    return [
        f"{split}/{sample.name}"
        for split in SPLITS
        if (out / split).is_dir()
        for sample in list_samples(out, split)
    ]


def _read_record(path: Path) -> dict:
    """A generation record's JSON; InputError where it is corrupt."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"--out: generation record {path} is corrupt ({error})") from None


def _check_out_set(out: Path, settings: dict) -> None:
    """Raises InputError where the samples in `out` are not the run of `settings`'s: a record
    of other settings (``SETTINGS_FILE`` or a finished run's ``SUMMARY_FILE``), no record, or a
    sample outside the run's slots. A folder without samples takes any run."""
    samples = _samples(out)
    if not samples:
        return
    records = [out / name for name in (SETTINGS_FILE, SUMMARY_FILE) if (out / name).is_file()]
    if not records:
        raise InputError(
            f"--out {out} holds samples ({samples[0]}, ...) without a generation record "
            f"({SETTINGS_FILE}): not a demo set of generate-demos; give a new or empty folder"
        )
    for path in records:
        record = _read_record(path)
        differ = [
            f"{key} {record.get(key)!r} -> {value!r}"
            for key, value in settings.items()
            if record.get(key) != value
        ]
        if differ:
            raise InputError(
                f"--out {out} holds samples generated with other settings ({'; '.join(differ)}; "
                f"{path.name}); resuming needs the same settings, a new set a new or empty folder"
            )
    counts = list(settings["split_counts"].values())
    slots = {str(_slot_dir(Path(), counts, slot)) for slot in range(settings["n"])}
    foreign = [name for name in samples if name not in slots]
    if foreign:
        raise InputError(
            f"--out {out} holds samples outside this run's {settings['n']} slots ({foreign[0]}"
            f"{', ...' if len(foreign) > 1 else ''}); give a new or empty folder"
        )


def main(args: argparse.Namespace) -> int:
    check_at_least(args, {"n": 1, "workers": 1, "max_scenes": 1, "tasks_per_worker": 1, "seed": 0})
    demos = chosen_task(args, "demos").demos
    own = demos.settings(args)
    demos.check_scenes(
        range(args.seed, args.seed + args.n * args.max_scenes),
        f"--seed {args.seed} --n {args.n} --max-scenes {args.max_scenes}",
    )
    ray_setting = ray_settings(args.ray)
    counts = split_counts(args.n, args.split)
    out = check_output_folder(args.out, "--out")
    settings = _generation_settings(args, counts, own)
    _check_out_set(out, settings)
    with output_folder(out, "--out"):
        try:
            return _generate(args, demos, out, counts, settings, ray_setting)
        except BaseException:
            if not _samples(out):  # the records of no sample go with the folders made
                (out / SETTINGS_FILE).unlink(missing_ok=True)
                (out / FAILED_FILE).unlink(missing_ok=True)
            raise


def _failed_before(out: Path, settings: dict) -> set[int]:
    """The slots that runs of `settings` left empty in `out` (``FAILED_FILE``, and a finished
    run's ``SUMMARY_FILE`` of the same settings); records of other settings count nothing."""
    failed: set[int] = set()
    for name, key in ((FAILED_FILE, None), (SUMMARY_FILE, "slots_failed")):
        path = out / name
        if not path.is_file():
            continue
        record = _read_record(path)
        own = record.get("settings", {}) if key is None else record
        if all(own.get(k) == v for k, v in settings.items()):
            failed.update(int(slot) for slot in record.get(key or "slots", []))
    return failed


def _write_failed(out: Path, settings: dict, failed: set[int]) -> None:
    record = {"settings": settings, "slots": sorted(failed)}
    write_text_atomic(out / FAILED_FILE, json.dumps(record, indent=1) + "\n")


def _generate(
    args: argparse.Namespace,
    demos: DemoTask,
    out: Path,
    counts: list[int],
    settings: dict,
    ray_setting: dict,
) -> int:
    """`main`'s run once its input is checked: writes the settings record, collects the slots
    not complete yet with the task's `demos` and writes the summary (`settings` and
    `ray_setting` in it)."""
    for split in SPLITS:
        (out / split).mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / SETTINGS_FILE, json.dumps(settings, indent=1) + "\n")
    failed = _failed_before(out, settings)
    jobs, done, skipped = [], 0, []
    for slot in range(args.n):
        sample_dir = _slot_dir(out, counts, slot)
        if is_complete_sample(sample_dir):
            done += 1
            continue
        if slot in failed and not args.retry_failed:
            skipped.append(slot)
            continue
        jobs.append(
            {
                "demos": demos,
                "settings": settings,
                "slot": slot,
                "seed": args.seed,
                "n": args.n,
                "sample_dir": str(sample_dir),
                "max_scenes": args.max_scenes,
            }
        )
    backend = f"{args.workers} worker(s)" if args.ray is None else f"Ray tasks on {args.ray}"
    print(
        f"generate-demos: {args.n} samples (train/dev/test {counts[0]}/{counts[1]}/{counts[2]})"
        f" in {out}; {done} already complete, "
        + (f"{len(skipped)} failed before (--retry-failed collects them), " if skipped else "")
        + f"{len(jobs)} to collect with {backend}",
        flush=True,
    )
    start = time.perf_counter()
    records = []
    bar = tqdm(total=len(jobs), unit="demo", file=sys.stderr, dynamic_ncols=True)
    # Worker processes even for one worker: every built station keeps some tens of MB that
    # Python cannot free (pydrake systems defined in Python), so workers are replaced after
    # --tasks-per-worker slots.
    try:
        with worker_results(
            collect_slot, jobs, args.workers, args.tasks_per_worker, ray_address=args.ray
        ) as results:
            for record in results:
                records.append(record)
                now = failed - {record["slot"]} if record["accepted"] else failed | {record["slot"]}
                if now != failed:
                    failed = now
                    _write_failed(out, settings, failed)
                accepted = sum(r["accepted"] for r in records)
                tries = sum(r["tries"] for r in records)
                bar.set_postfix(accepted=f"{accepted}/{len(records)}", tries=tries)
                bar.update(1)
    finally:
        bar.close()
    wall = time.perf_counter() - start
    records.sort(key=lambda r: r["slot"])
    accepted = [r for r in records if r["accepted"]]
    tries = sum(r["tries"] for r in records)
    scenes = sum(r["scenes"] for r in records)
    summary = {
        **settings,
        "workers": args.workers,
        **ray_setting,
        "already_complete": done,
        "skipped_failed_before": len(skipped),
        "collected": len(accepted),
        "slots_failed": sorted(failed),
        "proposals": tries,
        "scenes": scenes,
        "acceptance_rate_per_proposal": len(accepted) / tries if tries else None,
        "acceptance_rate_per_scene": len(accepted) / scenes if scenes else None,
        "tries_per_accepted": tries / len(accepted) if accepted else None,
        "wall_time_s": wall,
        "seconds_per_accepted_demo": wall / len(accepted) if accepted else None,
        "cpu_seconds_per_accepted_demo": (
            sum(r["wall_time"] for r in records) / len(accepted) if accepted else None
        ),
        "episode_mean_s": {
            key: float(np.mean([r["episode"][key] for r in records]))
            for key in ("capture", "perception", "simulation", "rendering", "total", "simulated")
        }
        if records
        else None,
    }
    write_text_atomic(out / SUMMARY_FILE, json.dumps(summary, indent=1))
    if records:
        print(
            f"accepted {len(accepted)}/{len(records)} slots; {tries} proposals on {scenes} "
            f"scenes: acceptance rate {summary['acceptance_rate_per_proposal']:.2f} per "
            f"proposal, {summary['acceptance_rate_per_scene']:.2f} per scene; "
            + (
                f"{summary['seconds_per_accepted_demo']:.1f} s per accepted demo "
                f"({summary['cpu_seconds_per_accepted_demo']:.1f} s of one worker)"
                if accepted
                else "no demo accepted"
            ),
            flush=True,
        )
    print(f"wrote {out / SUMMARY_FILE}", flush=True)
    if failed:
        print(f"slots without a demo: {summary['slots_failed']}", flush=True)
    return 0
