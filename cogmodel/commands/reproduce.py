"""Reproduce the model comparison: predictions, fits, cross-validation, bootstrap and the report.

The main job. From a problem file and a data file (default: the paper's) it predicts every
variant (cached), fits the temperature per variant and experiment, cross-validates, bootstraps
the correlations and paired comparisons, and writes report.md with CSV twins and figures.
The problem and data files are checked against each other, and the output and cache folders
for writing, before anything is computed. The report folder is replaced as a whole
(:class:`cogmodel.fileio.OutputFolder`): a failed or killed run leaves the old report.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

from cogmodel import multiverse
from cogmodel.cache import Cache
from cogmodel.commands import (
    ProgressBar,
    add_out_option,
    add_problems_option,
    add_run_options,
    add_variant_options,
    check_cache,
    integer,
    output_folder,
    selected_variants,
    warn_unstable,
)
from cogmodel.fileio import display_path
from cogmodel.fitting import DEFAULT_COMPARISONS, METHODS, Analysis, analyse
from cogmodel.humandata import DEFAULT_DATA, load_human_data
from cogmodel.model.predict import ModelRun, run_model
from cogmodel.model.variants import PRESETS
from cogmodel.report.figures import plan_drawings
from cogmodel.report.report import REPORT, render_figures, write_report
from cogmodel.report.tables import PREDICTIONS_CSV, SOLUTIONS_CSV, write_run_tables
from cogmodel.scene import DEFAULT_PROBLEMS, Problem, ProblemSet, load_problems


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_problems_option(parser)
    parser.add_argument(
        "--data",
        default=str(DEFAULT_DATA),
        metavar="FILE",
        help="data file (default: data/human.csv)",
    )
    add_out_option(parser, "the report", "problems and data")
    parser.add_argument("--seed", type=integer(0), default=0, metavar="N", help="bootstrap seed")
    parser.add_argument(
        "--samples", type=integer(1), default=10_000, metavar="N", help="bootstrap samples"
    )
    add_variant_options(parser, list(PRESETS))
    parser.add_argument(
        "--method",
        choices=METHODS,
        default="ml",
        help="ml: binomial / beta likelihood by data kind; lsq: least squares",
    )
    parser.add_argument(
        "--no-lapse",
        action="store_true",
        help="fit beta alone (the default also fits a lapse for every variant and keeps the "
        "fit without one beside it)",
    )
    parser.add_argument(
        "--no-participants",
        action="store_true",
        help="resample problems only, even if the data has one row per participant",
    )
    add_run_options(parser)
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bars (e.g. in CI logs)"
    )


def command_line(args: argparse.Namespace) -> str:
    """The run's settings as a command (for the report; no paths it was not given)."""
    parts = ["cogmodel", "reproduce", "--problems", display_path(args.problems)]
    parts += ["--data", display_path(args.data)]
    parts += ["--seed", str(args.seed), "--samples", str(args.samples)]
    if args.variants:
        parts += ["--variants", *args.variants]
    if args.variant_file:
        parts += ["--variant-file", display_path(args.variant_file)]
    if args.method != "ml":
        parts += ["--method", args.method]
    if args.no_lapse:
        parts.append("--no-lapse")
    if args.no_participants:
        parts.append("--no-participants")
    return shlex.join(parts)


def run_notes(run: ModelRun, analysis: Analysis) -> list[str]:
    """What the run found that a reader should know: problems without surviving solutions,
    searches that ran out of budget, fits at a bound of beta."""
    notes = [
        f"`{name}`: no surviving solution for problem(s) {', '.join(map(str, ids))} "
        "(predicted at 0.5)."
        for name, ids in run.unsolved.items()
    ]
    incomplete: dict[str, list[int]] = {}
    for problem, plan_set in run.incomplete_searches:
        incomplete.setdefault(plan_set.which, []).append(problem)
    notes += [
        f"`{which}` plan set: the search ran out of budget for problem(s) "
        f"{', '.join(map(str, sorted(ids)))}; their solution sets are partial."
        for which, ids in sorted(incomplete.items())
    ]
    for (v, e), f in analysis.fits.items():
        if f.beta == 0.0:
            notes.append(f"`{v}` on `{e}`: beta fitted at 0 (cost differences do not help).")
    return notes


