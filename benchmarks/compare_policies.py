"""Two policies on the same scenes: paired success counts and an exact McNemar test.

Reads pairs of records that `rgb2dmp episodes ... --out DIR` wrote (DIR/episodes.json), policy A's
and policy B's on the same seeds and scene settings (`_SCENE_KEYS`), and prints per pair and
pooled: the
scenes, each policy's successes, the scenes only A unveils and only B unveils, and the exact
two-sided McNemar p-value on those discordant scenes (the chance of a split at least this uneven
if both policies were equally good on these scenes). Episodes are deterministic, so a record
stands for its scene.

Usage: .venv/bin/python benchmarks/compare_policies.py --a A1/episodes.json A2/episodes.json
    --b B1/episodes.json B2/episodes.json [--json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rgb2dmp.system.sample_stats import exact_sign_test_p

# The run settings two records must share to be compared scene by scene, and the value of those
# that records written before them lack.
_SCENE_KEYS = ("task", "viewpoint", "background", "vine", "background_images", "clutter", "shapes")
_SCENE_KEY_DEFAULTS = {"vine": "sparse", "clutter": "sparse", "shapes": "seen"}


def read_run(path: str | Path) -> dict:
    """An episodes.json as a dict; SystemExit naming the file when it is not one."""
    path = Path(path)
    try:
        run = json.loads(path.read_text())
        successes = {int(e["seed"]): bool(e["success"]) for e in run["episodes"]}
        settings = {key: run.get(key, _SCENE_KEY_DEFAULTS.get(key)) for key in _SCENE_KEYS}
        # The settings the record names, in words ("grasp task, dense clutter, unseen shapes").
        label = ", ".join(
            f"{run[key]} {key.replace('_', ' ')}" for key in _SCENE_KEYS if run.get(key) is not None
        )
        policy = run["policy"]
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise SystemExit(f"records: {path} is not an episodes.json ({e!r})") from None
    return {
        "path": str(path),
        "policy": policy,
        "settings": settings,
        "label": label,
        "successes": successes,
    }


def compare(a: dict, b: dict) -> dict:
    """Paired counts of two runs (`read_run`) on the same scenes; SystemExit if they differ."""
    if a["settings"] != b["settings"]:
        diff = {
            k: (a["settings"][k], b["settings"][k])
            for k in _SCENE_KEYS
            if a["settings"][k] != b["settings"][k]
        }
        raise SystemExit(f"records: {a['path']} and {b['path']} differ in {diff}")
    if a["successes"].keys() != b["successes"].keys():
        only = sorted(a["successes"].keys() ^ b["successes"].keys())
        raise SystemExit(
            f"records: {a['path']} and {b['path']} hold other seeds ({len(only)} not in both, "
            f"e.g. {only[:5]})"
        )
    sa, sb = a["successes"], b["successes"]
    only_a = sorted(s for s in sa if sa[s] and not sb[s])
    only_b = sorted(s for s in sa if sb[s] and not sa[s])
    return {
        "a": a["path"],
        "b": b["path"],
        "settings": a["settings"],
        "label": a["label"],
        "n": len(sa),
        "successes_a": sum(sa.values()),
        "successes_b": sum(sb.values()),
        "only_a": len(only_a),
        "only_b": len(only_b),
        "only_a_seeds": only_a,
        "only_b_seeds": only_b,
        "p_value": exact_sign_test_p(len(only_a), len(only_b)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--a", nargs="+", required=True, help="policy A's episodes.json files")
    parser.add_argument("--b", nargs="+", required=True, help="policy B's, in the same order")
    parser.add_argument("--json", action="store_true", help="last stdout line: a JSON object")
    args = parser.parse_args(argv)
    if len(args.a) != len(args.b):
        raise SystemExit(f"--a names {len(args.a)} files and --b {len(args.b)}: give pairs")
    runs_a, runs_b = [read_run(a) for a in args.a], [read_run(b) for b in args.b]
    pairs = [compare(a, b) for a, b in zip(runs_a, runs_b, strict=True)]
    policy_a, policy_b = runs_a[0]["policy"], runs_b[0]["policy"]
    print(f"A: {policy_a}\nB: {policy_b}")
    for p in pairs:
        print(
            f"{p['label']} ({p['a']}): {p['n']} scenes, A {p['successes_a']}, "
            f"B {p['successes_b']}; only A "
            f"{p['only_a']}, only B {p['only_b']}; McNemar p = {p['p_value']:.3f}"
        )
    pooled = {
        key: sum(p[key] for p in pairs)
        for key in ("n", "successes_a", "successes_b", "only_a", "only_b")
    }
    pooled["p_value"] = exact_sign_test_p(pooled["only_a"], pooled["only_b"])
    print(
        f"all: {pooled['n']} scenes, A {pooled['successes_a']}, B {pooled['successes_b']}; only A "
        f"{pooled['only_a']}, only B {pooled['only_b']}; McNemar p = {pooled['p_value']:.4f}"
    )
    if args.json:
        print(json.dumps({"policy_a": policy_a, "policy_b": policy_b, "pairs": pairs, **pooled}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
