"""The probe's cases on data, checkpoints, commands and the DMP API (benchmarks/bad_inputs.py):
each a function of the fixtures -> (outcome, the line that tells)."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np
from probe_harness import (
    CHECKPOINTS,
    ROOT,
    Fixtures,
    Run,
    cli,
    default_sigint,
    edit_demo,
    first_sample,
    judge,
    last_line,
    raises,
    tree,
)
from pydrake.math import RigidTransform, RotationMatrix

from rgb2dmp.system import dmp_path
from rgb2dmp.system.projection import ImageToPlaneProjection

REAL_CHECKPOINT = CHECKPOINTS / "unveil_real_resnet18"

# ---------------------------------------------------------------------------------------------
# Command lines.


def argv(line: str, *extra: str, **fields: object) -> list[str]:
    """The words of `line`, each with its {name} fields filled from `fields` (after the split,
    so a path may hold spaces), then `extra`."""
    return [word.format(**fields) for word in line.split()] + list(extra)


def evaluate_argv(data: Path, *extra: str, checkpoint: Path = REAL_CHECKPOINT) -> list[str]:
    """`rgb2dmp evaluate` of `checkpoint` on `data`'s train split with `extra`."""
    return argv("evaluate --checkpoint {c} --data {d} --splits train", *extra, c=checkpoint, d=data)


def episodes_argv(
    *extra: str, task: str = "unveil", policy: str = "demonstrator-camera", seeds: str = "8000:8001"
) -> list[str]:
    """`rgb2dmp episodes` of `task` on the scenes `seeds` with `policy` and `extra`."""
    return argv("episodes --task {t} --policy {p} --seeds {s}", *extra, t=task, p=policy, s=seeds)


def demos_argv(out: Path, seed: str = "1000") -> list[str]:
    """`rgb2dmp generate-demos` of one demo on scene `seed`, into `out`'s train split."""
    return argv("generate-demos --n 1 --seed {s} --out {o} --split 1,0,0", s=seed, o=out)


def train_argv(data: Path, out: Path, *extra: str, epochs: int = 1) -> list[str]:
    """`rgb2dmp train` of a small Resnet-DMP (64 px) for `epochs` with `extra`."""
    line = "train --model resnet18_dmp --data {d} --out {o} --epochs {e} --input-size 64"
    return argv(line, *extra, d=data, o=out, e=epochs)


def judge_left(run: Run, *paths: Path) -> tuple[str, str]:
    """`judge`'s outcome of `run`; lost if a refused run left any of `paths`."""
    return judge(run, lost=run.rc != 0 and any(path.exists() for path in paths))


# ---------------------------------------------------------------------------------------------
# Cases: (area, name, function of the fixtures -> (outcome, line)).


def data_zero_length_path(fx: Fixtures):
    data = fx.real_copy()
    edit_demo(
        first_sample(data),
        lambda d: d.__setitem__("trajectory_px_xy", [[320.0, 240.0]] * len(d["trajectory_px_xy"])),
    )
    return judge(cli(evaluate_argv(data)))


def scaled_weights(fx: Fixtures) -> Path:
    data = fx.real_copy()

    def edit(d):
        d["mp"]["weights_normalized_xy"] = (
            np.asarray(d["mp"]["weights_normalized_xy"]) * 1000.0
        ).tolist()

    edit_demo(first_sample(data), edit)
    return data


def data_weights_not_fitting_evaluate(fx: Fixtures):
    return judge(cli(evaluate_argv(scaled_weights(fx))))


def data_weights_not_fitting_show(fx: Fixtures):
    data = scaled_weights(fx)
    out = fx.fresh("sheet").with_suffix(".png")
    return judge(cli(argv("show-dataset {d} --out {o} --split train", d=data, o=out)))


def ckpt_bit_rot_evaluate(fx: Fixtures):
    data = fx.real_copy()
    return judge(cli(evaluate_argv(data, checkpoint=fx.bit_rot("unveil_real_resnet18"))))


def ckpt_bit_rot_copy(fx: Fixtures):
    ckpt = fx.bit_rot("unveil_real_resnet18")
    out = fx.fresh("copy")
    return judge_left(cli(argv("copy-checkpoint {c} {o}", c=ckpt, o=out)), out)


def train_case(fx: Fixtures, *extra: str):
    """A training on a copy of the real set with `extra` options; lost if a refused run left
    its --out folder."""
    data = fx.real_copy()
    out = fx.fresh("train")
    return judge_left(cli(train_argv(data, out, "--no-progress", *extra), timeout=300), out)


