"""Execute a plan of a problem on the two-arm robot: feasibility, effort, work, keyframe drawing.

Exit status 0 if the plan is feasible, 1 if it is not (the reason is printed), 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cogmodel.commands import add_problems_option
from cogmodel.errors import CogmodelError
from cogmodel.fileio import check_writable_folder
from cogmodel.geometry import execute
from cogmodel.scene import load_problems
from cogmodel.symbolic.plan import Plan
from cogmodel.symbolic.search import solve

PLAN_CHOICES = ("min-one-hand", "min-two-hand")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("problem", type=int, help="problem id")
    parser.add_argument(
        "--plan",
        default="min-one-hand",
        metavar="ID",
        help="index into the problem's sorted solution set, or min-one-hand / min-two-hand "
        "(the shortest one- or two-hand plan; default min-one-hand)",
    )
    parser.add_argument(
        "--set",
        dest="plan_set",
        choices=("efficient", "all"),
        default="efficient",
        help="plan set to choose from (default: efficient)",
    )
    add_problems_option(parser)
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--png", metavar="PATH", help="draw the plan's keyframes to a PNG")


def choose_plan(plans: tuple[Plan, ...], which: str, problem: int) -> Plan:
    """A plan by index or by the min-one-hand / min-two-hand rule (errors name the option)."""
    if which in PLAN_CHOICES:
        one = which == "min-one-hand"
        pool = [p for p in plans if p.one_hand == one]
        if not pool:
            kind = "one-hand" if one else "two-hand"
            raise CogmodelError(f"--plan: problem {problem} has no {kind} plan")
        return min(pool, key=lambda p: (p.makespan, len(p.steps)))
    try:
        index = int(which)
    except ValueError:
        raise CogmodelError(
            f"--plan: expected an index or one of {', '.join(PLAN_CHOICES)}, got {which!r}"
        ) from None
    if not 0 <= index < len(plans):
        raise CogmodelError(f"--plan: problem {problem} has plans 0..{len(plans) - 1}")
    return plans[index]


def run(args: argparse.Namespace) -> int:
    problems = load_problems(args.problems)
    try:
        problem = problems.problem(args.problem)
    except KeyError:
        raise CogmodelError(f"{args.problems}: problems: no problem {args.problem}") from None
    if args.png:
        check_writable_folder(Path(args.png).parent, "--png")
    solutions = solve(problem, args.plan_set)
    plan = choose_plan(solutions.plans, args.plan, problem.id)
    motion = execute(plan, problem)
    if args.png:
        from cogmodel.report.plan_drawing import save_plan_drawing

        save_plan_drawing(motion, problem, args.png)
    result = {
        "feasible": motion.feasible,
        "reason": motion.reason,
        "effort": motion.effort,
        "work": motion.work,
        "steps": motion.steps,
    }
    if args.json:
        print(json.dumps({**result, "plan": [str(s.move) for s in plan.steps]}, indent=2))
    else:
        for s in plan.steps:
            print(f"{s.t}. {s.move}")
        verdict = "feasible" if motion.feasible else f"INFEASIBLE ({motion.reason})"
        print(
            f"problem {problem.id}: {verdict}; effort {motion.effort:.4f} J s, "
            f"work {motion.work:.2f} J, {motion.steps} trajectory steps"
        )
    return 0 if motion.feasible else 1
