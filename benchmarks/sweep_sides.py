"""Which side should the demonstrator's first sweep go to? Both sides on the same scenes.

For each sample of a demo dataset (its scene seed and the viewpoint it was collected from, white
background), runs the demonstrator's nominal sweep to the tool arm's side and to the other side
and prints, by the camera's lateral angle about the target stem (`CameraSideAngle`, > 0: the
camera looks from the tool arm's side), the success rate of each side; then the first sweep of
`PreferredSide` by rule "camera" (the other side beyond CAMERA_SIDE_MARGIN) against the tool
arm's side alone and the best of both. This is the measurement behind CAMERA_SIDE_MARGIN
(data/unveil_sim_random: 0.92 vs 0.84 vs 0.98 on its 500 scenes).

With --ground-truth-rules it also asks whether the scene's ground truth predicts the side that
works better than the rule: logistic rules on the camera's lateral angle, the occluding leaves'
mean hinge offset from the stem, their lean, how many hinge on each side of it and the balance
of the other leaves hinged near it (`NeighbourHingeBalance`; all along the image-right axis),
fitted on the scenes where only one side works and counted, by 5-fold cross validation over the
scenes, as the scenes whose chosen side unveils; and the scenes the rule "neighbours" unveils
(towards that balance, else the rule "camera"; data/unveil_sim_mixed: 446 of 480 against 432).

Usage: .venv/bin/python benchmarks/sweep_sides.py --data data/unveil_sim_random
       [--limit N] [--workers 2] [--out out/sweep_sides.jsonl] [--ground-truth-rules] [--json]

Resumable: every scene is appended to --out as one JSON line and skipped when run again.
About 2.5 s per episode per worker on this machine (two per scene).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
from pathlib import Path

import numpy as np

BINS_RAD = (-1.6, -0.1, -0.05, 0.0, 0.05, 0.1, 1.6)
"""Edges of the camera-angle bins of the table (rad)."""


def _RunScene(meta: dict) -> dict:
    """Both nominal sweeps in one sample's scene (one diagram, two episodes)."""
    from rgb2dmp.diagrams.demonstrator import (
        N_KERNELS,
        CameraPose,
        CameraSideAngle,
        FirstSide,
        NominalSweep,
        SweepWeights,
        ToolArmSide,
    )
    from rgb2dmp.diagrams.episodes import EpisodeScenario, EpisodeSpec
    from rgb2dmp.diagrams.policies import FixedWeightsPolicy
    from rgb2dmp.diagrams.unveil import MakeUnveilDiagram, RunUnveil

    viewpoint = {k: meta["viewpoint"][k] for k in ("distance", "yaw_deg", "pitch_deg")}
    scenario = EpisodeScenario(EpisodeSpec(int(meta["scene_seed"]), "random"), viewpoint)
    policy = FixedWeightsPolicy(np.zeros((2, N_KERNELS)))
    unveil = MakeUnveilDiagram(scenario, policy)
    info = unveil.station.info
    tool_base_W = info.scenario.tool_arm.X_WB.GetDeterministicValue().translation()
    X_WC = CameraPose(unveil)
    tool_side = ToolArmSide(info.scene, X_WC, tool_base_W)
    record = {
        "scene_seed": int(meta["scene_seed"]),
        "camera_side_angle": CameraSideAngle(info.scene, X_WC),
        "tool_side": tool_side,
        "rule_side": FirstSide(unveil, "camera", X_WC),
    }
    for name, side in (("tool", tool_side), ("other", -tool_side)):
        weights, _ = SweepWeights(unveil, NominalSweep(side), X_WC)
        result = RunUnveil(
            unveil,
            configure=lambda root, w=weights: policy.SetWeights(
                policy.GetMyMutableContextFromRoot(root), w
            ),
        )
        record[name] = float(result.visible_stem_fraction)
    return record


GROUND_TRUTH_FEATURES = (
    "camera_angle",
    "hinge_offset",
    "lean",
    "hinges_left",
    "hinges_right",
    "neighbour_balance",
)
"""Per scene, along the image-right axis: rad, m, m (summed over the occluding leaves), counts
(the last: right minus left)."""
RULE_FEATURE_SETS = (
    ("camera_angle",),
    ("camera_angle", "hinge_offset"),
    ("camera_angle", "hinge_offset", "lean"),
    ("camera_angle", "hinges_left", "hinges_right"),
    ("camera_angle", "neighbour_balance"),
    GROUND_TRUTH_FEATURES,
)


