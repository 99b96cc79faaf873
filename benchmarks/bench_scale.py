"""Six-block problems: a cold full-efficient prediction of the row reversals within 10 minutes.

    python benchmarks/bench_scale.py [--problems PATH] [--jobs N] [--seed S] [--exact]

For each problem of ``problems/scale.toml`` (4- and 6-block row reversals, spots 8 cm apart),
the full-efficient variant with a sampled plan set (``PlanSet(method="sampled")``, see
:mod:`cogmodel.symbolic.sampling`) is predicted cold (a fresh cache): prints the plan-set method,
the number of plans (all of them go through DART geometry and physics), the walks, the
Monte-Carlo standard error of P(one hand) at beta 1 against its bound, why sampling stopped,
the symbolic time and the total prediction time against the 10-minute target. ``--exact`` also
runs the exact enumeration's symbolic stage (plan counts, nodes, completeness) for comparison.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from cogmodel.model.parts import PlanSet
from cogmodel.model.predict import run_model
from cogmodel.model.variants import FULL_EFFICIENT
from cogmodel.scene import load_problems
from cogmodel.symbolic import solve
from cogmodel.symbolic.sampling import MAX_PLANS, SE_BOUND

SCALE_PROBLEMS = Path(__file__).resolve().parent.parent / "problems" / "scale.toml"
#: The issue's target: a cold full-efficient prediction per problem.
TARGET_SECONDS = 600.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=Path, default=SCALE_PROBLEMS)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--exact", action="store_true", help="also run the exact enumeration")
    args = ap.parse_args()
    problems = load_problems(args.problems).problems
    plan_set = PlanSet("efficient", method="sampled", seed=args.seed)
    variant = FULL_EFFICIENT.swap("full-efficient-sampled", plan_set=plan_set)
    print(f"load {os.getloadavg()[0]:.1f}; SE bound {SE_BOUND}, at most {MAX_PLANS} plans")
    print(
        f"{'prob':>4} {'blocks':>6} {'method':>8} {'plans':>6} {'one':>5} {'two':>5} "
        f"{'walks':>6} {'P(one)':>8} {'SE':>7} {'SE<bnd':>6} {'sym_s':>7} {'total_s':>8} "
        f"{'target':>7}  stop"
    )
    for p in problems:
        if args.exact:
            t = time.perf_counter()
            exact = solve(p, "efficient", max_extra_moves=plan_set.max_extra_moves)
            print(
                f"{p.id:>4} {len(p.initial.blocks):>6} {'enumerate':>8} {len(exact.plans):>6} "
                f"{len(exact.one_hand):>5} {len(exact.two_hand):>5} {exact.stats.nodes:>6} "
                f"{'':>8} {'':>7} {'':>6} {time.perf_counter() - t:>7.1f} {'':>8} {'':>7}  "
                f"complete={exact.stats.complete}: {exact.stats.message}"
            )
        t0 = time.perf_counter()
        sols = plan_set.solve(p)
        symbolic = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as cache:
            run = run_model([p], [variant], cache_dir=cache, n_jobs=args.jobs)
        total = time.perf_counter() - t0
        vp = run.predictions[variant.name]
        p_one, se = float(vp.p_one(1.0)[0, 0]), float(vp.p_one_se(1.0)[0, 0])
        walks = sum(c.walks for c in sols.sample)
        print(
            f"{p.id:>4} {len(p.initial.blocks):>6} {'sampled':>8} {len(sols.plans):>6} "
            f"{len(sols.one_hand):>5} {len(sols.two_hand):>5} {walks:>6} {p_one:>8.5f} "
            f"{se:>7.5f} {'yes' if se < SE_BOUND else 'NO':>6} {symbolic:>7.1f} {total:>8.1f} "
            f"{'met' if total <= TARGET_SECONDS else 'MISSED':>7}  {sols.stats.message}"
        )


if __name__ == "__main__":
    main()
