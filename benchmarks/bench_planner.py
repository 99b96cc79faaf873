"""Symbolic planner: solution counts and enumeration time per problem, MCTS against enumeration,
and MCTS time-to-optimum on generated 5- and 6-block problems.

    python benchmarks/bench_planner.py [--problems PATH] [--nodes N] [--iterations N] [--sets ...]
        [--fix-rule final|relative]

Prints, per problem and plan set, the numbers of one- and two-hand solutions, the smallest s of
each, the length bound reached, whether enumeration completed within the node budget, the
nodes expanded and the CPU time; then whether MCTS (seeded) found every minimal-makespan solution
that enumeration found; then, for the tower problems, the breadth-first optimum (plan length)
and the smallest MCTS iteration budget (doubling from 50) whose solutions include one that short.
"""

from __future__ import annotations

import argparse
import time

from cogmodel.scene import DEFAULT_PROBLEMS, load_problems
from cogmodel.symbolic import FIX_RULES, PLAN_SETS, Budget, shortest_length, solve, world
from cogmodel.symbolic.examples import tower_problem


def enumerate_all(problems, plan_set: str, budget: Budget, fix_rule: str) -> dict:
    print(f"\n== enumeration, {plan_set} set, {fix_rule} fix rule, node budget {budget.nodes}")
    print(
        f"{'prob':>4} {'n_one':>6} {'n_two':>6} {'s_one':>5} {'s_two':>5} {'bound':>5} "
        f"{'complete':>8} {'nodes':>8} {'cpu_s':>7}"
    )
    out, total, incomplete = {}, 0.0, []
    for p in problems:
        cpu = time.process_time()
        sols = solve(p, plan_set, budget=budget, fix_rule=fix_rule)  # type: ignore[arg-type]
        dt = time.process_time() - cpu
        total += dt
        st = sols.stats
        if not st.complete:
            incomplete.append(p.id)
        print(
            f"{p.id:>4} {len(sols.one_hand):>6} {len(sols.two_hand):>6} "
            f"{sols.min_s(True) or '-':>5} {sols.min_s(False) or '-':>5} {st.bound:>5} "
            f"{'yes' if st.complete else 'NO':>8} {st.nodes:>8} {dt:>7.2f}"
        )
        out[p.id] = sols
    n = sum(len(s.plans) for s in out.values())
    print(
        f"total: {n} solutions, {total:.1f} s CPU; budget hit on {len(incomplete)} problems: "
        f"{incomplete}"
    )
    return out


def mcts_versus_enumeration(
    problems, plan_set: str, exact: dict, iterations: int, fix_rule: str
) -> None:
    print(f"\n== MCTS ({iterations} iterations, seed 0) vs enumeration, {plan_set} set")
    cpu = time.process_time()
    missed = []
    for p in problems:
        sols = exact[p.id]
        s_min = sols.plans[0].makespan
        optimal = {x.steps for x in sols.plans if x.makespan == s_min}
        found = solve(
            p,
            plan_set,
            method="mcts",
            seed=0,
            budget=Budget(iterations=iterations),
            fix_rule=fix_rule,
        )  # type: ignore[arg-type]
        if not optimal <= {x.steps for x in found.plans}:
            missed.append(p.id)
    print(
        f"problems where MCTS missed a minimal-makespan solution: {missed or 'none'}; "
        f"{time.process_time() - cpu:.1f} s CPU for all {len(problems)} problems"
    )


def time_to_optimum(n: int, fix_rule: str, plan_set: str = "efficient") -> None:
    p = tower_problem(n)
    cpu = time.process_time()
    best, _ = shortest_length(world(p, fix_rule=fix_rule), plan_set)  # type: ignore[arg-type]
    bfs = time.process_time() - cpu
    iterations = 50
    while True:
        cpu = time.process_time()
        found = solve(
            p,
            plan_set,
            method="mcts",
            seed=0,
            budget=Budget(iterations=iterations),
            fix_rule=fix_rule,
        )  # type: ignore[arg-type]
        dt = time.process_time() - cpu
        shortest = min((len(x.steps) for x in found.plans), default=None)
        if shortest == best or iterations >= 25_600:
            break
        iterations *= 2
    print(
        f"{n} blocks: BFS optimum {best} moves in {bfs:.2f} s; MCTS reached "
        f"{shortest} moves with {iterations} iterations in {dt:.2f} s "
        f"({len(found.plans)} distinct solutions, best s = {found.plans[0].makespan})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", default=str(DEFAULT_PROBLEMS))
    parser.add_argument("--nodes", type=int, default=Budget().nodes)
    parser.add_argument("--iterations", type=int, default=Budget().iterations)
    parser.add_argument("--sets", nargs="+", choices=PLAN_SETS, default=list(PLAN_SETS))
    parser.add_argument("--fix-rule", choices=FIX_RULES, default="final")
    args = parser.parse_args()
    problems = load_problems(args.problems).problems
    budget = Budget(nodes=args.nodes)
    for plan_set in args.sets:
        exact = enumerate_all(problems, plan_set, budget, args.fix_rule)
        mcts_versus_enumeration(problems, plan_set, exact, args.iterations, args.fix_rule)
    print("\n== MCTS time-to-optimum on generated tower problems (efficient set)")
    for n in (5, 6):
        time_to_optimum(n, args.fix_rule)


if __name__ == "__main__":
    main()