def GroundTruthFeatures(meta: dict) -> dict:
    """`GROUND_TRUTH_FEATURES` of one sample's scene (its seed) seen from its camera."""
    from pydrake.math import RigidTransform

    from rgb2dmp.diagrams.demonstrator import (
        CameraSideAngle,
        NeighbourHingeBalance,
        OccluderHinge,
        OccluderLean,
    )
    from rgb2dmp.diagrams.vine_scene import MakeVineScene
    from rgb2dmp.system.viewpoint import plane_axes

    scene = MakeVineScene(int(meta["scene_seed"]))
    X_WC = RigidTransform(np.asarray(meta["camera"]["X_WC"], dtype=float))
    a, _ = plane_axes(X_WC, scene.task_plane_normal_W)
    bottom = np.asarray(scene.target.bottom_W, dtype=float)
    occluders = scene.OccludingLeaves()
    left = sum(float((leaf.hinge_W - bottom) @ a) < 0 for leaf in occluders)
    return {
        "camera_angle": CameraSideAngle(scene, X_WC),
        "hinge_offset": float((OccluderHinge(scene) - bottom) @ a),
        "lean": OccluderLean(scene, a),
        "hinges_left": float(left),
        "hinges_right": float(len(occluders) - left),
        "neighbour_balance": float(NeighbourHingeBalance(scene, X_WC)),
    }


def _FitLogistic(x: np.ndarray, y: np.ndarray, ridge: float = 1e-3, steps: int = 50):
    """Weights (with a bias last) of a ridge logistic regression, y in {0, 1}; Newton steps."""
    x = np.hstack([x, np.ones((len(x), 1))])
    w = np.zeros(x.shape[1])
    for _ in range(steps):
        p = 1.0 / (1.0 + np.exp(-x @ w))
        hessian = (x * (p * (1 - p))[:, None]).T @ x + ridge * np.eye(len(w))
        w -= np.linalg.solve(hessian, x.T @ (p - y) + ridge * w)
    return w


def SideRules(records: list[dict], features: list[dict], threshold: float, folds: int = 5):
    """Scenes whose side chosen by each logistic rule unveils (5-fold cross validation)."""
    works = {
        side: np.array(
            [r["tool" if side == r["tool_side"] else "other"] >= threshold for r in records]
        )
        for side in (1, -1)
    }
    one_sided = works[1] != works[-1]
    order = np.random.default_rng(0).permutation(len(records))
    result = {}
    for names in RULE_FEATURE_SETS:
        x = np.array([[f[n] for n in names] for f in features])
        x = (x - x.mean(0)) / np.where(x.std(0) > 0, x.std(0), 1.0)
        right = np.zeros(len(records), dtype=bool)
        for test in np.array_split(order, folds):
            train = np.setdiff1d(np.flatnonzero(one_sided), test)
            w = _FitLogistic(x[train], works[1][train].astype(float))
            right[test] = x[test] @ w[:-1] + w[-1] > 0
        result["+".join(names)] = int(np.where(right, works[1], works[-1]).sum())
    return result


def NeighboursRule(records: list[dict], features: list[dict], threshold: float) -> int:
    """Scenes whose side by the rule "neighbours" unveils: towards the other leaves' hinges
    near the stem (`neighbour_balance`), the recorded rule "camera" side where it is 0."""
    from rgb2dmp.diagrams.demonstrator import NeighboursSide

    n = 0
    for r, f in zip(records, features, strict=True):
        side = NeighboursSide(f["neighbour_balance"], r["rule_side"])
        n += r["tool" if side == r["tool_side"] else "other"] >= threshold
    return n


def _Rate(values) -> str:
    values = list(values)
    return f"{np.mean(values):.3f}" if values else "  -  "


