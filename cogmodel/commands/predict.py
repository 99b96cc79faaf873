"""Predict P(one hand) per problem and variant; write solutions.csv and predictions.csv.

The two tables are written together into ``--out``, so they always come from the same run.
``--out`` has no default: reports/ holds the report of ``cogmodel reproduce``, whose own
predictions.csv belongs to its fits and must not be replaced by a partial run.
"""

from __future__ import annotations

import argparse
import time

from cogmodel.commands import (
    ProgressBar,
    add_problems_option,
    add_run_options,
    add_variant_options,
    check_cache,
    number,
    selected_variants,
    warn_unstable,
)
from cogmodel.errors import OptionError
from cogmodel.fileio import OutputFolder, display_path
from cogmodel.model.predict import run_model
from cogmodel.model.variants import PRESETS
from cogmodel.report.tables import PREDICTIONS_CSV, SOLUTIONS_CSV, write_run_tables
from cogmodel.scene import load_problems


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_problems_option(parser)
    add_variant_options(parser, list(PRESETS))
    parser.add_argument(
        "--beta",
        action="append",
        type=number(0.0),
        metavar="B",
        help="inverse temperature for predictions.csv, at least 0 (repeatable; default 1)",
    )
    parser.add_argument(
        "--problem",
        action="append",
        type=int,
        metavar="ID",
        help="only this problem (repeatable; default: all)",
    )
    add_run_options(parser)
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the problems on this Dask distributed scheduler (e.g. tcp://host:8786)",
    )
    parser.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="folder for solutions.csv and predictions.csv (not reports/: that is the report's)",
    )


def run(args: argparse.Namespace) -> int:
    problem_set = load_problems(args.problems)
    problems = problem_set.problems
    if args.problem:
        known = {p.id for p in problems}
        missing = sorted(set(args.problem) - known)
        if missing:
            raise OptionError(f"--problem: {args.problems} has no problem(s) {missing}")
        problems = tuple(p for p in problems if p.id in set(args.problem))
    variants = selected_variants(args)
    betas = args.beta or [1.0]
    out = OutputFolder(args.out, "predict")
    out.check([PREDICTIONS_CSV, SOLUTIONS_CSV])
    check_cache(args, out)
    warn_unstable(problem_set, problems)
    start = time.perf_counter()
    result = run_model(
        problems,
        variants,
        cache_dir=args.cache_dir,
        use_cache=not args.no_cache,
        n_jobs=args.jobs,
        scheduler=args.scheduler,
        progress=ProgressBar("predicting", args.quiet),
    )
    with out.replace() as staging:
        write_run_tables(result, staging, {v.name: betas for v in variants})
    if args.quiet:
        return 0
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
    print(f"wrote {' and '.join(out.written)} to {display_path(out.path)}")
    return 0
