"""Predict P(one hand) per problem and variant; write reports/solutions.csv and predictions.csv."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cogmodel.commands import add_problems_option, add_variant_options, selected_variants
from cogmodel.errors import CogmodelError
from cogmodel.fileio import display_path
from cogmodel.model.predict import run_model
from cogmodel.model.variants import PRESETS
from cogmodel.report.tables import write_run_tables
from cogmodel.scene import load_problems

_REPO = Path(__file__).resolve().parents[2]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_problems_option(parser)
    add_variant_options(parser, list(PRESETS))
    parser.add_argument(
        "--beta",
        action="append",
        type=float,
        metavar="B",
        help="inverse temperature for predictions.csv (repeatable; default 1)",
    )
    parser.add_argument(
        "--problem",
        action="append",
        type=int,
        metavar="ID",
        help="only this problem (repeatable; default: all)",
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=-1,
        metavar="N",
        help="joblib processes for the problems not in the cache (default -1: one per core)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the problems on this Dask distributed scheduler (e.g. tcp://host:8786)",
    )
    parser.add_argument(
        "--cache-dir",
        metavar="DIR",
        help="disk cache (default: $COGMODEL_CACHE or .cache/cogmodel in the repository)",
    )
    parser.add_argument("--no-cache", action="store_true", help="compute everything afresh")
    parser.add_argument(
        "--out",
        default=str(_REPO / "reports"),
        metavar="DIR",
        help="where solutions.csv and predictions.csv go (default: reports/)",
    )


def run(args: argparse.Namespace) -> int:
    problem_set = load_problems(args.problems)
    problems = problem_set.problems
    if args.problem:
        known = {p.id for p in problems}
        missing = sorted(set(args.problem) - known)
        if missing:
            raise CogmodelError(f"{args.problems}: no problem(s) {missing}")
        problems = tuple(p for p in problems if p.id in set(args.problem))
    variants = selected_variants(args)
    betas = args.beta or [1.0]
    start = time.perf_counter()
    result = run_model(
        problems,
        variants,
        cache_dir=args.cache_dir,
        use_cache=not args.no_cache,
        n_jobs=args.jobs,
        scheduler=args.scheduler,
    )
    pred, sol = write_run_tables(result, Path(args.out), {v.name: betas for v in variants})
    print(
        f"{len(problems)} problems x {len(variants)} variants in "
        f"{time.perf_counter() - start:.1f} s"
    )
    for name, vp in result.predictions.items():
        p = vp.p_one(betas).mean(axis=1)
        means = ", ".join(f"beta={b:g}: {m:.3f}" for b, m in zip(betas, p, strict=True))
        unsolved = f", no solution: {list(vp.unsolved)}" if vp.unsolved else ""
        print(f"  {name:<24} mean P(one hand) {means}{unsolved}")
    for problem, plan_set in result.incomplete_searches:
        print(
            f"  note: the planner ran out of budget on problem {problem} "
            f"({plan_set.which} plans): its solution set is partial"
        )
    print(f"wrote {display_path(sol)} and {display_path(pred)}")
    return 0
