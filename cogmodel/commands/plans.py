"""Symbolic solutions of a problem: schedules, hands, complexity s and multi-block moves."""

from __future__ import annotations

import argparse
import json
import sys

from cogmodel.commands import add_problems_option, integer, number
from cogmodel.errors import CogmodelError
from cogmodel.scene import Problem, load_problems
from cogmodel.symbolic import FIX_RULES, PLAN_SETS, Budget, Plan, SolutionSet, solve
from cogmodel.symbolic.search import DEFAULT_MAX_EXTRA_MOVES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("problem", nargs="?", type=int, help="problem id (omit with --summary)")
    parser.add_argument(
        "--set", dest="plan_set", choices=PLAN_SETS, default="efficient", help="plan set"
    )
    parser.add_argument(
        "--summary",
        action="store_true",
        help="counts and smallest s of one- and two-hand solutions, every problem, both sets",
    )
    parser.add_argument("--json", action="store_true", help="print JSON")
    add_problems_option(parser)
    parser.add_argument(
        "--method", choices=("enumerate", "mcts"), default="enumerate", help="search method"
    )
    parser.add_argument(
        "--fix-rule",
        choices=FIX_RULES,
        default="final",
        help="final: Fix only onto final supports (default); relative: the paper's Fig. 3C/D",
    )
    parser.add_argument(
        "--steady",
        action="store_true",
        help="also offer Steady/Release, a free hand holding a block still (beyond the paper; "
        "the plan set of the *-steady variants)",
    )
    parser.add_argument("--seed", type=integer(0), default=0, help="MCTS seed")
    parser.add_argument(
        "--max-extra-moves",
        type=_extra_moves,
        default=DEFAULT_MAX_EXTRA_MOVES,
        metavar="N|none",
        help=f"enumerate solutions at most N moves longer than the shortest (default "
        f"{DEFAULT_MAX_EXTRA_MOVES}, as the model uses); none: the paper's rule alone",
    )
    defaults = Budget()
    parser.add_argument(
        "--nodes", type=integer(1), default=defaults.nodes, help="search node budget"
    )
    parser.add_argument(
        "--seconds", type=number(0.0, strict=True), default=defaults.seconds, help="time budget"
    )
    parser.add_argument(
        "--iterations", type=integer(1), default=defaults.iterations, help="MCTS iterations"
    )


def _extra_moves(text: str) -> int | None:
    """``--max-extra-moves``: a count of at least 0, or ``none`` (no bound)."""
    return None if text == "none" else integer(0)(text)


def plan_json(plan: Plan) -> dict:
    return {
        "s": plan.makespan,
        "hands": list(plan.hands),
        "one_hand": plan.one_hand,
        "multi_block_moves": plan.multi_block_moves,
        "steps": [
            {
                "t": s.t,
                "kind": s.move.kind,
                "obj": s.move.obj,
                "support": s.move.support,
                "hand": s.move.hand,
                "carried": list(s.move.carried),
            }
            for s in plan.steps
        ],
    }


def solutions_json(sols: SolutionSet) -> dict:
    st = sols.stats
    return {
        "problem": sols.problem,
        "set": sols.plan_set,
        "method": st.method,
        "complete": st.complete,
        "bound": st.bound,
        "nodes": st.nodes,
        "message": st.message,
        "solutions": [plan_json(p) for p in sols.plans],
    }


def summary_row(sols: SolutionSet) -> dict:
    return {
        "problem": sols.problem,
        "set": sols.plan_set,
        "n_one_hand": len(sols.one_hand),
        "n_two_hand": len(sols.two_hand),
        "min_s_one_hand": sols.min_s(one_hand=True),
        "min_s_two_hand": sols.min_s(one_hand=False),
    }


def _note_incomplete(sols: SolutionSet) -> None:
    if sols.stats.method == "enumerate" and not sols.stats.complete:
        print(
            f"cogmodel: note: problem {sols.problem} ({sols.plan_set}): search stopped early: "
            f"{sols.stats.message}",
            file=sys.stderr,
        )


def _plan_line(plan: Plan) -> str:
    kind = "one-hand" if plan.one_hand else "two-hand"
    steps = " | ".join(f"{s.t} {s.move}" + ("*" if s.move.carried else "") for s in plan.steps)
    return f"s={plan.makespan:<3} {kind}  multi={plan.multi_block_moves}  {steps}"


def run(args: argparse.Namespace) -> int:
    ps = load_problems(args.problems)
    budget = Budget(nodes=args.nodes, seconds=args.seconds, iterations=args.iterations)

    def solutions(problem: Problem, plan_set: str) -> SolutionSet:
        sols = solve(
            problem,
            plan_set,  # type: ignore[arg-type]
            args.method,
            seed=args.seed,
            budget=budget,
            fix_rule=args.fix_rule,
            max_extra_moves=args.max_extra_moves,
            steady=args.steady,
        )
        _note_incomplete(sols)
        return sols

    if args.summary:
        rows = [summary_row(solutions(p, s)) for p in ps.problems for s in PLAN_SETS]
        if args.json:
            print(json.dumps(rows, indent=2))
        else:
            print(f"{'problem':>7} {'set':<9} {'n_one':>6} {'n_two':>6} {'s_one':>5} {'s_two':>5}")
            for r in rows:
                print(
                    f"{r['problem']:>7} {r['set']:<9} {r['n_one_hand']:>6} {r['n_two_hand']:>6} "
                    f"{r['min_s_one_hand'] or '-':>5} {r['min_s_two_hand'] or '-':>5}"
                )
        return 0
    if args.problem is None:
        raise CogmodelError("plans: give a problem id, or --summary")
    try:
        problem = ps.problem(args.problem)
    except KeyError:
        raise CogmodelError(f"{args.problems}: no problem {args.problem}") from None
    sols = solutions(problem, args.plan_set)
    if args.json:
        print(json.dumps(solutions_json(sols), indent=2))
        return 0
    st = sols.stats
    print(
        f"problem {sols.problem}, {sols.plan_set} set: {len(sols.one_hand)} one-hand and "
        f"{len(sols.two_hand)} two-hand solutions ({st.method}, {st.nodes} nodes, "
        f"{'complete' if st.complete else 'incomplete'}: {st.message}); * = multi-block move"
    )
    for plan in sols.plans:
        print(_plan_line(plan))
    return 0
