"""Check that every configuration of a problem file stands, in DART and/or pymunk.

Exit status 0 if all are stable, 1 if any is unstable or its simulation failed (the failure is
reported in that configuration's entry; the other configurations are still checked). Checks stop
as soon as the verdict is certain, so an unstable configuration's energy is the sum up to that
point, just past the 0.1 J threshold, not the full second's.
"""

from __future__ import annotations

import argparse
import json

from cogmodel.commands import add_problems_option
from cogmodel.fileio import OutputFolder, atomic_write, display_path
from cogmodel.physics import ENERGY_FLOOR, ENGINES, Engine, check_stability
from cogmodel.scene import Scene, load_problems

STABILITY_MD = "stability.md"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_problems_option(parser)
    parser.add_argument(
        "--engine",
        choices=(*ENGINES, "both"),
        default="both",
        help="physics engine (default: both)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument(
        "--out",
        metavar="DIR",
        help="also write the table as DIR/stability.md (the main job writes reports/)",
    )


def check_entry(scene: Scene, engines: tuple[Engine, ...]) -> dict:
    """One configuration's verdicts: {"id", engine: {"stable", "energy"} or {"error"}}."""
    entry: dict = {"id": scene.id}
    for engine in engines:
        try:
            result = check_stability(scene, engine=engine)
        except Exception as exc:  # a physics failure is data for this entry, not a crash
            entry[engine.name] = {"error": f"{type(exc).__name__}: {exc}"}
        else:
            entry[engine.name] = {"stable": result.stable, "energy": result.energy}
    return entry


def verdict_text(v: dict) -> str:
    """One engine's verdict for a table cell."""
    if "error" in v:
        return f"ERROR {v['error']}"
    energy = "< 1e-6 J" if v["energy"] < ENERGY_FLOOR else f"{v['energy']:.2e} J"
    return f"{'stable' if v['stable'] else 'UNSTABLE'} {energy}"


def markdown(entries: list[dict], engines: tuple[str, ...], source: str) -> str:
    """The stability table as a markdown page."""
    lines = [
        "# Stability of every configuration",
        "",
        f"Problem file `{source}`. The statistic is the blocks' kinetic energy summed at 1 kHz",
        "from 0.1 s to 1 s of simulation (J); a configuration is stable below 0.1 J",
        "(see `cogmodel/physics/__init__.py`). Checks stop once the verdict is certain.",
        "Readings below 1e-6 J (resting scenes: solver noise) are printed as < 1e-6 J.",
        "",
        "| configuration | " + " | ".join(engines) + " |",
        "|---|" + "---|" * len(engines),
    ]
    for entry in entries:
        cells = [verdict_text(entry[e]) for e in engines]
        lines.append(f"| {entry['id']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    problems = load_problems(args.problems)
    out = OutputFolder(args.out, "stability") if args.out else None
    if out:
        out.check([STABILITY_MD])
    names = tuple(ENGINES) if args.engine == "both" else (args.engine,)
    entries = [
        check_entry(scene, tuple(ENGINES[n] for n in names)) for scene in problems.configurations
    ]
    if args.json:
        print(json.dumps(entries, indent=2))
    else:
        for entry in entries:
            cells = [f"{e}: {verdict_text(entry[e]):<18}" for e in names]
            print(f"configuration {entry['id']!s:>4}  " + "  ".join(cells))
    if out:
        with out.replace() as staging:
            atomic_write(
                staging / STABILITY_MD, markdown(entries, names, display_path(args.problems))
            )
        print(f"wrote {display_path(out.path / STABILITY_MD)}")
    ok = all(entry[e].get("stable", False) for entry in entries for e in names)
    return 0 if ok else 1
