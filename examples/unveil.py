"""One closed-loop stem-unveiling episode in Drake, headless, with the shipped sim policy.

The pipeline, step by step: a generated vine whose leaves hide the target stem (the scenario:
the mock-up vine's dense ivy by default); the vine's shipped Resnet-DMP
(learned/checkpoints/unveil_mockup_resnet18; on the sparse vine unveil_sim_side_net, the
Resnet-DMP with its side network) as a perception LeafSystem that looks at the camera image
once and outputs the DMP weights of an image-plane path; the unveil diagram that projects the
path onto the leaves' plane and drives the tool arm along it through differential IK; the
simulation; the visible fraction of the target stem, measured from the camera at the end
(success at >= 0.8).

Writes episode.html (the Meshcat recording; open it in a browser), before.png (the image the
network saw, its path drawn, a circle at the start) and after.png (the camera at the end) into
--out, a new or empty folder; without --out, into the next free out/unveil/NNN/ (001, 002, ...),
so a second run never overwrites the first. The last stdout line is one JSON object.

Usage: .venv/bin/python examples/unveil.py [--seed 7001] [--vine mockup|sparse]
       [--checkpoint DIR] [--out DIR]

``--vine sparse`` runs the episode on the sparse vine (`rgb2dmp.diagrams.unveil.scene`) with
its own shipped policy; ``--checkpoint`` runs another network on either.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
from pydrake.geometry import Meshcat

from rgb2dmp.diagrams.episodes.example_files import draw_path, out_folder
from rgb2dmp.diagrams.unveil.episode import MakeUnveilDiagram, RunUnveil
from rgb2dmp.diagrams.unveil.success import SUCCESS_VISIBLE_FRACTION
from rgb2dmp.diagrams.unveil.task import UnveilSpec, unveil_scenario
from rgb2dmp.diagrams.unveil.vine_config import VINES
from rgb2dmp.learned.perception import DmpPerception
from rgb2dmp.system.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
CHECKPOINTS = {
    "mockup": ROOT / "learned" / "checkpoints" / "unveil_mockup_resnet18",
    "sparse": ROOT / "learned" / "checkpoints" / "unveil_sim_side_net",
}
"""Each vine's shipped policy."""
DEFAULT_SEED = 7001
"""A scene of `seeds.TEST_SEEDS` (no policy trained or was chosen on it) that both vines'
shipped policies unveil (`rgb2dmp episodes --task unveil --vine V --policy CHECKPOINT --seeds
7001:7002`: 1.00 on both; on the mock-up 7000-7003 too)."""

SHIPPED_RATES = {
    "mockup": (
        "the shipped policy unveils MOCKUP_RATE new mock-up scenes from random viewpoints "
        "(`rgb2dmp episodes --task unveil --vine mockup --policy "
        "learned/checkpoints/unveil_mockup_resnet18 --seeds 140000:140080 --viewpoint random`, "
        "README.md)"
    ),
    "sparse": (
        "the shipped policy unveils 26 of 27 new scenes from random viewpoints (`rgb2dmp "
        "episodes --task unveil --policy learned/checkpoints/unveil_sim_side_net --seeds "
        "5000:5027 --viewpoint random`) and 781 of 844 new scenes in all (92.5 %, README.md)"
    ),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help="scene seed")
    parser.add_argument(
        "--checkpoint", type=Path, default=None, help="checkpoint folder (default: the vine's)"
    )
    parser.add_argument("--out", type=Path, default=None, help="new or empty folder")
    parser.add_argument("--vine", choices=VINES, default="mockup", help="the vine generator")
    args = parser.parse_args(argv)
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0; got {args.seed}")
    checkpoint = CHECKPOINTS[args.vine] if args.checkpoint is None else args.checkpoint
    if not checkpoint.is_dir():
        raise InputError(f"--checkpoint {checkpoint} is not a folder")
    out = out_folder(ROOT, "unveil", args.out)

    print(f"scene seed {args.seed}: leaves on spring hinges hide the target stem", flush=True)
    scenario = unveil_scenario(UnveilSpec(args.seed, vine=args.vine))
    perception = DmpPerception.FromCheckpoint(checkpoint, threads=1)
    unveil = MakeUnveilDiagram(scenario, perception, Meshcat())
    print("image -> DMP -> leaves' plane -> approach 1.6 s, follow 4 s, hold 0.5 s", flush=True)
    result = RunUnveil(unveil, record_html=out / "episode.html")

    before, after = out / "before.png", out / "after.png"
    cv2.imwrite(str(before), draw_path(result.image_before, result.path_px))
    cv2.imwrite(str(after), cv2.cvtColor(result.image_after, cv2.COLOR_RGB2BGR))
    outcome = "success" if result.success else "failure"
    print(
        f"{outcome}: visible stem fraction {result.visible_stem_fraction:.3f} (success at "
        f">= {SUCCESS_VISIBLE_FRACTION}); for comparison, {SHIPPED_RATES[args.vine]}",
        flush=True,
    )
    print(f"wrote {result.record_html}, {before}, {after}", flush=True)
    summary = {
        "success": result.success,
        "visible_stem_fraction": result.visible_stem_fraction,
        "seed": args.seed,
        "vine": args.vine,
        "checkpoint": str(checkpoint),
        "recording_html": result.record_html,
        "before_png": str(before),
        "after_png": str(after),
    }
    print(json.dumps(summary), flush=True)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except InputError as error:
        print(f"unveil.py: error: {error}", file=sys.stderr)
        sys.exit(2)