def train_option(option: str, value: str):
    def case(fx: Fixtures):
        return train_case(fx, option, value)

    return case


def ckpt_bit_rot_init_from(fx: Fixtures):
    return train_case(fx, "--init-from", str(fx.bit_rot("unveil_real_resnet18")))


def ckpt_copy_keeps_segmenter(fx: Fixtures):
    out = fx.fresh("grasp_copy")
    run = cli(argv("copy-checkpoint {c} {o}", c=CHECKPOINTS / "grasp_sim_resnet18", o=out))
    complete = (out / "segmenter").is_dir() and any((out / "segmenter").iterdir())
    if run.rc == 0 and not complete:
        return "lost", "the copy has no segmenter/"
    return judge(run, done_right=complete)


def ckpt_grasp_to_unveil(fx: Fixtures):
    return judge(cli(episodes_argv(policy=str(CHECKPOINTS / "grasp_sim_resnet18"))))


def seeds_training_scenes(fx: Fixtures):
    policy = str(CHECKPOINTS / "unveil_sim_resnet18")
    return judge(cli(episodes_argv(policy=policy, seeds="1000:1001")))


def seeds_demos_on_table(fx: Fixtures):
    out = fx.fresh("demos")
    return judge_left(cli(demos_argv(out, "5000")), out)


def seeds_demos_into_real(fx: Fixtures):
    data = fx.real_copy()
    before = tree(data)
    run = cli(demos_argv(data))
    return judge(run, lost=run.rc != 0 and tree(data) != before)


def lost_generation_seed(fx: Fixtures):
    out = fx.fresh("demos")
    first = cli(demos_argv(out), timeout=400)
    if first.rc != 0:
        return "traceback", f"the first generation failed: {last_line(first.err)}"
    record = (out / "generation.json").read_text()
    run = cli(demos_argv(out, "1010"), timeout=400)
    return judge(run, lost=(out / "generation.json").read_text() != record)


@contextmanager
def texture_cache(fx: Fixtures) -> Iterator[Path]:
    """Points the commands started in the block at a new texture cache (``RGB2DMP_CACHE``,
    not made yet) and yields it; the variable is restored after the block."""
    cache = fx.fresh("cache")
    previous = os.environ.get("RGB2DMP_CACHE")
    os.environ["RGB2DMP_CACHE"] = str(cache)
    try:
        yield cache
    finally:
        if previous is None:
            del os.environ["RGB2DMP_CACHE"]
        else:
            os.environ["RGB2DMP_CACHE"] = previous


def debris(fx: Fixtures, args: Callable[[Path], list[str]]):
    """A command given a new output path `out` and a new texture cache; lost if a refused run
    left either."""
    out = fx.fresh("out")
    with texture_cache(fx) as cache:
        run = cli(args(out))
    return judge_left(run, out, cache)


def lost_episodes_out(fx: Fixtures):
    return debris(fx, lambda out: episodes_argv("--out", str(out), policy="no-such-policy"))


def lost_vary_out(fx: Fixtures):
    data = fx.real_copy()
    line = "vary-grasp-demos --data {d} --out {o} --seed 0 --min 5 --max 1"
    return debris(fx, lambda out: argv(line, d=data, o=out))


def lost_segmenter_out(fx: Fixtures):
    line = "train-segmenter --data {d} --out {o} --epochs 1"
    return debris(fx, lambda out: argv(line, d=fx.fresh("none"), o=out))


def lost_side_out(fx: Fixtures):
    data = fx.real_copy()
    line = "train-side --paths {p} --data {d} --out {o} --epochs 1"
    return debris(fx, lambda out: argv(line, p=fx.fresh("none"), d=data, o=out))


def file_as_out(fx: Fixtures, args: Callable[[Path], list[str]], suffix: str = ""):
    file = fx.fresh("file_out") / f"a_file{suffix}"
    file.parent.mkdir()
    file.write_text("keep me\n")
    run = cli(args(file))
    return judge(run, lost=file.read_text() != "keep me\n")


def tb_train_out_file(fx: Fixtures):
    data = fx.real_copy()
    return file_as_out(fx, lambda f: train_argv(data, f))


def tb_demos_out_file(fx: Fixtures):
    return file_as_out(fx, demos_argv)


def tb_overlays_file(fx: Fixtures):
    data = fx.real_copy()
    return file_as_out(fx, lambda f: evaluate_argv(data, "--overlays", str(f)))


def evaluate_option(option: str, value: str):
    def case(fx: Fixtures):
        return judge(cli(evaluate_argv(fx.real_copy(), option, value)))

    return case


