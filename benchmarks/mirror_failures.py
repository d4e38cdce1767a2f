"""Would the other side have unveiled the stem? The failed episodes of a run, mirrored.

Reads the records that `rgb2dmp episodes ... --out DIR` wrote (DIR/episodes.json) and runs
each failed episode again, on the same scene, viewpoint and background, with the policy's
recorded path mirrored about its start's image column (`rgb2dmp.system.dmp.mirror_about_start`,
the sweep to the other side; executed as fixed weights, the policy is not asked again). Prints
one line per episode and the count: how much of a policy's failure rate is the choice of side.

Usage: .venv/bin/python benchmarks/mirror_failures.py out/table_random/episodes.json [--json]

About 10 s per episode on this machine.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import rgb2dmp.learned  # noqa: F401  (torch before VTK renders; DEVELOPERS.md)
from rgb2dmp.diagrams.episodes import BuildAtViewpoint, EpisodeSpec
from rgb2dmp.diagrams.policies import FixedWeightsPolicy
from rgb2dmp.diagrams.unveil import MakeUnveilDiagram, RunUnveil
from rgb2dmp.system.dmp import mirror_about_start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("records", help="episodes.json written by `rgb2dmp episodes --out`")
    parser.add_argument("--json", action="store_true", help="last stdout line: a JSON object")
    args = parser.parse_args(argv)
    path = Path(args.records)
    try:
        run = json.loads(path.read_text())
        episodes, viewpoint, background = run["episodes"], run["viewpoint"], run["background"]
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as e:
        raise SystemExit(f"records: {path} is not an episodes.json ({e!r})") from None
    if run.get("clear_view") or list(run.get("path_scale", [1, 1])) != [1, 1]:
        raise SystemExit("records: a run with --clear-view or --path-scale is not supported")
    failed = [e for e in episodes if not e["success"]]
    print(f"{path}: policy {run['policy']}, {len(failed)} of {len(episodes)} episodes failed")
    rows = []
    for e in failed:
        spec = EpisodeSpec(int(e["seed"]), viewpoint=viewpoint, background=background)
        weights = mirror_about_start(np.asarray(e["weights"], dtype=float), [0])
        unveil, _ = BuildAtViewpoint(
            spec, lambda scenario, w=weights: MakeUnveilDiagram(scenario, FixedWeightsPolicy(w))
        )
        result = RunUnveil(unveil)
        rows.append(
            {
                "seed": spec.seed,
                "fraction": float(e["visible_stem_fraction"]),
                "mirrored_fraction": float(result.visible_stem_fraction),
                "mirrored_success": bool(result.success),
            }
        )
        print(
            f"seed {spec.seed}: visible stem fraction {e['visible_stem_fraction']:.3f}, "
            f"mirrored {result.visible_stem_fraction:.3f} "
            f"({'success' if result.success else 'failure'})",
            flush=True,
        )
    fixed = sum(r["mirrored_success"] for r in rows)
    print(f"mirrored paths unveil {fixed} of the {len(rows)} failed episodes")
    if args.json:
        print(json.dumps({"records": str(path), "failed": len(rows), "fixed": fixed, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
