"""Two checkpoints on the same samples: the paired difference of their path RMSE.

Reads two `rgb2dmp evaluate ... --json` outputs (the file as printed: its last non-empty line is
the JSON object), checkpoint A's and checkpoint B's on the same data with the same protocol
(augmented copies, seed), and prints per split: each one's mean RMSE, the mean of the
per-sample differences A - B [95 % percentile-bootstrap interval over the samples], the samples
where each is the lower, and the exact two-sided sign test on those counts. A sample's figure is
its mean over its copies (`evaluate`'s "samples" rows), so samples, not copies, are the
independent units. The raw figures are compared beside the protocol's.

Usage: .venv/bin/python benchmarks/compare_rmse.py --a A.txt --b B.txt [--seed S] [--json]
    [--plot PNG]   (each sample's RMSE under A against B, per split)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from rgb2dmp.system.sample_stats import bootstrap_mean_ci, exact_sign_test_p

# The settings two evaluations must share to be compared sample by sample.
_PROTOCOL_KEYS = ("augment_copies", "seed", "first_try_only")


def read_evaluation(path: str | Path) -> dict:
    """An `evaluate --json` output: its checkpoint, protocol settings and, per split, each
    sample's (protocol RMSE, raw RMSE) by name; SystemExit naming the file when it is not one."""
    path = Path(path)
    try:
        lines = [line for line in path.read_text().splitlines() if line.strip()]
        result = json.loads(lines[-1])
        protocol = {key: result[key] for key in _PROTOCOL_KEYS}
        splits = {
            split: {
                row["name"]: (float(row["rmse_px"]), float(row["raw_rmse_px"]))
                for row in entry["samples"]
            }
            for split, entry in result["splits"].items()
        }
        checkpoint, data = str(result["checkpoint"]), str(result["data"])
    except (OSError, IndexError, json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise SystemExit(
            f"evaluation: {path} is not an `rgb2dmp evaluate --json` output ({e!r})"
        ) from None
    return {"path": str(path), "checkpoint": checkpoint, "data": data, "splits": splits, **protocol}


def _paired(a: np.ndarray, b: np.ndarray, seed: int) -> dict:
    diff = a - b
    lower_a, lower_b = int(np.sum(diff < 0)), int(np.sum(diff > 0))
    return {
        "mean_a_px": float(a.mean()),
        "mean_b_px": float(b.mean()),
        "mean_difference_px": float(diff.mean()),
        "difference_ci95_px": list(bootstrap_mean_ci(diff, seed=seed)),
        "lower_a": lower_a,
        "lower_b": lower_b,
        "sign_test_p": exact_sign_test_p(lower_a, lower_b),
    }


def compare(a: dict, b: dict, seed: int = 0) -> dict:
    """Paired differences per split common to two evaluations; SystemExit if they differ in
    protocol or samples."""
    differ = {k: (a[k], b[k]) for k in _PROTOCOL_KEYS if a[k] != b[k]}
    if differ:
        raise SystemExit(f"evaluations {a['path']} and {b['path']} differ in {differ}")
    splits = [s for s in a["splits"] if s in b["splits"]]
    if not splits:
        raise SystemExit(f"evaluations {a['path']} and {b['path']} share no split")
    out = {}
    for split in splits:
        rows_a, rows_b = a["splits"][split], b["splits"][split]
        if rows_a.keys() != rows_b.keys():
            only = sorted(rows_a.keys() ^ rows_b.keys())
            raise SystemExit(
                f"split {split!r}: the evaluations hold other samples ({len(only)} not in both, "
                f"e.g. {only[:3]})"
            )
        if len(rows_a) < 2:
            raise SystemExit(f"split {split!r}: one sample; nothing to resample")
        names = sorted(rows_a)
        entry = {"n_samples": len(names)}
        for column, label in enumerate(("protocol", "raw")):
            va = np.array([rows_a[name][column] for name in names])
            vb = np.array([rows_b[name][column] for name in names])
            entry[label] = _paired(va, vb, seed)
        out[split] = entry
    return out


def plot(a: dict, b: dict, splits: dict, path: str | Path) -> None:
    """PNG: per split, each sample's protocol RMSE under A (x) against B (y), px; points above
    the diagonal are samples where A is lower."""
    fig = Figure(figsize=(4.2 * len(splits), 4.2))
    axes = fig.subplots(1, len(splits), squeeze=False)
    for ax, (split, entry) in zip(axes[0], splits.items(), strict=True):
        names = sorted(a["splits"][split])
        xa = [a["splits"][split][n][0] for n in names]
        yb = [b["splits"][split][n][0] for n in names]
        top = 1.05 * max(max(xa), max(yb))
        ax.plot([0, top], [0, top], color="0.6", lw=1)
        ax.scatter(xa, yb, s=18)
        p = entry["protocol"]
        low, high = p["difference_ci95_px"]
        ax.set(xlim=(0, top), ylim=(0, top), aspect="equal", xlabel="A: RMSE [px]")
        ax.set(ylabel="B: RMSE [px]")
        ax.set_title(
            f"{split}: A - B {p['mean_difference_px']:+.2f} px [{low:+.2f}, {high:+.2f}]",
            fontsize=9,
        )
    protocol = f"{a['augment_copies']} augmented copies" if a["augment_copies"] else "raw"
    fig.suptitle(f"A: {a['checkpoint']}\nB: {b['checkpoint']}\n({protocol})", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--a", required=True, help="checkpoint A's `evaluate --json` output")
    parser.add_argument("--b", required=True, help="checkpoint B's, same data and protocol")
    parser.add_argument("--seed", type=int, default=0, help="seed of the bootstrap")
    parser.add_argument("--json", action="store_true", help="last stdout line: a JSON object")
    parser.add_argument("--plot", default=None, help="PNG of the samples, A against B")
    args = parser.parse_args(argv)
    a, b = read_evaluation(args.a), read_evaluation(args.b)
    splits = compare(a, b, args.seed)
    if args.plot:
        plot(a, b, splits, args.plot)
    protocol = f"{a['augment_copies']} augmented copies" if a["augment_copies"] else "raw"
    print(f"A: {a['checkpoint']}\nB: {b['checkpoint']}\nprotocol: {protocol}, seed {a['seed']}")
    if a["data"] != b["data"]:
        print(f"note: the data folders are named differently: A {a['data']}, B {b['data']}")
    for split, entry in splits.items():
        for label in ("protocol", "raw"):
            p = entry[label]
            low, high = p["difference_ci95_px"]
            print(
                f"{split} ({label}, {entry['n_samples']} samples): A {p['mean_a_px']:.2f} px, "
                f"B {p['mean_b_px']:.2f} px; A - B {p['mean_difference_px']:+.2f} px "
                f"[{low:+.2f}, {high:+.2f}]; lower: A {p['lower_a']}, B {p['lower_b']}, "
                f"sign test p = {p['sign_test_p']:.3g}"
            )
    if args.json:
        print(json.dumps({"a": a["checkpoint"], "b": b["checkpoint"], "splits": splits}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