def ray_address(address: str):
    def case(fx: Fixtures):
        return judge(cli(episodes_argv("--ray", address), timeout=120))

    return case


def tb_vary_without_scene_seed(fx: Fixtures):
    data = fx.real_copy()
    out = fx.fresh("variants")
    return judge_left(
        cli(argv("vary-grasp-demos --data {d} --out {o} --seed 0", d=data, o=out)), out
    )


def tb_train_ctrl_c(fx: Fixtures):
    data = fx.real_copy(n_train=8, n_dev=2)
    out = fx.fresh("train")
    run = cli(train_argv(data, out, "--no-progress", epochs=50), timeout=120, interrupt_after=40)
    if run.timed_out:
        return "hang", "still running 120 s after Ctrl-C"
    if run.rc == 0:
        return "silent", "finished before the interrupt (raise interrupt_after's time)"
    text = run.out + run.err
    if "Traceback" in text:
        return "traceback", last_line(text)
    resumed = cli(train_argv(data, out, "--no-progress"), timeout=300)
    if run.rc == 130 and len([x for x in run.err.splitlines() if x.strip()]) <= 1:
        return (
            "done right" if resumed.rc in (0, 2) and "Traceback" not in resumed.err else "lost"
        ), last_line(run.err)
    return "traceback", f"exit {run.rc}: {last_line(run.err)}"


def tb_dmp_demo_kernels(fx: Fixtures):
    out = fx.fresh("d").with_suffix(".png")
    return judge(cli(argv("dmp-demo --n-kernels 100000 --out {o}", o=out), timeout=120))


def api_phases_outside(fx: Fixtures):
    y = np.stack([np.linspace(0, 1, 50), np.linspace(0, 2, 50)])
    return raises(lambda: dmp_path.fit_weights(y, 10, s=np.linspace(-1, 2, 50)))


def api_phases_equal(fx: Fixtures):
    y = np.stack([np.linspace(0, 1, 50), np.linspace(0, 2, 50)])
    return raises(lambda: dmp_path.fit_weights(y, 10, s=np.full(50, 0.5)))


def api_generalize_phases(fx: Fixtures):
    y = np.stack([np.linspace(0, 1, 50), np.linspace(0, 2, 50)])
    weights = dmp_path.fit_weights(y, 10)
    return raises(
        lambda: dmp_path.generalize(weights, np.linspace(-1, 3, 20), np.zeros(2), np.ones(2))
    )


def api_nearly_closed(fx: Fixtures):
    s = np.linspace(0, 1, 100)
    loop = np.stack([np.sin(2 * np.pi * s), 1 - np.cos(2 * np.pi * s)])
    loop[:, -1] = loop[:, 0] + 1e-4
    weights = dmp_path.fit_weights(loop, 10)
    try:
        path = dmp_path.generalize(weights, s, np.zeros(2), np.ones(2))
    except ValueError as error:
        return "refused", str(error).splitlines()[0][:160]
    # A start-goal span near zero must not scale the loop up by 1 / span (K_s of Eq. 2).
    extent = np.ptp(path, axis=1).max()
    if extent > 10.0 * (np.ptp(loop, axis=1).max() + 1.0):
        return "silent", f"the generalised loop spans {extent:.3g} (the demo 2)"
    return "done right", f"the generalised loop spans {extent:.3g} (the demo 2): not scaled by K_s"


