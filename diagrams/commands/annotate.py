"""``rgb2dmp annotate``: a person's demonstrations, drawn on the camera image in a browser.

    rgb2dmp annotate --task unveil --seeds A:B --out DIR [--split train|dev|test]
        [--viewpoint default|random] [--background white|foliage|shapes|mixed] [--port 8765]
    rgb2dmp annotate --task grasp --seeds A:B [--target mug|can|box|ball] --out DIR
        [--split train|dev|test] [--port 8765]
    rgb2dmp annotate --images DIR --out DIR [--split train|dev|test] [--port 8765]

Starts a web server on 127.0.0.1 (the port and the page's URL are printed) serving one page:
the current scene's image, on which the person draws the path with the mouse, a pen or a
finger (undo, clear, submit, skip). The server obeys only its own page: a request under another
host name, and a submit or skip from another page of the browser, are refused
(`rgb2dmp.diagrams.annotate.server`). With ``--seeds`` (the paper's procedure) each scene is a
simulated scene: on submit the DMP is fitted to the path, which is projected onto the task
plane (Algorithm 1) and executed in the Drake station; the page shows the camera image at the
end, the outcome and a link to the episode's Meshcat recording. A success is stored and the
page moves to the next scene; a failure is recorded and the person draws again.

The task (``--task``, from the registry `rgb2dmp.diagrams.tasks`) adds its own options, checks
the arguments and makes the scenes (its `AnnotationTask`); an option of another task is
refused. ``--task unveil`` (`rgb2dmp.diagrams.unveil.annotate`): a vine scene; success is the
stem unveiled (visible fraction >= 0.8). ``--task grasp`` (`rgb2dmp.diagrams.grasp.annotate`):
a clutter table; the page names the target (its kind, ``--target`` or TARGET_KINDS[seed % 4];
one object of that kind is on the table) and the person draws the approach of the gripper's
finger tips, from free table away from the target to where the tips stop; the gripper keeps
one yaw along the path, the direction from the drawn start to the drawn end (the ground-truth
policies' straight paths). A try is one grasp attempt; success is the target grasped and
lifted, the sample a grasp sample (x, y, yaw path, target kind, target mask), as
``generate-demos --task grasp`` writes.

With ``--images`` each PNG of a folder (640 x 480, e.g. from a real camera) is a scene and a
drawn unveil path is stored at once (unveil only: a grasp sample needs its target's mask, which
one's own images lack). The page shows the scenes stored, skipped and left, and the tries.

Samples go to ``DIR/<split>/<name>/`` in the dataset format (`rgb2dmp.system.samples`, for
``rgb2dmp train`` and ``rgb2dmp show-dataset``; ``meta.policy`` "person"), the tries' files to
``DIR/annotate/`` (`rgb2dmp.diagrams.annotate.annotation`). Running the command again on the same
DIR resumes: stored and skipped scenes are not shown again. ``rgb2dmp train`` reads the splits
train and dev: annotate other scenes with ``--split dev``.

Scene seeds: a person's demos are training data, so seeds of the evaluation, validation and
test ranges (`rgb2dmp.diagrams.episodes.seeds`) are refused: for unveil EVAL_*, VALIDATION_SEEDS,
TEST_SEEDS, where the sim demos' scenes (SIM_DEMO_SEEDS, e.g. 1000:1143, the paper-style
default-view ones) serve; for grasp GRASP_VALIDATION_SEEDS, GRASP_TEST_SEEDS, GRASP_EVAL_SEEDS,
GRASP_CONFIRM_SEEDS and SEGMENTATION_SEEDS, where the grasp demos' scenes (GRASP_DEMO_SEEDS,
e.g. 120000:120100) serve.

Ctrl-C stops the server; what is stored stays stored.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from rgb2dmp.diagrams.annotate.server import (
    HOST,
    OneThread,
    make_annotate_app,
    make_annotate_server,
)
from rgb2dmp.diagrams.episodes.seeds import parse_seeds
from rgb2dmp.diagrams.tasks import add_task_options, chosen_task
from rgb2dmp.system.sample_sets import SPLITS

__all__ = ["DEFAULT_PORT", "add_arguments", "main"]

DEFAULT_PORT = 8765
"""The server's port unless --port says otherwise (0: any free port)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--seeds", help="simulated scenes A:B (B exclusive), executed on submit")
    source.add_argument("--images", type=Path, help="a folder of 640x480 PNGs, no execution")
    parser.add_argument("--out", type=Path, required=True, help="dataset folder (resumed)")
    parser.add_argument(
        "--split", default="train", choices=SPLITS, help="the split stored into (default train)"
    )
    parser.add_argument(
        "--port", type=int, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT}; 0: free)"
    )
    add_task_options(parser, "annotation")


def main(args: argparse.Namespace) -> int:
    task = chosen_task(args, "annotation").annotation
    task.check_arguments(args)
    seeds = None if args.seeds is None else parse_seeds(args.seeds)
    run = OneThread()
    try:
        annotation = run(task.make_annotation, args, seeds, args.out, args.split)
        server = make_annotate_server(
            make_annotate_app(annotation, run, lambda line: print(line, flush=True)), args.port
        )
        logging.getLogger("werkzeug").setLevel(logging.WARNING)
        progress = annotation.progress()
        what = "images" if seeds is None else f"scene seeds {seeds.start}:{seeds.stop}"
        print(
            f"annotate: {progress['total']} scenes ({what}) into {args.out / args.split}: "
            f"{progress['stored']} stored, {progress['skipped']} skipped, {progress['left']} left",
            flush=True,
        )
        print(f"annotate: listening on {HOST} port {server.port}", flush=True)
        print(f"annotate: open http://{HOST}:{server.port}/ (Ctrl-C stops)", flush=True)
        try:
            server.serve_forever()
        except KeyboardInterrupt:
            print("annotate: stopped", flush=True)
        finally:
            server.server_close()
            progress = run(annotation.progress)
            print(
                f"annotate: {progress['stored']} stored, {progress['skipped']} skipped, "
                f"{progress['left']} left",
                flush=True,
            )
            if seeds is not None:
                run(annotation.close)
    finally:
        run.shutdown()
    return 0
