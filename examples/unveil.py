"""One closed-loop stem-unveiling episode in Drake, headless, with the shipped sim checkpoint.

The camera arm holds the wrist camera 0.68 m in front of a generated vine; the Resnet-DMP
trained on simulated demonstrations (learned/checkpoints/unveil_sim_resnet18) looks at the
camera image once and predicts the DMP weights of an image-plane path to each side, and its
side network (learned/checkpoints/unveil_sim_side_net) picks the side from where the
other leaves hinge beside the stem; the path is projected
onto the leaves' plane (Algorithm 1), the tool arm approaches its start and follows the DMP for
T_f = 4 s through differential IK, and the visible fraction of the target stem is measured from
the camera at the end.

Writes (under --out, default out/unveil/):
    episode.html  the Meshcat recording of the episode (open it in a browser),
    before.png    the image the network saw, with its predicted path drawn (start: circle),
    after.png     the camera image at the end.
The last stdout line is one JSON object: success, visible_stem_fraction, the paths written.

Usage: .venv/bin/python examples/unveil.py [--seed 7000] [--policy CKPT_DIR|demonstrator]
       [--out out/unveil]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from pydrake.geometry import Meshcat

from rgb2dmp.diagrams.episodes import EpisodeRunner, EpisodeSpec
from rgb2dmp.diagrams.success import SUCCESS_VISIBLE_FRACTION

ROOT = Path(__file__).resolve().parents[1]
CHECKPOINT = ROOT / "learned" / "checkpoints" / "unveil_sim_side_net"
DEFAULT_SEED = 7000
"""A scene outside the sim demos' seeds (see rgb2dmp.diagrams.episodes)."""


def DrawPath(rgb: np.ndarray, path_px: np.ndarray) -> np.ndarray:
    """A copy of `rgb` with the path (pixels, shape (N, 2)) drawn; a circle marks its start."""
    image = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    points = np.round(path_px).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(image, [points], False, (0, 0, 255), 2, cv2.LINE_AA)
    cv2.circle(image, tuple(int(v) for v in points[0, 0]), 6, (0, 0, 255), 2, cv2.LINE_AA)
    return image


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help="scene seed")
    parser.add_argument(
        "--policy", default=str(CHECKPOINT), help="checkpoint folder or 'demonstrator'"
    )
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "unveil")
    args = parser.parse_args(argv)
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0; got {args.seed}")

    start = time.perf_counter()
    print(f"policy: {args.policy}", flush=True)
    runner = EpisodeRunner(args.policy, threads=1)
    print(
        f"scene seed {args.seed}: a vine with spring-hinged leaves over the target stem; the "
        "camera 0.68 m away, image plane parallel to the vine",
        flush=True,
    )
    print(
        "running: capture the image -> predict the DMP -> project it onto the leaves' plane -> "
        "approach (1.6 s) -> follow the DMP (4 s) -> hold (0.5 s) -> measure the stem",
        flush=True,
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    html = out / "episode.html"
    record, result = runner.Run(EpisodeSpec(args.seed), meshcat=Meshcat(), record_html=html)
    before, after = out / "before.png", out / "after.png"
    cv2.imwrite(str(before), DrawPath(result.image_before, result.path_px))
    cv2.imwrite(str(after), cv2.cvtColor(result.image_after, cv2.COLOR_RGB2BGR))
    timing = record["timing"]
    print(
        f"path from ({result.path_px[0, 0]:.0f}, {result.path_px[0, 1]:.0f}) px to "
        f"({result.path_px[-1, 0]:.0f}, {result.path_px[-1, 1]:.0f}) px; episode "
        f"{timing['simulated']:.1f} s simulated in {timing['total']:.1f} s (build "
        f"{timing['build']:.1f}, perception {timing['perception'] * 1e3:.0f} ms, simulation "
        f"{timing['simulation']:.1f}, rendering {timing['rendering']:.1f})",
        flush=True,
    )
    print(
        f"{'success' if record['success'] else 'failure'}: visible stem fraction "
        f"{record['visible_stem_fraction']:.3f} (success at >= {SUCCESS_VISIBLE_FRACTION}; "
        f"{record['visible_pixels']} of {record['unoccluded_pixels']} stem pixels)",
        flush=True,
    )
    print(f"wrote {html}, {before}, {after} ({time.perf_counter() - start:.1f} s)", flush=True)
    summary = {
        "success": record["success"],
        "visible_stem_fraction": record["visible_stem_fraction"],
        "seed": args.seed,
        "policy": str(args.policy),
        "recording_html": str(html),
        "before_png": str(before),
        "after_png": str(after),
    }
    print(json.dumps(summary), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
