"""Probe: feeds the project bad input, as a careful user or an attacker would, and counts the
outcomes per area.

Each case runs on copies in a temporary folder (nothing of the checkout or the data is
changed) and ends in one of:
    refused    the command exits non-zero with one error line (argparse's usage line allowed),
               or the API raises InputError / ValueError, or the server answers 4xx;
    done right the input is handled correctly (e.g. a copy that keeps every part);
    traceback  a Python traceback reaches the user (or the server answers 5xx);
    silent     the bad input is accepted (exit 0, a 2xx answer, no exception);
    lost       data was lost or garbled, or a refused command left debris behind;
    hang       the command ran past its time limit.

    python benchmarks/bad_inputs.py [--data ../shared/datasets/unveil_real] [--only AREA]
        [--json]

Cases that need the real demo set are skipped (and said) when it is absent. Prints one line a
case and a table of counts per area.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import probe_cases as cases
import probe_server as server
from probe_harness import OUTCOMES, ROOT, Fixtures

CASES: list[tuple[str, str, Callable[[Fixtures], tuple[str, str]], bool]] = [
    # (area, name, case, needs the real set)
    ("data", "zero-length path evaluated", cases.data_zero_length_path, True),
    ("data", "weights x1000 evaluated", cases.data_weights_not_fitting_evaluate, True),
    ("data", "weights x1000 drawn", cases.data_weights_not_fitting_show, True),
    ("checkpoints", "bit rot evaluated", cases.ckpt_bit_rot_evaluate, True),
    ("checkpoints", "bit rot copied", cases.ckpt_bit_rot_copy, False),
    ("checkpoints", "bit rot trained on (--init-from)", cases.ckpt_bit_rot_init_from, True),
    ("checkpoints", "grasp copy keeps segmenter/", cases.ckpt_copy_keeps_segmenter, False),
    ("checkpoints", "grasp checkpoint to --task unveil", cases.ckpt_grasp_to_unveil, False),
    ("commands", "episodes on a checkpoint's training scenes", cases.seeds_training_scenes, False),
    ("commands", "generate-demos on the table's scenes", cases.seeds_demos_on_table, False),
    ("commands", "generate-demos into the real set", cases.seeds_demos_into_real, True),
    (
        "commands",
        "train --average-from beyond --epochs",
        cases.train_option("--average-from", "5"),
        True,
    ),
    ("commands", "train --lr inf", cases.train_option("--lr", "inf"), True),
    ("commands", "generate-demos resumed with another --seed", cases.lost_generation_seed, False),
    ("commands", "episodes refused: --out left", cases.lost_episodes_out, False),
    ("commands", "vary-grasp-demos refused: --out left", cases.lost_vary_out, True),
    ("commands", "train-segmenter refused: --out left", cases.lost_segmenter_out, False),
    ("commands", "train-side refused: --out left", cases.lost_side_out, True),
    ("commands", "episodes --ray 127.0.0.1:1", cases.ray_address("127.0.0.1:1"), False),
    ("commands", "train --out an existing file", cases.tb_train_out_file, True),
    ("commands", "generate-demos --out an existing file", cases.tb_demos_out_file, False),
    ("commands", "evaluate --overlays an existing file", cases.tb_overlays_file, True),
    ("commands", "evaluate --batch-size 0", cases.evaluate_option("--batch-size", "0"), True),
    ("commands", "evaluate --threads 0", cases.evaluate_option("--threads", "0"), True),
    ("commands", "evaluate --workers -1", cases.evaluate_option("--workers", "-1"), True),
    ("commands", "train --input-size 1", cases.train_option("--input-size", "1"), True),
    ("commands", "train --n-kernels 1", cases.train_option("--n-kernels", "1"), True),
    ("commands", "--ray notanaddress", cases.ray_address("notanaddress"), False),
    ("commands", "--ray ray://127.0.0.1:1", cases.ray_address("ray://127.0.0.1:1"), False),
    (
        "commands",
        "vary-grasp-demos without meta.scene_seed",
        cases.tb_vary_without_scene_seed,
        True,
    ),
    ("commands", "Ctrl-C in train, then resume", cases.tb_train_ctrl_c, True),
    ("commands", "dmp-demo --n-kernels 100000", cases.tb_dmp_demo_kernels, False),
    ("commands", "episodes --vine bogus", cases.vine_option("bogus"), False),
    (
        "commands",
        "episodes --task grasp --vine mockup",
        cases.vine_option("mockup", task="grasp", policy="straight"),
        False,
    ),
    (
        "commands",
        "episodes --background-images: an empty folder",
        cases.background_images("episodes", {}),
        False,
    ),
    (
        "commands",
        "episodes --background-images: no such folder",
        cases.background_images("episodes", None),
        False,
    ),
    (
        "commands",
        "episodes --background-images: no usable photograph",
        cases.background_images("episodes", cases.NO_USABLE_PHOTO),
        False,
    ),
    (
        "commands",
        "episodes --background-images with --background busy",
        cases.background_images("episodes", {"a.png": 128}, "--background", "busy"),
        False,
    ),
    (
        "commands",
        "generate-demos --background-images: no usable photograph",
        cases.background_images("generate-demos", cases.NO_USABLE_PHOTO),
        False,
    ),
    (
        "commands",
        "annotate --background-images: an empty folder",
        cases.background_images("annotate", {}),
        False,
    ),
    ("commands", "episodes --policy path: no such file", cases.path_policy(None), False),
    ("commands", "episodes --policy path: not JSON", cases.path_policy("[[100, 200], [300"), False),
    (
        "commands",
        "episodes --policy path: [x, y, yaw] points",
        cases.path_policy("[[100, 200, 0], [300, 400, 0]]"),
        False,
    ),
    (
        "commands",
        "episodes --policy path: a NaN point",
        cases.path_policy("[[100, 200], [NaN, 300], [400, 300]]"),
        False,
    ),
    (
        "commands",
        "episodes --policy path: a point outside the image",
        cases.path_policy("[[100, 200], [700, 300]]"),
        False,
    ),
    (
        "commands",
        "episodes --policy path: a single point",
        cases.path_policy("[[320, 240]]"),
        False,
    ),
    (
        "commands",
        "episodes --policy path: ending at its start",
        cases.path_policy("[[320, 240], [320, 240]]"),
        False,
    ),
    (
        "commands",
        "show-scenes --real: no such folder",
        cases.show_scenes("--seeds", "0:1", real=False),
        False,
    ),
    ("commands", "show-scenes --out an existing file", cases.show_scenes_out_exists, False),
    (
        "commands",
        "show-scenes --count over the real split's samples",
        cases.show_scenes("--seeds", "0:1", "--count", "3"),
        False,
    ),
    (
        "commands",
        "show-scenes --count 25",
        cases.show_scenes("--seeds", "0:1", "--count", "25"),
        False,
    ),
    ("commands", "show-scenes --seeds 3:1", cases.show_scenes("--seeds", "3:1"), False),
    ("commands", "show-scenes --seeds 0:25", cases.show_scenes("--seeds", "0:25"), False),
    (
        "commands",
        "benchmarks/episode.py --set nosuch=1",
        cases.episode_benchmark_set("nosuch=1"),
        False,
    ),
    (
        "commands",
        "benchmarks/episode.py --set vine=bogus",
        cases.episode_benchmark_set("vine=bogus"),
        False,
    ),
    ("api", "fit_weights phases outside [0, 1]", cases.api_phases_outside, False),
    ("api", "fit_weights phases all equal", cases.api_phases_equal, False),
    ("api", "generalize phases outside [0, 1]", cases.api_generalize_phases, False),
    ("api", "nearly closed path generalised", cases.api_nearly_closed, False),
    ("api", "grazing ray projected", cases.api_grazing_ray, False),
    (
        "server",
        "cross-site text/plain submit",
        server.post_case(server.DRAWN_PATH, "text/plain", "http://attacker.example", False),
        False,
    ),
    (
        "server",
        "Origin null form submit",
        server.post_case("scene=SCENE&path=1", "application/x-www-form-urlencoded", "null", False),
        False,
    ),
    (
        "server",
        "cross-site skip",
        server.post_case(
            '{"scene": "SCENE"}', "text/plain", "http://attacker.example", False, "/api/skip"
        ),
        False,
    ),
    (
        "server",
        "JSON submit without the token",
        server.post_case(server.DRAWN_PATH, "application/json", None, False),
        False,
    ),
    (
        "server",
        "rebinding: POST with Host attacker.example",
        server.post_case(
            server.DRAWN_PATH, "application/json", None, True, host="attacker.example"
        ),
        False,
    ),
    (
        "server",
        "rebinding: GET /api/state",
        server.get_case("/api/state", "attacker.example:80"),
        False,
    ),
    (
        "server",
        "rebinding: GET an image",
        server.get_case("/api/scenes/0/image.png", "attacker.example:80"),
        False,
    ),
    ("server", "symlink out of the output folder", server.symlink_case, False),
    (
        "server",
        "100,000-deep JSON",
        server.post_case("[" * 100000 + "]" * 100000, "application/json", None, True),
        False,
    ),
    (
        "server",
        "5,000-digit integer",
        server.post_case(
            '{"scene": "SCENE", "path": [[' + "9" * 5000 + ", 1], [2, 3]]}",
            "application/json",
            None,
            True,
        ),
        False,
    ),
    (
        "server",
        "drawn closed loop",
        server.post_case(
            '{"scene": "SCENE", "path": [[300, 200], [350, 150], [300, 100], [250, 150], '
            "[300, 200]]}",
            "application/json",
            None,
            True,
        ),
        False,
    ),
]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--data", type=Path, default=ROOT.parent / "shared" / "datasets" / "unveil_real"
    )
    parser.add_argument("--only", help="one area: " + ", ".join(sorted({c[0] for c in CASES})))
    parser.add_argument("--case", help="only the cases whose name holds this text")
    parser.add_argument("--json", action="store_true", help="print the records as JSON too")
    args = parser.parse_args()
    real = Path(os.environ.get("RGB2DMP_REAL_DATA", args.data))
    real = real if (real / "train").is_dir() else None

    records = []
    with tempfile.TemporaryDirectory(prefix="rgb2dmp_probe_") as tmp:
        fx = Fixtures(Path(tmp), real)
        try:
            for area, name, case, needs_real in CASES:
                if args.only and area != args.only:
                    continue
                if args.case and args.case not in name:
                    continue
                if needs_real and real is None:
                    print(f"{area:12s} {name}: skipped (no real demo set at {args.data})")
                    continue
                start = time.perf_counter()
                try:
                    outcome, line = case(fx)
                except Exception as error:  # noqa: BLE001 - a probe failure, said and counted
                    outcome, line = "traceback", f"probe: {type(error).__name__}: {error}"
                seconds = time.perf_counter() - start
                records.append({"area": area, "case": name, "outcome": outcome, "line": line})
                print(f"{area:12s} {name}: {outcome} ({seconds:.0f} s) {line}", flush=True)
        finally:
            server.close_server()
    counts = {area: Counter() for area in dict.fromkeys(r["area"] for r in records)}
    for record in records:
        counts[record["area"]][record["outcome"]] += 1
    print()
    print(f"{'area':12s} " + " ".join(f"{o:>10s}" for o in OUTCOMES))
    for area, count in counts.items():
        print(f"{area:12s} " + " ".join(f"{count[o]:10d}" for o in OUTCOMES))
    total = Counter(r["outcome"] for r in records)
    print(f"{'all':12s} " + " ".join(f"{total[o]:10d}" for o in OUTCOMES))
    if args.json:
        print(json.dumps(records, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