def write_predictions(run: ModelRun, analysis: Analysis, out: Path) -> list[Path]:
    """solutions.csv, and predictions.csv at beta = 1 and at each experiment's fitted beta."""
    betas = {
        name: sorted({1.0, *{round(f.beta, 6) for (v, _), f in analysis.fits.items() if v == name}})
        for name in run.predictions
    }
    return write_run_tables(run, out, betas)


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    # every check before any computing: inputs, variants, output and cache folders
    problem_set = load_problems(args.problems)
    data = load_human_data(args.data, problem_set)
    wanted = set(data["problem"])
    problems = [p for p in problem_set.problems if p.id in wanted]
    variants = selected_variants(args)
    out = output_folder(
        args, "reproduce", [("--problems", DEFAULT_PROBLEMS), ("--data", DEFAULT_DATA)]
    )
    out.check([REPORT, PREDICTIONS_CSV, SOLUTIONS_CSV])
    check_cache(args, out)
    warn_unstable(problem_set, problems)
    if not args.quiet:
        print(f"predicting {len(problems)} problems x {len(variants)} variants ...", flush=True)
    model = run_model(
        problems,
        variants,
        cache_dir=args.cache_dir,
        use_cache=not args.no_cache,
        n_jobs=args.jobs,
        progress=ProgressBar("predicting", args.quiet or args.no_progress),
    )
    predicted = time.perf_counter()
    analysis = analyse(
        model.predictions,
        data,
        n_samples=args.samples,
        seed=args.seed,
        method=args.method,
        lapse=not args.no_lapse,
        comparisons=DEFAULT_COMPARISONS,
        participants=not args.no_participants,
        progress=not (args.no_progress or args.quiet),
        cache=None if args.no_cache else Cache(Path(args.cache_dir)) if args.cache_dir else Cache(),
        n_jobs=args.jobs,
    )
    robustness = multiverse.robustness(out.path, problems, data)
    with out.replace() as staging:
        write_report_folder(
            args, problem_set, problems, variants, model, analysis, staging, robustness
        )
    end = time.perf_counter()
    warnings = analysis.warnings()
    if warnings:
        print("warning: small data: " + "; ".join(warnings), file=sys.stderr)
    if args.quiet:
        return 0
    print(
        f"predictions {predicted - start:.1f} s, fitting and report {end - predicted:.1f} s; "
        f"wrote {len(out.written)} files to {display_path(out.path)}"
    )
    for e in analysis.experiments:
        best, cv = analysis.best_cv(e), analysis.cv[analysis.best_cv(e).variant, e]
        print(
            f"  {e}: best variant by CV log-likelihood {best.variant} "
            f"(CV log-lik {cv.loglik:.1f}, CV r {cv.r:.3f}); by AIC {analysis.best(e).variant}"
        )
    return 0


def write_report_folder(
    args: argparse.Namespace,
    problem_set: ProblemSet,
    problems: list[Problem],
    variants: list,
    model: ModelRun,
    analysis: Analysis,
    out: Path,
    robustness: list[str],
) -> None:
    """The predictions and the report, into ``out`` (the staging folder of the report), with
    the specification curve's ``robustness`` sentences in its summary."""
    plans = plan_drawings(model, analysis, problem_set)
    rendering = render_figures(analysis, plans, args.jobs)  # in other processes, meanwhile:
    write_predictions(model, analysis, out)
    write_report(
        analysis,
        out,
        title=f"Model comparison: {Path(args.problems).stem} problems, {Path(args.data).stem} data",
        provenance={
            "command": f"`{command_line(args)}`",
            "problems": f"{len(problems)} of `{display_path(args.problems)}`",
            "variants": ", ".join(f"`{v.name}`" for v in variants),
        },
        notes=run_notes(model, analysis),
        plan_figures=plans,
        variants=model.variants,
        robustness=robustness,
        rendering=rendering,
        extra_files={
            PREDICTIONS_CSV: "P(one hand) per problem and variant at beta = 1 and fitted betas",
            SOLUTIONS_CSV: "every solution with its costs, verdict and reason",
        },
    )
