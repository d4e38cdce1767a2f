"""``rgb2dmp annotate``: a person's demonstrations, drawn on the camera image in a browser.

    rgb2dmp annotate --task unveil --seeds A:B --out DIR [--split train|dev|test]
        [--viewpoint default|random] [--background white|foliage|shapes|mixed] [--port 8765]
    rgb2dmp annotate --images DIR --out DIR [--split train|dev|test] [--port 8765]

Starts a web server on 127.0.0.1 (the port and the page's URL are printed) serving one page:
the current scene's image, on which the person draws the path with the mouse, a pen or a
finger (undo, clear, submit, skip). With ``--seeds`` (the paper's procedure) each scene is a
simulated unveil scene: on submit the DMP is fitted to the path, which is projected onto the
vine plane (Algorithm 1) and executed in the Drake station; the page shows the camera image at
the end, the visible stem fraction and a link to the episode's Meshcat recording. A success
(fraction >= 0.8) is stored and the page moves to the next scene; a failure is recorded and the
person draws again. With ``--images`` each PNG of a folder (640 x 480, e.g. from a real camera)
is a scene and a drawn path is stored at once. The page shows the scenes stored, skipped and
left, and the tries.

Samples go to ``DIR/<split>/<name>/`` in the dataset format (`rgb2dmp.learned.dataset`, for
``rgb2dmp train`` and ``rgb2dmp show-dataset``; ``meta.policy`` "person"), the tries' files to
``DIR/annotate/`` (`rgb2dmp.diagrams.annotate_scenes`). Running the command again on the same
DIR resumes: stored and skipped scenes are not shown again. ``rgb2dmp train`` reads the splits
train and dev: annotate other scenes with ``--split dev``.

Scene seeds: a person's demos are training data, so seeds of the evaluation, validation and
test ranges (`rgb2dmp.diagrams.seeds`: EVAL_*, VALIDATION_SEEDS, TEST_SEEDS) are refused; the
sim demos' scenes (SIM_DEMO_SEEDS, e.g. 1000:1143, the paper-style default-view ones) serve.

Ctrl-C stops the server; what is stored stays stored.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from rgb2dmp.system.errors import InputError

__all__ = ["DEFAULT_PORT", "add_arguments", "main"]

DEFAULT_PORT = 8765
"""The server's port unless --port says otherwise (0: any free port)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from rgb2dmp.diagrams.generate_demos import DEMO_BACKGROUNDS, SPLITS

    parser.add_argument("--task", default="unveil", help="the task (unveil)")
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--seeds", help="simulated scenes A:B (B exclusive), executed on submit")
    source.add_argument("--images", type=Path, help="a folder of 640x480 PNGs, no execution")
    parser.add_argument("--out", type=Path, required=True, help="dataset folder (resumed)")
    parser.add_argument(
        "--split", default="train", choices=SPLITS, help="the split stored into (default train)"
    )
    parser.add_argument(
        "--viewpoint",
        default="default",
        choices=("default", "random"),
        help="--seeds: the camera's viewpoint, the default one or each scene's random one",
    )
    parser.add_argument(
        "--background",
        default="white",
        choices=DEMO_BACKGROUNDS,
        help="--seeds: the backboard, as for generate-demos",
    )
    parser.add_argument(
        "--port", type=int, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT}; 0: free)"
    )


def _CheckArguments(args: argparse.Namespace) -> None:
    if args.task != "unveil":
        raise InputError(
            f"--task must be 'unveil' (a grasp path also needs its yaw and target mask); "
            f"got {args.task!r}"
        )
    if args.images is not None:
        for name, default in (("viewpoint", "default"), ("background", "white")):
            if getattr(args, name) != default:
                raise InputError(f"--{name} is for simulated scenes (--seeds), not --images")


def main(args: argparse.Namespace) -> int:
    from rgb2dmp.diagrams.annotate_scenes import ImageAnnotation, UnveilAnnotation
    from rgb2dmp.diagrams.annotate_server import HOST, MakeAnnotateApp, MakeServer, OneThread
    from rgb2dmp.diagrams.seeds import ParseSeeds

    _CheckArguments(args)
    seeds = None if args.seeds is None else ParseSeeds(args.seeds)
    run = OneThread()
    try:
        if seeds is None:
            annotation = run(ImageAnnotation, args.images, args.out, args.split, args.task)
        else:
            annotation = run(
                UnveilAnnotation, seeds, args.out, args.split, args.viewpoint, args.background
            )
        server = MakeServer(
            MakeAnnotateApp(annotation, run, lambda line: print(line, flush=True)), args.port
        )
        logging.getLogger("werkzeug").setLevel(logging.WARNING)
        progress = annotation.Progress()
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
            progress = run(annotation.Progress)
            print(
                f"annotate: {progress['stored']} stored, {progress['skipped']} skipped, "
                f"{progress['left']} left",
                flush=True,
            )
            if seeds is not None:
                run(annotation.Close)
    finally:
        run.Shutdown()
    return 0
