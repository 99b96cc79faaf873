"""Check that every configuration of a problem file stands, in DART and/or pymunk.

Exit status 0 if all are stable, 1 if any is unstable or its simulation failed (the failure is
reported in that configuration's entry; the other configurations are still checked). Checks stop
as soon as the verdict is certain, so an unstable configuration's energy is the sum up to that
point, just past the 0.1 J threshold, not the full second's.
"""

from __future__ import annotations

import argparse
import json

from cogmodel.physics import ENGINES, check_stability
from cogmodel.scene import DEFAULT_PROBLEMS, Scene, load_problems


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--problems",
        default=str(DEFAULT_PROBLEMS),
        metavar="PATH",
        help="problem file (default: the paper's set, problems/paper.toml)",
    )
    parser.add_argument(
        "--engine",
        choices=(*ENGINES, "both"),
        default="both",
        help="physics engine (default: both)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def check_entry(scene: Scene, engines: tuple[str, ...]) -> dict:
    """One configuration's verdicts: {"id", engine: {"stable", "energy"} or {"error"}}."""
    entry: dict = {"id": scene.id}
    for engine in engines:
        try:
            result = check_stability(scene, engine=engine)
        except Exception as exc:  # a physics failure is data for this entry, not a crash
            entry[engine] = {"error": f"{type(exc).__name__}: {exc}"}
        else:
            entry[engine] = {"stable": result.stable, "energy": result.energy}
    return entry


def run(args: argparse.Namespace) -> int:
    problems = load_problems(args.problems)
    engines = ENGINES if args.engine == "both" else (args.engine,)
    entries = [check_entry(scene, engines) for scene in problems.configurations]
    if args.json:
        print(json.dumps(entries, indent=2))
    else:
        for entry in entries:
            cells = []
            for engine in engines:
                v = entry[engine]
                verdict = (
                    f"ERROR {v['error']}"
                    if "error" in v
                    else f"{'stable' if v['stable'] else 'UNSTABLE'} {v['energy']:.2e} J"
                )
                cells.append(f"{engine}: {verdict:<18}")
            print(f"configuration {entry['id']!s:>4}  " + "  ".join(cells))
    ok = all(entry[e].get("stable", False) for entry in entries for e in engines)
    return 0 if ok else 1