def api_grazing_ray(fx: Fixtures):
    # Camera 1 m above the plane z = 0, optical axis (camera +z) along world +x: the ray of
    # pixel row 240.5 is parallel to the plane, row 241 meets it about 1000 m away.
    R_WC = RotationMatrix(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
    X_WC = RigidTransform(R_WC, [0.0, 0.0, 1.0])

    def project():
        system = ImageToPlaneProjection(500.0, 500.0, 320.0, 240.0, [0, 0, 0], [0, 0, 1], X_WC)
        context = system.CreateDefaultContext()
        system.get_input_port(0).FixValue(context, [320.0, 241.0])
        p_W = system.get_output_port(0).Eval(context)
        if not np.all(np.isfinite(p_W)):
            raise ValueError("no point (non-finite)")
        return p_W

    return raises(project)


# ---------------------------------------------------------------------------------------------
# The unveil scene options (--vine, --background-images), path-file policies, show-scenes and
# benchmarks/episode.py --set.


SCENE_COMMANDS: dict[str, Callable[[Path], list[str]]] = {
    "episodes": lambda out: episodes_argv("--out", str(out)),
    "generate-demos": lambda out: argv(
        "generate-demos --n 1 --seed 1000 --split 1,0,0 --out {o}", o=out
    ),
    "annotate": lambda out: argv(
        "annotate --task unveil --seeds 1000:1001 --port 0 --out {o}", o=out
    ),
}
"""Argv of each command that takes the unveil scene options, writing into a given folder."""


def vine_option(vine: str, **options: str):
    """`rgb2dmp episodes --vine VINE` with `options` (task, policy) of `episodes_argv`; lost if
    a refused run left anything."""

    def case(fx: Fixtures):
        return debris(fx, lambda out: episodes_argv("--out", str(out), "--vine", vine, **options))

    return case


def photo_folder(fx: Fixtures, files: dict[str, int | bytes] | None) -> Path:
    """A new folder for --background-images: file name -> the side (px) of a grey square PNG,
    or the file's bytes; None: a path where no folder is."""
    folder = fx.fresh("photos")
    for name, content in (files or {}).items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            cv2.imwrite(str(path), np.full((content, content, 3), 128, np.uint8))
    if files is not None:
        folder.mkdir(exist_ok=True)
    return folder


NO_USABLE_PHOTO = {
    "notes.txt": b"not a photograph\n",
    "small.png": 32,
    "broken.jpg": b"\xff\xd8\xff not a JPEG",
    ".hidden.png": 128,
    "inner/photo.png": 128,
}
"""Files none of which --background-images may use: text, a photo under 64 px a side, bytes
that no decoder reads, and usable photos only hidden or in a subfolder."""


def background_images(command: str, files: dict[str, int | bytes] | None, *extra: str):
    """`command` (a key of SCENE_COMMANDS) with --background-images of a `photo_folder` of
    `files` and `extra`; lost if a refused run left anything or changed the folder."""

    def case(fx: Fixtures):
        folder = photo_folder(fx, files)
        before = tree(folder)
        outcome = debris(
            fx,
            lambda out: [*SCENE_COMMANDS[command](out), "--background-images", str(folder), *extra],
        )
        if tree(folder) != before:
            return "lost", f"{folder} changed"
        return outcome

    return case


def path_policy(content: str | None):
    """`rgb2dmp episodes --policy path:FILE` of a file holding `content` (None: no file)."""

    def case(fx: Fixtures):
        file = fx.fresh("path_policy") / "path.json"
        file.parent.mkdir()
        if content is not None:
            file.write_text(content)
        return debris(fx, lambda out: episodes_argv("--out", str(out), policy=f"path:{file}"))

    return case


def fake_real_set(fx: Fixtures, n: int = 2) -> Path:
    """A folder laid out as the real set: `n` train samples holding a 640 x 480 rgb.png."""
    root = fx.fresh("fake_real")
    for k in range(n):
        (root / "train" / f"s{k}").mkdir(parents=True)
        cv2.imwrite(str(root / "train" / f"s{k}" / "rgb.png"), np.full((480, 640, 3), 90, np.uint8))
    return root


def show_scenes(*options: str, real: bool = True):
    """`rgb2dmp show-scenes` with `options`, --real a `fake_real_set` (or, real False, a path
    where no folder is) and --out a PNG in a new folder; lost if a refused run left anything."""

    def case(fx: Fixtures):
        root = fake_real_set(fx) if real else fx.fresh("no_real")
        line = "show-scenes --real {r} --out {o}"
        return debris(fx, lambda out: argv(line, *options, r=root, o=out / "sheet.png"))

    return case


def show_scenes_out_exists(fx: Fixtures):
    root = fake_real_set(fx)
    line = "show-scenes --real {r} --seeds 0:1 --out {o}"
    return file_as_out(fx, lambda f: argv(line, r=root, o=f), ".png")


def benchmark(name: str, args: list[str], timeout: float = 120.0) -> Run:
    """Runs `python benchmarks/NAME.py ARGS` in a new process."""
    try:
        done = subprocess.run(
            [sys.executable, str(ROOT / "benchmarks" / f"{name}.py"), *args],
            capture_output=True,
            text=True,
            cwd=ROOT,
            timeout=timeout,
            preexec_fn=default_sigint,
        )
    except subprocess.TimeoutExpired:
        return Run(None, "", "", True)
    return Run(done.returncode, done.stdout, done.stderr, False)


def episode_benchmark_set(setting: str):
    """benchmarks/episode.py (its default task, policy and seeds) with ``--set SETTING``."""

    def case(fx: Fixtures):
        return judge(benchmark("episode", ["--set", setting], timeout=300))

    return case
