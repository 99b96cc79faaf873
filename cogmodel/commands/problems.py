"""List the problem set: configurations with poses and derived relations, and problems."""

from __future__ import annotations

import argparse
import json

from cogmodel.commands import add_problems_option
from cogmodel.scene import ProblemSet, Scene, load_problems, relations


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_problems_option(parser)
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def scene_json(scene: Scene) -> dict:
    """A configuration as plain JSON: blocks with size, mass, pose and derived relations."""
    rel = relations(scene)
    return {
        "id": scene.id,
        "blocks": [
            {
                "name": b.name,
                "colour": b.colour,
                "size": list(b.size),
                "mass": b.mass,
                "pose": {"x": b.pose.x, "z": b.pose.z, "angle": b.pose.angle},
                "orientation": rel.orientation(b.name),
                "rests_on": list(rel.rests_on(b.name)),
            }
            for b in scene.blocks
        ],
    }


def problem_set_json(ps: ProblemSet) -> dict:
    return {
        "configurations": [scene_json(c) for c in ps.configurations],
        "problems": [
            {"id": p.id, "initial": p.initial.id, "target": p.target.id} for p in ps.problems
        ],
    }


def run(args: argparse.Namespace) -> int:
    ps = load_problems(args.problems)
    if args.json:
        print(json.dumps(problem_set_json(ps), indent=2))
        return 0
    for c in ps.configurations:
        rel = relations(c)
        parts = [
            f"{b.name}:{rel.orientation(b.name)}/{'+'.join(rel.rests_on(b.name))}" for b in c.blocks
        ]
        print(f"configuration {c.id!s:>4}  " + "  ".join(parts))
    for p in ps.problems:
        print(f"problem {p.id:>3}: {p.initial.id} -> {p.target.id}")
    return 0