def Summary(records: list[dict], threshold: float) -> dict:
    """Success rates of the tool arm's side, the other side, the rule and the best of both."""
    ok = {k: np.array([r[k] >= threshold for r in records]) for k in ("tool", "other")}
    rule = np.array(
        [r["tool" if r["rule_side"] == r["tool_side"] else "other"] >= threshold for r in records]
    )
    angle = np.array([r["camera_side_angle"] * r["tool_side"] for r in records])
    bins = []
    for lo, hi in zip(BINS_RAD[:-1], BINS_RAD[1:], strict=True):
        m = (angle >= lo) & (angle < hi)
        bins.append(
            {
                "from_rad": lo,
                "to_rad": hi,
                "n": int(m.sum()),
                "tool": float(ok["tool"][m].mean()) if m.any() else None,
                "other": float(ok["other"][m].mean()) if m.any() else None,
            }
        )
    return {
        "n": len(records),
        "tool_side": float(ok["tool"].mean()),
        "other_side": float(ok["other"].mean()),
        "rule": float(rule.mean()),
        "best_of_both": float((ok["tool"] | ok["other"]).mean()),
        "bins": bins,
    }


def main(argv: list[str] | None = None) -> int:
    from tqdm import tqdm

    from rgb2dmp.diagrams.success import SUCCESS_VISIBLE_FRACTION
    from rgb2dmp.learned.dataset import list_samples, load_sample

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", required=True, type=Path, help="demo dataset folder")
    parser.add_argument("--limit", type=int, default=None, help="first N samples only")
    parser.add_argument("--workers", type=int, default=2, help="processes")
    parser.add_argument("--out", type=Path, default=Path("out/sweep_sides.jsonl"))
    parser.add_argument(
        "--ground-truth-rules", action="store_true", help="side rules on the scenes' geometry"
    )
    parser.add_argument("--json", action="store_true", help="last stdout line: a JSON object")
    args = parser.parse_args(argv)
    if args.workers < 1 or (args.limit is not None and args.limit < 1):
        raise ValueError("--workers and --limit must be >= 1")
    metas = [
        load_sample(d).meta
        for split in ("train", "dev", "test")
        for d in list_samples(args.data, split)
    ]
    if not metas:
        raise ValueError(f"--data {args.data} holds no samples")
    metas = metas[: args.limit]
    done = {}
    if args.out.is_file():
        for line in args.out.read_text(encoding="utf-8").splitlines():
            if line.strip():
                record = json.loads(line)
                done[record["scene_seed"]] = record
    todo = [m for m in metas if int(m["scene_seed"]) not in done]
    print(
        f"{len(metas)} scenes of {args.data}: {len(metas) - len(todo)} in {args.out}, "
        f"{len(todo)} to run with {args.workers} worker(s)",
        flush=True,
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    with (
        args.out.open("a", encoding="utf-8") as out,
        multiprocessing.get_context("spawn").Pool(args.workers, maxtasksperchild=10) as pool,
    ):
        for record in tqdm(
            pool.imap_unordered(_RunScene, todo), total=len(todo), unit="scene", file=sys.stderr
        ):
            out.write(json.dumps(record) + "\n")
            out.flush()
            done[record["scene_seed"]] = record
    records = [done[int(m["scene_seed"])] for m in metas]
    summary = Summary(records, SUCCESS_VISIBLE_FRACTION)
    print("camera angle (rad; > 0: from the tool arm's side)     n  tool side  other side")
    for b in summary["bins"]:
        tool, other = ([b[k]] if b["n"] else [] for k in ("tool", "other"))
        print(
            f"  [{b['from_rad']:+.2f}, {b['to_rad']:+.2f}) {b['n']:>35}      {_Rate(tool)}"
            f"       {_Rate(other)}"
        )
    print(
        f"first sweep over {summary['n']} scenes: tool arm's side {summary['tool_side']:.3f}, "
        f"other side {summary['other_side']:.3f}, PreferredSide {summary['rule']:.3f}, "
        f"best of both {summary['best_of_both']:.3f}"
    )
    if args.ground_truth_rules:
        features = [GroundTruthFeatures(m) for m in metas]
        summary["ground_truth_rules"] = SideRules(records, features, SUCCESS_VISIBLE_FRACTION)
        summary["rule_neighbours"] = NeighboursRule(records, features, SUCCESS_VISIBLE_FRACTION)
        print(f"side rules on the ground truth (5-fold cross validation), of {len(records)}:")
        for name, n in summary["ground_truth_rules"].items():
            print(f"  {name:<62} {n}")
        print(f'  rule "neighbours" (no fit) {summary["rule_neighbours"]:>46}')
    if args.json:
        print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
